"""A style classifier of real motion whose cross-entropy on generated clips is an extra
generator loss (`python -m core train gan --style-weight W`); frozen by default, or kept
learning with a class "generated" (`--judge-mode adversarial`, see JUDGE_MODES).

Why: with the L1 and adversarial terms alone the generator's ballet was called salsa by
every classifier trained on real data (GAN-test ballet 0.12); the conditional
discriminator does not enforce the style strongly enough. This judge is trained at the
start of a run, on the run's training split only, then frozen or kept learning; the
generator is pushed towards clips the judge gives their own style.

It is deliberately a different kind of network from the evaluation's ST-GCN (a plain
temporal CNN over all joints at once, no skeleton graph), so that GAN-test / GAN-train,
which use the ST-GCN, measure style rather than how well the generator learned to fool
this one network.
"""

import time

import numpy as np

from ..errors import DanceError
from ..skeleton import MID_HIP, MIRROR, NUM_JOINTS

VELOCITY_SCALE = 2.0  # per-step displacements are small: bring them near the positions' scale


# How the judge low-passes its input before taking every 2nd frame. "box4" (4-frame means,
# used by the shipped model) leaks: its side lobe passes 8-10 Hz at a quarter amplitude,
# and decimation folds that into 2-4 Hz, where it looks like real movement, so the
# generator could win the style loss with jitter. "binomial" (1 4 6 4 1)/16 passes 8 Hz at
# 0.06 and 10 Hz at 0.005.
JUDGE_FILTERS = ("box4", "binomial")

# "frozen": trained on real motion once, then fixed (the previous default model). Measured:
# once the jitter it was pleased with is blocked, later epochs drift to salsa while this
# judge's loss stays ~0.03, so the generator had found what fools this one fixed network.
# "adversarial": the same judge, pre-trained the same way, gains a class "generated" and
# keeps learning during the GAN run on real clips (their style) and generated ones
# ("generated"), so a trick that fools it stops working once it is used. The shipped model's
# recipe: GAN-test 0.58 vs 0.48 frozen, ballet 0.61 vs 0.29 (assets/models/generator.md).
JUDGE_MODES = ("frozen", "adversarial")
JUDGE_LEARNING_RATE = 2e-4  # the adversarial judge's Adam, as the discriminator's


def judge_input(torch, clips, input_filter="box4"):
    """(B, T, 25, 2) tensor in body units -> (B, 100, T // 2): positions relative to the
    clip's first mid-hip, low-passed and taken every 2 frames, and their per-step
    displacements. Differentiable. The low-pass hides frame-to-frame jitter from the judge,
    so the generator cannot win its loss with jitter (the runtime smooths that away)."""
    f = torch.nn.functional
    b, t = clips.shape[:2]
    rel = (clips - clips[:, :1, MID_HIP:MID_HIP + 1]).reshape(b, t, 2 * NUM_JOINTS).transpose(1, 2)
    if input_filter == "box4":
        rel = f.avg_pool1d(rel, kernel_size=4, stride=2, padding=1, count_include_pad=False)
    elif input_filter == "binomial":
        kernel = torch.tensor([1.0, 4.0, 6.0, 4.0, 1.0], dtype=rel.dtype, device=rel.device) / 16
        channels = rel.shape[1]
        rel = f.conv1d(f.pad(rel, (2, 2), mode="replicate"), kernel.expand(channels, 1, 5), stride=2,
                       groups=channels)
    else:
        raise DanceError(f"unknown style judge filter {input_filter!r}: choose one of {', '.join(JUDGE_FILTERS)}")
    vel = torch.cat([torch.zeros_like(rel[..., :1]), rel[..., 1:] - rel[..., :-1]], dim=2)
    return torch.cat([rel, vel * VELOCITY_SCALE], dim=1)


def build_judge(num_styles, channels=64, input_filter="box4"):
    import torch
    from torch import nn

    class MotionStyleJudge(nn.Module):
        def __init__(self):
            super().__init__()
            c = channels
            self.net = nn.Sequential(
                nn.Conv1d(4 * NUM_JOINTS, c, 5, padding=2), nn.BatchNorm1d(c), nn.ReLU(),
                nn.Conv1d(c, c, 5, stride=2, padding=2), nn.BatchNorm1d(c), nn.ReLU(),
                nn.Conv1d(c, c, 5, padding=2), nn.BatchNorm1d(c), nn.ReLU(),
                nn.Dropout(0.3),
            )
            self.head = nn.Linear(c, num_styles)

        def forward(self, clips):
            return self.head(self.net(judge_input(torch, clips, input_filter)).mean(dim=2))

    return MotionStyleJudge()


def add_generated_class(model):
    """A K-style judge -> K styles + "generated" (the last logit), trainable. The new logit
    starts at 0, so the judge starts as the classifier of real motion it was. It stays in
    eval mode: batch norm keeps the real data's statistics (a batch of generated clips
    cannot be recognised by its own batch statistics) and dropout is off."""
    import torch

    old = model.head
    head = torch.nn.Linear(old.in_features, old.out_features + 1)
    with torch.no_grad():
        head.weight.zero_()
        head.bias.zero_()
        head.weight[:-1] = old.weight
        head.bias[:-1] = old.bias
    model.head = head
    model.eval()
    for p in model.parameters():
        p.requires_grad_(True)
    return model


def _mirror(torch, clips):
    """Left/right mirror of (B, T, 25, 2) clips about the first mid-hip's x."""
    out = clips[:, :, list(MIRROR)].clone()
    out[..., 0] = 2 * clips[:, :1, MID_HIP:MID_HIP + 1, 0] - out[..., 0]
    return out


def train_judge(windows, styles, num_styles, seed, epochs=6, batch=64, lr=2e-3, augment=None, log=None,
                input_filter="box4"):
    """Train on (M, T, 25, 2) windows with style ids, class-balanced, random mirroring and
    `augment(rng, count, frames)` displacements (the GAN's limb noise) if given. Returns
    the frozen model in eval mode. Same seed, same judge."""
    import torch

    styles = np.asarray(styles, dtype=np.int64)
    if len(windows) != len(styles) or len(np.unique(styles)) < 2:
        raise DanceError("the style judge needs windows of at least 2 styles, one style id per window")
    with torch.random.fork_rng():  # the caller's torch random stream stays as it was
        torch.manual_seed(seed)
        return _train(windows, styles, num_styles, seed, epochs, batch, lr, augment, log, input_filter)


def _train(windows, styles, num_styles, seed, epochs, batch, lr, augment, log, input_filter):
    import torch

    from ..motion.models import balanced_class_weights, mirrored_training_step, recalibrate_batch_norm

    rng = np.random.default_rng([seed, 7])
    model = build_judge(num_styles, input_filter=input_filter)
    weights = balanced_class_weights(styles, num_styles)
    loss_fn = torch.nn.CrossEntropyLoss(weight=torch.tensor(weights, dtype=torch.float32))
    opt = torch.optim.Adam(model.parameters(), lr=lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, epochs))
    data = torch.from_numpy(np.ascontiguousarray(windows, dtype=np.float32))
    labels = torch.from_numpy(styles)
    start = time.time()
    for epoch in range(epochs):
        model.train()
        order = torch.randperm(len(labels))
        total = 0.0
        for i in range(0, len(order) - 1, batch):
            idx = order[i:i + batch]
            x = data[idx]
            if augment is not None:
                x = x + torch.from_numpy(augment(rng, len(idx), x.shape[1]))
            total += mirrored_training_step(model, opt, loss_fn, x, labels[idx], rng, lambda c: _mirror(torch, c))
        sched.step()
        if log:
            log(f"style judge epoch {epoch + 1}/{epochs}: loss {total / len(order):.3f} ({time.time() - start:.0f} s)")
    recalibrate_batch_norm(model, data, batch)
    return freeze(model)


def freeze(model):
    model.eval()
    for p in model.parameters():
        p.requires_grad_(False)
    return model


def judge_accuracy(model, windows, styles, batch=256):
    """{style id: recall} of the judge on (M, T, 25, 2) windows, on the judge's device."""
    import torch

    styles = np.asarray(styles)
    device = next(model.parameters()).device
    with torch.no_grad():
        pred = np.concatenate([
            model(torch.from_numpy(np.ascontiguousarray(windows[i:i + batch], dtype=np.float32)).to(device))
            .argmax(1).cpu().numpy() for i in range(0, len(windows), batch)])
    return {int(s): float(np.mean(pred[styles == s] == s)) for s in np.unique(styles)}
