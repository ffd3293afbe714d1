"""Torch models of the music style classifier (training only; Blender runs
core.music.classifier_runtime on the exported arrays). Layer names match the runtime's."""

import numpy as np
import torch
from torch import nn

from . import classifier_runtime as cr


class ConvBN1d(nn.Module):
    def __init__(self, c_in, c_out, k, stride, pad):
        super().__init__()
        self.conv = nn.Conv1d(c_in, c_out, k, stride=stride, padding=pad)
        self.bn = nn.BatchNorm1d(c_out, eps=cr.BN_EPS)


class SoundNetClassifier(nn.Module):
    """The paper's raw-waveform 1D CNN on mu-law audio (about 4.7 M parameters)."""

    front_end = "soundnet"

    def __init__(self, n_classes):
        super().__init__()
        layers, c_in = [], 1
        for c_out, k, stride, pad, _ in cr.SOUNDNET_LAYERS:
            layers.append(ConvBN1d(c_in, c_out, k, stride, pad))
            c_in = c_out
        self.layers = nn.ModuleList(layers)
        self.head = nn.Linear(c_in, n_classes)

    def forward(self, waves):
        x = waves
        for layer, (_, _, _, _, pool) in zip(self.layers, cr.SOUNDNET_LAYERS):
            x = nn.functional.leaky_relu(layer.bn(layer.conv(x)), cr.LEAKY_SLOPE)
            if pool > 1:
                x = nn.functional.max_pool1d(x, pool)
        return self.head(x.mean(dim=2))


class ConvBN2d(nn.Module):
    def __init__(self, c_in, c_out):
        super().__init__()
        self.conv = nn.Conv2d(c_in, c_out, 3, padding=1)
        self.bn = nn.BatchNorm2d(c_out, eps=cr.BN_EPS)


class MelClassifier(nn.Module):
    """Log-mel statistics + tempo/meter features, standardised, into a linear layer, a
    one-hidden-layer MLP, or (head='cnn') together with a small CNN on the normalised
    log-mel patch."""

    front_end = "mel"

    def __init__(self, n_classes, head="linear", hidden=64, n_features=None, dropout=0.3):
        super().__init__()
        n_features = n_features or cr.n_stat_features()
        self.head = head
        self.hidden_size = hidden
        self.register_buffer("feat_mean", torch.zeros(n_features))
        self.register_buffer("feat_std", torch.ones(n_features))
        self.drop = nn.Dropout(dropout)
        width = n_features
        if head == "mlp":
            self.hidden = nn.Linear(n_features, hidden)
            width = hidden
        elif head == "cnn":
            convs, c_in = [], 1
            for c_out, _ in cr.MEL_CNN_LAYERS:
                convs.append(ConvBN2d(c_in, c_out))
                c_in = c_out
            self.convs = nn.ModuleList(convs)
            width = n_features + c_in
        elif head != "linear":
            raise ValueError(f"unknown head {head}")
        self.out = nn.Linear(width, n_classes)

    def set_standardisation(self, stats):
        stats = np.asarray(stats, dtype=np.float64)
        self.feat_mean.copy_(torch.as_tensor(stats.mean(axis=0), dtype=torch.float32))
        self.feat_std.copy_(torch.as_tensor(np.maximum(stats.std(axis=0), 1e-3), dtype=torch.float32))

    def forward(self, stats, patches=None):
        """stats: the selected feature groups (n, n_features), standardised here."""
        z = (stats - self.feat_mean) / self.feat_std
        if self.head == "mlp":
            z = torch.relu(self.hidden(self.drop(z)))
        elif self.head == "cnn":
            x = patches
            for conv, (_, pool) in zip(self.convs, cr.MEL_CNN_LAYERS):
                x = nn.functional.max_pool2d(torch.relu(conv.bn(conv.conv(x))), pool)
            z = torch.cat([z, x.mean(dim=(2, 3))], dim=1)
        return self.out(self.drop(z))


def build_model(meta):
    n = len(meta["style_names"])
    if meta["front_end"] == "soundnet":
        return SoundNetClassifier(n)
    n_features = int(cr.feature_mask(meta.get("feature_groups")).sum())
    return MelClassifier(n, meta.get("head", "linear"), meta.get("hidden", 64), n_features)


def export_arrays(model):
    """state_dict as float32 numpy arrays (BatchNorm step counters dropped)."""
    return {k: v.detach().cpu().numpy().astype(np.float32)
            for k, v in model.state_dict().items() if not k.endswith("num_batches_tracked")}
