"""An ST-GCN style classifier of 64-frame BODY_25 windows, used as the feature
extractor of the learned FID and for GAN-train / GAN-test (the paper's protocol).
Built from core.motion.models' STGCNBlock on the 25-joint graph; torch is imported here only,
and this module is imported only by the learned-feature metrics."""

import time

import numpy as np
import torch
from torch import nn

from ..errors import DanceError
from ..motion.models import STGCNBlock, balanced_class_weights, mirrored_training_step, recalibrate_batch_norm
from ..skeleton import MID_HIP, MIRROR, NUM_JOINTS

FEATURE_DIM = 48


def prepare(windows):
    """(M, T, 25, 2) body units -> (M, 4, T, 25) float32 tensor: positions relative to
    the window's first mid-hip, and per-frame displacements."""
    w = np.asarray(windows, dtype=np.float32)
    if w.ndim != 4 or w.shape[2:] != (NUM_JOINTS, 2):
        raise DanceError(f"windows must have shape (count, frames, 25, 2), got {w.shape}")
    w = w - w[:, :1, MID_HIP:MID_HIP + 1]
    vel = np.concatenate([np.zeros_like(w[:, :1]), np.diff(w, axis=1)], axis=1)
    x = np.concatenate([w, vel * 4.0], axis=-1)  # displacements are small: bring them to a similar scale
    return torch.from_numpy(np.ascontiguousarray(x.transpose(0, 3, 1, 2)))


def mirror(x):
    """Left/right mirror of prepared input: swap sides, negate x and its velocity."""
    x = x[..., list(MIRROR)].clone()
    x[:, 0] = -x[:, 0]
    x[:, 2] = -x[:, 2]
    return x


class StyleClassifier(nn.Module):
    def __init__(self, num_styles, channels=(16, 32, FEATURE_DIM), kernel_t=5):
        super().__init__()
        self.data_bn = nn.BatchNorm1d(4 * NUM_JOINTS)
        layers, c_in = [], 4
        for c in channels:
            layers.append(STGCNBlock(c_in, c, NUM_JOINTS, kernel_t))
            c_in = c
        self.blocks = nn.ModuleList(layers)
        self.dropout = nn.Dropout(0.3)
        self.head = nn.Linear(c_in, num_styles)

    def features(self, x):
        b, c, t, v = x.shape
        x = self.data_bn(x.permute(0, 1, 3, 2).reshape(b, c * v, t)).reshape(b, c, v, t).permute(0, 1, 3, 2)
        # halve time before each block: style shows in movements of a quarter second and
        # more, and CPU training must stay fast enough to repeat it R times
        for block in self.blocks:
            x = block(nn.functional.avg_pool2d(x, kernel_size=(2, 1)))
        return x.mean(dim=(2, 3))

    def forward(self, x):
        return self.head(self.dropout(self.features(x)))


def train_classifier(windows, styles, num_styles, seed, epochs=12, batch=64, lr=2e-3, progress=None):
    """Train on (M, T, 25, 2) windows with style ids; balanced class weights, random
    mirroring. Same seed, same model."""
    styles = np.asarray(styles, dtype=np.int64)
    batch = int(min(batch, max(8, len(styles) // 8)))  # several steps per epoch on small sets
    if len(styles) != len(windows) or len(styles) < 2:
        raise DanceError(f"classifier training needs matching windows and styles, got {len(windows)} and {len(styles)}")
    present = np.unique(styles)
    if len(present) < 2:
        raise DanceError("the style classifier needs windows of at least 2 styles")
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    x_all = prepare(windows)
    y_all = torch.from_numpy(styles)
    weights = balanced_class_weights(styles, num_styles)
    model = StyleClassifier(num_styles)
    opt = torch.optim.Adam(model.parameters(), lr=lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, epochs))
    loss_fn = nn.CrossEntropyLoss(weight=torch.tensor(weights, dtype=torch.float32))
    start = time.time()
    for epoch in range(epochs):
        model.train()
        order = rng.permutation(len(styles))
        total = 0.0
        for i in range(0, len(order), batch):
            idx = torch.from_numpy(order[i:i + batch])
            if len(idx) < 2:
                continue
            total += mirrored_training_step(model, opt, loss_fn, x_all[idx], y_all[idx], rng, mirror)
        sched.step()
        if progress:
            progress(f"  epoch {epoch + 1}/{epochs} loss {total / len(order):.3f} ({time.time() - start:.0f} s)")
    recalibrate_batch_norm(model, x_all, batch, forward=model.features)
    model.eval()
    return model


@torch.no_grad()
def _batched(model, windows, fn, batch=256):
    x = prepare(windows)
    out = [fn(x[i:i + batch]) for i in range(0, len(x), batch)]
    return torch.cat(out).numpy() if out else np.zeros((0,))


def extract_features(model, windows):
    """(M, FEATURE_DIM) pooled penultimate features."""
    model.eval()
    return _batched(model, windows, model.features).astype(np.float64)


def predict(model, windows):
    model.eval()
    return _batched(model, windows, model).argmax(axis=1)


def accuracy(model, windows, styles):
    """Balanced accuracy (mean of the per-style recalls, so the style with most windows
    does not decide it, as the paper's Average row) and {style id: recall}."""
    styles = np.asarray(styles)
    pred = predict(model, windows)
    per_style = {int(s): float(np.mean(pred[styles == s] == s)) for s in np.unique(styles)}
    return float(np.mean(list(per_style.values()))), per_style
