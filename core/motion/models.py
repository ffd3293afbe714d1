"""Torch models of the paper: ST-GCN blocks, learnable graph up/down-sampling, the
motion Generator and Discriminator (layer plan in method_facts.md).

Tensors inside the networks are (batch, channels, time, nodes) as in ST-GCN; the
public forward() of Generator and Discriminator speak poses (batch, frames, 25, 2).
"""

import numpy as np
import torch
from torch import nn

from ..skeleton import NUM_JOINTS
from .graph import K_PARTITIONS, LEVELS, sampling_mask
from .midpoints import CENTRE_LIMBS
from .output_filter import reflection_plan
from .runtime import scaled

# 2: generator blocks add a learnable bias per node and channel after the graph conv.
# The paper's graph is left-right symmetric and its sampling weights are per-node scalars,
# so left and right joints could only differ by a scale of the same features; measured
# here: after 14 epochs every generated joint had x ~ 0 (zero shoulder and hip width).
# 3: the generator's up-sampling also learns a gain per output node and channel. With
# scalar sampling weights every fine node starts from the same feature vector (1 -> 3
# copies the root), so with v2 biases alone the noise could still only move mirrored
# joints together: 47 epochs gave a neutral stance in every style (pose spread 0.2 vs 0.4
# real) that a style classifier could not tell apart. A per-node gain lets the next
# 1x1 convolution compute a different function of the noise for every joint. Measured: no
# better than v2 within the 90-minute CPU budget (assets/models/generator.md), so v2 stays
# the default and v3 is `train gan --architecture 3`.
ARCHITECTURE_VERSION = 2
ARCHITECTURE_VERSIONS = (2, 3)  # what the torch Generator builds
FRAMES_PER_STEP = 16
WINDOW_FRAMES = 64  # the discriminator's (and training's) clip length
LEAKY_SLOPE = 0.01


def _partitions(num_nodes):
    return torch.from_numpy(LEVELS[num_nodes].partitions())


class GraphSampling(nn.Module):
    """Maps features between two levels of the pyramid: out_i = sum_k,j W_kij M_kij x_j,
    with M the fixed 0/1 mask (same joint / 1-hop neighbour) and W learnable, shared over
    channels and time. Up-sampling goes coarse -> fine, down-sampling fine -> coarse."""

    def __init__(self, nodes_in, nodes_out, channels=None):
        super().__init__()
        if nodes_out > nodes_in:
            mask = sampling_mask(nodes_out, nodes_in)  # (2, V_out, V_in)
        else:
            mask = sampling_mask(nodes_in, nodes_out).transpose(0, 2, 1)
        mask = torch.from_numpy(mask.copy())
        self.register_buffer("mask", mask)
        count = mask.sum(dim=(0, 2), keepdim=True).clamp(min=1.0)
        self.weight = nn.Parameter(mask / count)  # starts as the mean of the covered nodes
        # architecture v3 (generator only): a gain per output node and channel, starting at 1
        self.node_gain = nn.Parameter(torch.ones(1, channels, 1, nodes_out)) if channels else None

    def matrix(self):
        return (self.weight * self.mask).sum(dim=0)  # (V_out, V_in)

    def forward(self, x):
        y = torch.einsum("bctj,ij->bcti", x, self.matrix())
        return y if self.node_gain is None else y * self.node_gain


class STGCNBlock(nn.Module):
    """1x1 conv to out*K channels, sum over the K partitions, BN, LeakyReLU, temporal
    conv, BN, residual, LeakyReLU. `padded=False` shortens time by kernel-1 (used by the
    discriminator); its residual is then a mean over the same temporal window."""

    def __init__(self, c_in, c_out, num_nodes, kernel_t, padded=True, final_activation=True, node_bias=False,
                 num_styles=0):
        super().__init__()
        self.c_out = c_out
        self.kernel_t = kernel_t
        self.padded = padded
        self.final_activation = final_activation
        self.register_buffer("A", _partitions(num_nodes))
        self.gcn = nn.Conv2d(c_in, c_out * K_PARTITIONS, kernel_size=1)
        self.node_bias = nn.Parameter(torch.zeros(1, c_out, 1, num_nodes)) if node_bias else None
        self.bn1 = nn.BatchNorm2d(c_out)
        pad = (kernel_t - 1) // 2 if padded else 0
        self.tcn = nn.Conv2d(c_out, c_out, kernel_size=(kernel_t, 1), padding=(pad, 0))
        self.bn2 = nn.BatchNorm2d(c_out)
        self.act = nn.LeakyReLU(LEAKY_SLOPE)
        if c_in == c_out:
            self.residual = None
        else:
            self.residual = nn.Sequential(nn.Conv2d(c_in, c_out, kernel_size=1), nn.BatchNorm2d(c_out))
        # style norms: a gain and a bias per style and channel after each batch norm (bn1, bn2,
        # the residual's), conditional batch norm; identity at the start
        norms = 2 if self.residual is None else 3
        self.style_gain = nn.Parameter(torch.ones(norms, num_styles, c_out)) if num_styles else None
        self.style_bias = nn.Parameter(torch.zeros(norms, num_styles, c_out)) if num_styles else None

    def _styled(self, x, norm, styles):
        """x (B, C, T, V) after batch norm `norm`, styles (B, T) -> with the styles' gains and biases."""
        if self.style_gain is None:
            return x
        gain = self.style_gain[norm][styles].permute(0, 2, 1)[..., None]  # (B, C, T, 1)
        bias = self.style_bias[norm][styles].permute(0, 2, 1)[..., None]
        return x * gain + bias

    def forward(self, x, styles=None):
        """`styles` (B, T) at this block's frame rate: needed when it has style norms."""
        if self.style_gain is not None and styles is None:
            raise ValueError("this block has style norms: give the style of every frame")
        b, _, t, v = x.shape
        y = self.gcn(x).view(b, K_PARTITIONS, self.c_out, t, v)
        y = torch.einsum("bkctj,kij->bcti", y, self.A)
        if self.node_bias is not None:
            y = y + self.node_bias
        y = self.act(self._styled(self.bn1(y), 0, styles))
        y = self._styled(self.bn2(self.tcn(y)), 1, styles)
        res = x if self.residual is None else self._styled(self.residual(x), 2, styles)
        if not self.padded and self.kernel_t > 1:
            res = nn.functional.avg_pool2d(res, kernel_size=(self.kernel_t, 1), stride=1)
        y = y + res
        return self.act(y) if self.final_activation else y


class OutputFilter(nn.Module):
    """The fixed per-style low-pass of core.motion.output_filter as the generator's last,
    non-learned layer (a buffer, no parameters), so every training loss scores the motion
    the numpy runtime ships. Same odd-reflected ends as apply_output_filter."""

    def __init__(self, taps):
        super().__init__()
        self.register_buffer("taps", torch.as_tensor(np.asarray(taps, dtype=np.float32)))

    def forward(self, poses, frame_styles):
        """poses (B, T, V, D), frame_styles (B, T) -> filtered (B, T, V, D)."""
        k = self.taps.shape[1]
        anchor, source, gain, sign = reflection_plan(poses.shape[1], k // 2)
        as_tensor = lambda a, dtype: torch.as_tensor(a, dtype=dtype, device=poses.device)  # noqa: E731
        gain, sign = as_tensor(gain, poses.dtype)[:, None, None], as_tensor(sign, poses.dtype)[:, None, None]
        padded = gain * poses[:, as_tensor(anchor, torch.long)] + sign * poses[:, as_tensor(source, torch.long)]
        windows = padded.unfold(1, k, 1)  # (B, T, V, D, k)
        return torch.einsum("btvdk,btk->btvd", windows, self.taps[frame_styles])


class Generator(nn.Module):
    """GP noise (B, C_noise, T) + style id per latent step (B, T) -> poses (B, 16T, 25, 2).
    With `filter_taps` (styles, K) the output passes through the fixed OutputFilter; with
    `centre_limbs` then through core.motion.midpoints' fixed joint matrix (the neck and
    mid-hip on their pairs' midpoints, as the runtime always puts them; not a parameter,
    not in the state dict)."""

    def __init__(self, num_styles, width=1.0, version=ARCHITECTURE_VERSION, filter_taps=None, style_norms=False,
                 centre_limbs=False):
        super().__init__()
        if version not in ARCHITECTURE_VERSIONS:
            raise ValueError(f"the torch Generator builds architecture versions {ARCHITECTURE_VERSIONS}, not {version}")
        c = lambda n: scaled(n, width)  # noqa: E731
        gain = (lambda ch: ch) if version >= 3 else (lambda ch: None)  # noqa: E731
        self.num_styles = num_styles
        self.width = width
        self.version = version
        self.style_norms = bool(style_norms)
        self.noise_channels = c(512)
        self.style_embedding = nn.Embedding(num_styles, c(512))
        styled = num_styles if style_norms else 0

        def block(*shape, **options):
            return STGCNBlock(*shape, node_bias=True, num_styles=styled, **options)

        self.block1 = block(self.noise_channels + c(512), c(512), 1, 1)
        self.up1_3 = GraphSampling(1, 3, gain(c(512)))
        self.block2 = block(c(512), c(256), 3, 1)
        self.tup1 = nn.ConvTranspose2d(c(256), c(256), kernel_size=(2, 1), stride=(2, 1))
        self.block3 = block(c(256), c(128), 3, 1)
        self.drop3 = nn.Dropout(0.5)
        self.tup2 = nn.ConvTranspose2d(c(128), c(128), kernel_size=(2, 1), stride=(2, 1))
        self.up3_11 = GraphSampling(3, 11, gain(c(128)))
        self.block4 = block(c(128), c(64), 11, 3)
        self.tup3 = nn.ConvTranspose2d(c(64), c(64), kernel_size=(2, 1), stride=(2, 1))
        self.block5 = block(c(64), c(32), 11, 3)
        self.drop5 = nn.Dropout(0.5)
        self.tup4 = nn.ConvTranspose2d(c(32), c(32), kernel_size=(2, 1), stride=(2, 1))
        self.up11_25 = GraphSampling(11, 25, gain(c(32)))
        self.block6 = block(c(32), c(16), 25, 7)
        self.out = block(c(16), 2, 25, 7, final_activation=False)
        self.output_filter = None if filter_taps is None else OutputFilter(filter_taps)
        matrix = torch.as_tensor(CENTRE_LIMBS, dtype=torch.float32) if centre_limbs else None
        self.register_buffer("centre_limbs", matrix, persistent=False)

    def forward(self, noise, step_styles):
        style = self.style_embedding(step_styles).permute(0, 2, 1)  # (B, E, T)
        x = torch.cat([noise, style], dim=1).unsqueeze(-1)  # (B, C, T, 1)
        at = {r: step_styles.repeat_interleave(r, dim=1) for r in (1, 2, 4, 8, 16)} if self.style_norms else {}
        x = self.block1(x, at.get(1))
        x = self.block2(self.up1_3(x), at.get(1))
        x = self.drop3(self.block3(self.tup1(x), at.get(2)))
        x = self.block4(self.up3_11(self.tup2(x)), at.get(4))
        x = self.drop5(self.block5(self.tup3(x), at.get(8)))
        x = self.block6(self.up11_25(self.tup4(x)), at.get(16))
        x = self.out(x, at.get(16))  # (B, 2, 16T, 25)
        poses = x.permute(0, 2, 3, 1)
        if self.output_filter is not None:
            poses = self.output_filter(poses, step_styles.repeat_interleave(FRAMES_PER_STEP, dim=1))
        if self.centre_limbs is not None:
            poses = torch.einsum("ij,btjd->btid", self.centre_limbs, poses)
        return poses


class Discriminator(nn.Module):
    """Poses (B, 64, 25, 2) + style id per frame (B, 64) -> one logit per clip
    (the paper's sigmoid score is sigmoid(logit); training uses BCE on logits)."""

    def __init__(self, num_styles, width=1.0):
        super().__init__()
        c = lambda n: scaled(n, width)  # noqa: E731
        self.num_styles = num_styles
        self.width = width
        self.style_embedding = nn.Embedding(num_styles, NUM_JOINTS)
        self.block1 = STGCNBlock(3, 2, 25, 1)
        self.block2 = STGCNBlock(2, c(32), 25, 33, padded=False)  # 64 -> 32 frames
        self.down25_11 = GraphSampling(25, 11)
        self.block3 = STGCNBlock(c(32), c(64), 11, 17, padded=False)  # -> 16
        self.drop3 = nn.Dropout(0.25)
        self.block4 = STGCNBlock(c(64), c(128), 11, 9, padded=False)  # -> 8
        self.down11_3 = GraphSampling(11, 3)
        self.block5 = STGCNBlock(c(128), c(256), 3, 5, padded=False)  # -> 4
        self.drop5 = nn.Dropout(0.25)
        self.block6 = STGCNBlock(c(256), 1, 3, 4, padded=False, final_activation=False)  # -> 1
        self.down3_1 = GraphSampling(3, 1)

    def forward(self, poses, frame_styles):
        if poses.shape[1] != WINDOW_FRAMES:
            raise ValueError(f"the discriminator takes {WINDOW_FRAMES}-frame clips, got {poses.shape[1]}")
        x = poses.permute(0, 3, 1, 2)  # (B, 2, T, V)
        style = self.style_embedding(frame_styles).unsqueeze(1)  # (B, 1, T, V)
        x = torch.cat([x, style], dim=1)
        x = self.block2(self.block1(x))
        x = self.drop3(self.block3(self.down25_11(x)))
        x = self.block4(x)
        x = self.drop5(self.block5(self.down11_3(x)))
        x = self.down3_1(self.block6(x))  # (B, 1, 1, 1)
        return x.flatten()


def architecture_of(generator_state):
    """The architecture version of a Generator state dict (v3 is the one with gains)."""
    return 3 if any(name.endswith("node_gain") for name in generator_state) else 2


def has_style_norms(generator_state):
    """Whether a Generator state dict has a gain and bias per style after its batch norms."""
    return any(name.endswith("style_gain") for name in generator_state)


def filter_taps_of(generator_state):
    """The output filter's taps in a Generator state dict (numpy), or None."""
    taps = generator_state.get("output_filter.taps")
    return None if taps is None else taps.detach().cpu().numpy()


def xavier_init(module):
    """Xavier-normal on every conv weight (as the original); embeddings N(0, 1);
    graph-sampling weights keep their mean-of-covered-nodes start."""
    for m in module.modules():
        if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d, nn.Linear)):
            nn.init.xavier_normal_(m.weight)
            if m.bias is not None:
                nn.init.zeros_(m.bias)
        elif isinstance(m, nn.Embedding):
            nn.init.normal_(m.weight, 0.0, 1.0)


def balanced_class_weights(styles, num_styles):
    """Cross-entropy weights that make every present style count equally (absent ones 0)."""
    counts = np.bincount(styles, minlength=num_styles).astype(np.float64)
    return np.where(counts > 0, counts.sum() / np.maximum(counts, 1) / np.count_nonzero(counts), 0.0)


def mirrored_training_step(model, opt, loss_fn, x, labels, rng, mirror):
    """One optimiser step of a style classifier on clips x, a random half of them (one
    `rng` draw per clip) replaced by `mirror(clips)`. Returns the loss summed over clips."""
    flip = torch.from_numpy(rng.random(len(x)) < 0.5)
    if flip.any():
        x = x.clone()
        x[flip] = mirror(x[flip])
    opt.zero_grad()
    loss = loss_fn(model(x), labels)
    loss.backward()
    opt.step()
    return float(loss.detach()) * len(x)


@torch.no_grad()
def recalibrate_batch_norm(model, inputs, batch, forward=None):
    """Replace the running BatchNorm statistics by exact averages over `inputs` (passed
    through `forward`, default the model, in batches): with few batches per epoch the
    momentum estimates lag far behind the trained weights."""
    norms = [m for m in model.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average
    model.train()
    forward = forward or model
    for i in range(0, len(inputs), batch):
        forward(inputs[i:i + batch])
    for m in norms:
        m.momentum = 0.1


def count_parameters(module):
    return sum(p.numel() for p in module.parameters())
