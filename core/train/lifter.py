"""`python -m core train lifter`: the learned 2D-to-3D lifter (core.lift.learned) trained
in torch on CMU motion capture seen by virtual cameras (core.lift.views), on the
training trials only (core.lift.mocap: the GAN's own held-out trials stay held out).

Each step draws `batch` windows: a training trial (styles weighted by the square root
of their frames, so ballet and pop are not drowned by salsa), a start, a playback speed
(0.8-1.25x), a camera and a mirror; the 2D is put in body units and damaged like
generated poses (views.corrupt); the network sees `receptive_field + frames - 1` input
frames and predicts `frames` output frames (edge frames replicated, as at inference).

Loss (3D torso units): mean per-joint position error; + `--bone-weight` x (each bone's
error against its true length + its spread over the window's frames); + `--symmetry-weight`
x |left - right| of mirrored bones; + `--velocity-weight` x the error of the frame-to-frame
motion (against jitter and depth flips); + `--feet-velocity-weight` x the same error on the feet's
eight joints alone (their depth is what makes a lifted planted foot slide); + `--planted-weight` x
that error on the frames where the truth has the foot planted (core.lift.quality.planted_feet).
`--views` picks the camera kinds drawn (views.VIEW_KINDS; `gan` alone: the GAN rig's, the views
generated dances are drawn from). Every random draw comes from (seed, epoch), so a
resumed run continues exactly; a checkpoint and an exported RUN/lifter.npz are written
after every epoch, and RUN/log.jsonl holds the losses and the held-out MPJPE (mm).

`--init OTHER_RUN/checkpoint.pt` fine-tunes another run's network with this run's schedule
(a fresh optimizer); a wider `--channels` widens it first without changing what it computes
(widen_state), so a wider lifter starts from a trained one instead of from scratch. `--init
lifter.npz` starts from an exported network (the shipped one), whose batch norms are folded into
its convolutions: they come back as identities plus the folded biases and stay frozen (their
statistics are not updated and batch statistics are never used), so the fine-tune starts from
exactly what the file computes."""

import json
import os
import pickle
import sys
import time

import numpy as np

from ..atomic import write_atomically
from ..errors import DanceError
from ..lift import learned, quality, views
from ..lift.lifting import FOOT_JOINTS, FROM, TO
from ..lift.mocap import LIFTER_FPS, load_mocap
from ..skeleton import EDGES, MIRROR
from ..weights import load_weights, save_weights

CHECKPOINT = "checkpoint.pt"
LOG = "log.jsonl"
EXPORT = "lifter.npz"
BN_EPS = 1e-5
VAL_WINDOWS = 192
SETTINGS = ("seed", "channels", "filter_widths", "dropout", "batch", "frames", "steps_per_epoch", "lr",
            "final_lr", "epochs", "bone_weight", "symmetry_weight", "velocity_weight", "max_yaw", "noise",
            "data", "fps", "init", "views", "feet_velocity_weight", "frozen_norm", "planted_weight")
# what a run from before a setting existed ran with
SETTING_DEFAULTS = {"init": None, "views": list(views.VIEW_KINDS), "feet_velocity_weight": 0.0, "frozen_norm": False,
                    "planted_weight": 0.0}
RESUME_MAY_CHANGE = ("epochs",)  # a longer run: the learning rate then decays over the new count


def _mirrored_bones():
    index = {(a, b): e for e, (a, b) in enumerate(EDGES)}
    pairs = []
    for e, (a, b) in enumerate(EDGES):
        m = index.get((MIRROR[a], MIRROR[b]))
        if m is not None and m > e:
            pairs.append((e, m))
    return np.array(pairs)


MIRRORED_BONES = _mirrored_bones()
FEET = [j for side in ("left", "right") for j in FOOT_JOINTS[side]]
FEET_MASKS = np.array([[j in FOOT_JOINTS[side] for j in range(25)] for side in ("left", "right")])  # (2, 25)


def add_train_parser(sub):
    p = sub.add_parser("lifter", help="train the learned 2D-to-3D lifter on CMU motion capture")
    p.add_argument("--data", required=True, help="CMU motion-capture folder (NN.asf + NN_MM.amc)")
    p.add_argument("--out", required=True, help="run folder (checkpoint, log, exported lifter.npz)")
    p.add_argument("--cache", default=None, help="folder for the prepared 3D motion (default RUN/cache)")
    p.add_argument("--epochs", type=int, default=40)
    p.add_argument("--steps-per-epoch", type=int, default=150)
    p.add_argument("--batch", type=int, default=64, help="windows per step")
    p.add_argument("--frames", type=int, default=32, help="output frames per window")
    p.add_argument("--channels", type=int, default=256)
    p.add_argument("--filter-widths", default="3,3,3,3",
                   help="comma-separated odd widths; the receptive field is their product (3,3,3,3: 81 frames)")
    p.add_argument("--dropout", type=float, default=0.2)
    p.add_argument("--lr", type=float, default=1e-3)
    p.add_argument("--final-lr", type=float, default=1e-4, help="learning rate of the last epoch (exponential decay)")
    p.add_argument("--bone-weight", type=float, default=0.5)
    p.add_argument("--symmetry-weight", type=float, default=0.5)
    p.add_argument("--velocity-weight", type=float, default=1.0)
    p.add_argument("--feet-velocity-weight", type=float, default=0.0,
                   help="extra weight of the frame-to-frame motion error of the feet's joints")
    p.add_argument("--planted-weight", type=float, default=0.0,
                   help="extra weight of that error on the frames where the truth has the foot planted")
    p.add_argument("--views", default=",".join(views.VIEW_KINDS),
                   help=f"camera kinds drawn for training pairs, comma-separated, of {', '.join(views.VIEW_KINDS)}")
    p.add_argument("--max-yaw", type=float, default=60.0, help="camera yaw range (degrees) around the dancer's facing")
    p.add_argument("--noise", type=float, default=1.0, help="strength of the generated-pose damage (0: clean 2D)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1, help="torch CPU threads")
    p.add_argument("--max-minutes", type=float, default=None, help="stop after the epoch that passes this wall time")
    p.add_argument("--init", default=None,
                   help="start from the network of another run's checkpoint.pt or of an exported lifter.npz (same "
                        "--filter-widths; a larger --channels widens it first), with a fresh optimizer and this "
                        "run's learning-rate schedule; from a .npz the batch norms stay frozen")
    p.add_argument("--resume", action="store_true",
                   help="continue from RUN/checkpoint.pt (with the same settings; --epochs may grow, the learning "
                        "rate then decays over the new count)")
    p.set_defaults(run=run)
    return p


def parse_views(text):
    kinds = [k.strip() for k in str(text).split(",") if k.strip()]
    unknown = [k for k in kinds if k not in views.VIEW_KINDS]
    if not kinds or unknown:
        raise DanceError(f"--views must be camera kinds of {', '.join(views.VIEW_KINDS)}, comma-separated; "
                         f"got '{text}'")
    return list(dict.fromkeys(kinds))


def parse_widths(text):
    try:
        widths = tuple(int(w) for w in str(text).split(","))
    except ValueError:
        raise DanceError(f"--filter-widths must be comma-separated odd numbers, e.g. 3,3,3,3; got '{text}'") from None
    if not widths or any(w < 1 or w % 2 == 0 for w in widths):
        raise DanceError(f"--filter-widths must be odd positive numbers, e.g. 3,3,3,3; got '{text}'")
    return widths


# ---------------------------------------------------------------- model

def make_model(channels, filter_widths, dropout=0.2):
    """The torch network of core.lift.learned (batch norm not yet folded)."""
    import torch
    from torch import nn

    class TemporalLifter(nn.Module):
        def __init__(self):
            super().__init__()
            self.channels, self.filter_widths = int(channels), tuple(filter_widths)
            self.expand = nn.Conv1d(learned.IN_CHANNELS, channels, filter_widths[0], bias=False)
            self.expand_bn = nn.BatchNorm1d(channels, momentum=0.1, eps=BN_EPS)
            self.dilated, self.dilated_bn, self.point, self.point_bn = (nn.ModuleList() for _ in range(4))
            dilation = filter_widths[0]
            self.pads = []
            for width in filter_widths[1:]:
                self.pads.append((width - 1) * dilation // 2)
                self.dilated.append(nn.Conv1d(channels, channels, width, dilation=dilation, bias=False))
                self.dilated_bn.append(nn.BatchNorm1d(channels, momentum=0.1, eps=BN_EPS))
                self.point.append(nn.Conv1d(channels, channels, 1, bias=False))
                self.point_bn.append(nn.BatchNorm1d(channels, momentum=0.1, eps=BN_EPS))
                dilation *= width
            self.shrink = nn.Conv1d(channels, learned.OUT_CHANNELS, 1)
            self.drop = nn.Dropout(dropout)

        def forward(self, x):
            """(B, T, 48) -> (B, T - receptive field + 1, 72)."""
            h = x.transpose(1, 2)
            h = self.drop(torch.relu(self.expand_bn(self.expand(h))))
            for i, pad in enumerate(self.pads):
                res = h[:, :, pad:h.shape[2] - pad]
                h = self.drop(torch.relu(self.dilated_bn[i](self.dilated[i](h))))
                h = res + self.drop(torch.relu(self.point_bn[i](self.point[i](h))))
            return self.shrink(h).transpose(1, 2)

    return TemporalLifter()


def _fold(conv, bn):
    w = conv.weight.detach().double().cpu().numpy()
    scale = (bn.weight.detach().double() / (bn.running_var.detach().double() + bn.eps).sqrt()).cpu().numpy()
    bias = (bn.bias.detach().double().cpu().numpy() - bn.running_mean.detach().double().cpu().numpy() * scale)
    return (w * scale[:, None, None]).astype(np.float32), bias.astype(np.float32)


def exported_arrays(model):
    """Batch norm folded into the convolutions: the arrays of core.lift.learned.layer_shapes."""
    arrays = {}
    arrays["expand.w"], arrays["expand.b"] = _fold(model.expand, model.expand_bn)
    for i in range(len(model.pads)):
        arrays[f"block{i}.dilated.w"], arrays[f"block{i}.dilated.b"] = _fold(model.dilated[i], model.dilated_bn[i])
        arrays[f"block{i}.point.w"], arrays[f"block{i}.point.b"] = _fold(model.point[i], model.point_bn[i])
    arrays["shrink.w"] = model.shrink.weight.detach().cpu().numpy().astype(np.float32)
    arrays["shrink.b"] = model.shrink.bias.detach().cpu().numpy().astype(np.float32)
    return arrays


def export_lifter(model, path, fps=LIFTER_FPS, extra=None):
    meta = {"kind": learned.KIND, "architecture_version": 1, "channels": model.channels,
            "filter_widths": list(model.filter_widths), "fps": float(fps),
            "input": "24 joints (BODY_25 without MidHip) minus the mid-hip, / the median 2D torso length",
            "output": "24 joints minus the mid-hip, avatar frame (X right, Y away from the camera, Z up), "
                      "3D torso lengths"}
    meta.update(extra or {})
    save_weights(path, exported_arrays(model), meta)
    return path


def parameter_count(model):
    return int(sum(p.numel() for p in model.parameters()))


# ---------------------------------------------------------------- data

def _take(sequence, first, count, speed):
    """`count` frames of (T, 25, 3) from fractional frame `first` every `speed` frames,
    linearly interpolated; frames beyond the ends repeat the end frames."""
    pos = np.clip(first + np.arange(count) * speed, 0, len(sequence) - 1)
    lo = np.floor(pos).astype(np.int64)
    hi = np.minimum(lo + 1, len(sequence) - 1)
    frac = (pos - lo)[:, None, None]
    return sequence[lo] * (1.0 - frac) + sequence[hi] * frac


def make_pair(sequence, rng, length, out_frames, max_yaw, noise, speed_range=(0.8, 1.25), view=None, first=None,
              kinds=views.VIEW_KINDS, with_planted=False):
    """One training pair from a (T, 25, 3) world sequence: (x (length, 48) float32,
    y (out_frames, 25, 3) root-relative avatar-frame truth, 3D torso units, torso metres)
    and, with_planted, (out_frames, 2) bool where the truth has each foot planted."""
    speed = rng.uniform(*speed_range) if speed_range else 1.0
    half = (length - out_frames) // 2
    if first is None:
        span = (length - 1) * speed
        first = rng.uniform(-half * speed, max(len(sequence) - 1 - span + half * speed, -half * speed))
    world = _take(sequence, first, length, speed)
    view = view or views.sample_view(world, rng, max_yaw=max_yaw, kinds=tuple(kinds))
    image, avatar = views.render(world, view)
    poses = views.corrupt(views.body_units(image), rng, noise)
    truth = avatar[half:half + out_frames]
    rel = truth - truth[:, 8:9]
    torso = float(np.median(np.linalg.norm(rel[:, 1], axis=-1)))
    pair = (learned.network_input(poses), rel / max(torso, 1e-6), torso)
    if with_planted:  # the window's own floor; frames are LIFTER_FPS apart whatever the playback speed
        return pair + (quality.planted_feet(truth, LIFTER_FPS),)
    return pair


class PairSampler:
    """Batches of training pairs from the training trials of a MocapSet."""

    def __init__(self, mocap, indices, receptive_field, out_frames, max_yaw, noise, kinds=views.VIEW_KINDS,
                 with_planted=False):
        self.mocap, self.indices = mocap, list(indices)
        if not self.indices:
            raise DanceError("no training trials: the motion-capture folder has only held-out trials")
        self.length = receptive_field + out_frames - 1
        self.out_frames, self.max_yaw, self.noise, self.kinds = out_frames, max_yaw, noise, tuple(kinds)
        self.with_planted = with_planted
        frames = np.array([len(mocap.sequences[i]) for i in self.indices], dtype=np.float64)
        styles = [mocap.styles[i] for i in self.indices]
        style_frames = {s: frames[[k for k, t in enumerate(styles) if t == s]].sum() for s in set(styles)}
        # within a style by frames; styles by the square root of their frames
        weights = np.array([f / style_frames[s] * np.sqrt(style_frames[s]) for f, s in zip(frames, styles)])
        self.weights = weights / weights.sum()

    def batch(self, rng, size):
        """(x (B, length, 48), y (B, out_frames, 25, 3), planted (B, out_frames, 2) bool, or None
        unless the sampler was made with_planted: the test is a third of a batch's time)."""
        xs, ys, planted = [], [], []
        for i in rng.choice(self.indices, size=size, p=self.weights):
            pair = make_pair(self.mocap.sequences[i], rng, self.length, self.out_frames, self.max_yaw,
                             self.noise, kinds=self.kinds, with_planted=self.with_planted)
            xs.append(pair[0])
            ys.append(pair[1])
            planted.append(pair[3] if self.with_planted else None)
        return np.stack(xs), np.stack(ys).astype(np.float32), np.stack(planted) if self.with_planted else None


def validation_pairs(mocap, receptive_field, out_frames, count=VAL_WINDOWS, seed=12345):
    """Fixed held-out windows (same for every epoch and run): undamaged 2D, speed 1,
    +-60 degree cameras; (x, y, torso metres)."""
    rng = np.random.default_rng(seed)
    indices = mocap.split("val")
    length = receptive_field + out_frames - 1
    xs, ys, torsos = [], [], []
    for k in range(count):
        seq = mocap.sequences[indices[k % len(indices)]]
        x, y, t = make_pair(seq, rng, length, out_frames, 60.0, 0.0, speed_range=None)
        xs.append(x)
        ys.append(y)
        torsos.append(t)
    return np.stack(xs), np.stack(ys).astype(np.float32), np.array(torsos, dtype=np.float32)


# ---------------------------------------------------------------- training

def lifter_loss(torch, pred_flat, truth, weights, planted=None):
    """pred_flat (B, T, 72), truth (B, T, 25, 3), planted (B, T, 2) bool or None -> (total, parts dict)."""
    b, t = pred_flat.shape[:2]
    pred = torch.zeros_like(truth)
    pred[:, :, list(learned.INPUT_JOINTS)] = pred_flat.reshape(b, t, len(learned.INPUT_JOINTS), 3)
    mpjpe = (pred - truth).norm(dim=-1).mean()
    frm, to = list(FROM), list(TO)
    lengths = (pred[:, :, to] - pred[:, :, frm]).norm(dim=-1)  # (B, T, 24)
    true_lengths = (truth[:, :, to] - truth[:, :, frm]).norm(dim=-1)
    bone = (lengths - true_lengths).abs().mean() + lengths.std(dim=1).mean()
    left, right = list(MIRRORED_BONES[:, 0]), list(MIRRORED_BONES[:, 1])
    symmetry = (lengths[:, :, left] - lengths[:, :, right]).abs().mean()
    motion_error = ((pred[:, 1:] - pred[:, :-1]) - (truth[:, 1:] - truth[:, :-1])).norm(dim=-1)  # (B, T-1, 25)
    velocity = motion_error.mean()
    feet_velocity = motion_error[:, :, FEET].mean()
    planted_velocity = motion_error.new_zeros(())
    if planted is not None:  # each foot's joints on the steps where that foot is planted at both ends
        held = planted[:, 1:] & planted[:, :-1]  # (B, T-1, 2)
        feet = torch.from_numpy(FEET_MASKS).to(held.device)  # (2, 25)
        mask = (held[..., :, None] & feet[None, None]).any(dim=2).to(motion_error.dtype)  # (B, T-1, 25)
        planted_velocity = (motion_error * mask).sum() / mask.sum().clamp(min=1.0)
    total = (mpjpe + weights["bone"] * bone + weights["symmetry"] * symmetry + weights["velocity"] * velocity
             + weights.get("feet_velocity", 0.0) * feet_velocity + weights.get("planted", 0.0) * planted_velocity)
    return total, {"loss": float(total.detach()), "mpjpe": float(mpjpe.detach()), "bone": float(bone.detach()),
                   "symmetry": float(symmetry.detach()), "velocity": float(velocity.detach()),
                   "feet_velocity": float(feet_velocity.detach()), "planted_velocity": float(planted_velocity.detach())}


class LifterTrainer:
    def __init__(self, mocap, config):
        import torch

        self.torch = torch
        self.config = dict(config)
        self.widths = tuple(config["filter_widths"])
        self.rf = learned.receptive_field(self.widths)
        torch.manual_seed(config["seed"])
        self.model = make_model(config["channels"], self.widths, config["dropout"])
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=config["lr"], amsgrad=True)
        self.sampler = PairSampler(mocap, mocap.split("train"), self.rf, config["frames"], config["max_yaw"],
                                   config["noise"], kinds=config.get("views", views.VIEW_KINDS),
                                   with_planted=config.get("planted_weight", 0.0) > 0)
        self.val = validation_pairs(mocap, self.rf, config["frames"]) if mocap.split("val") else None
        self.weights = {"bone": config["bone_weight"], "symmetry": config["symmetry_weight"],
                        "velocity": config["velocity_weight"], "feet_velocity": config.get("feet_velocity_weight", 0.0),
                        "planted": config.get("planted_weight", 0.0)}
        self.epoch = 0

    def train_mode(self):
        """Dropout on; batch norms too, unless the run keeps them frozen (--init from an exported file)."""
        self.model.train()
        if self.config.get("frozen_norm"):
            for module in self.model.modules():
                if isinstance(module, self.torch.nn.BatchNorm1d):
                    module.eval()

    def lr_at(self, epoch):
        c = self.config
        if c["epochs"] <= 1:
            return c["lr"]
        return c["lr"] * (c["final_lr"] / c["lr"]) ** (epoch / (c["epochs"] - 1))

    def train_epoch(self, progress=None):
        torch, c = self.torch, self.config
        rng = np.random.default_rng([c["seed"], self.epoch])
        torch.manual_seed(c["seed"] * 100003 + self.epoch)
        for group in self.optimizer.param_groups:
            group["lr"] = self.lr_at(self.epoch)
        self.train_mode()
        sums = {}
        for step in range(c["steps_per_epoch"]):
            x, y, planted = self.sampler.batch(rng, c["batch"])
            pred = self.model(torch.from_numpy(x))
            held = None if planted is None else torch.from_numpy(planted)
            loss, parts = lifter_loss(torch, pred, torch.from_numpy(y), self.weights, held)
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            for k, v in parts.items():
                sums[k] = sums.get(k, 0.0) + v
            if progress:
                progress.update(self.epoch + 1, self.epoch * c["steps_per_epoch"] + step + 1,
                                {k: v / (step + 1) for k, v in sums.items()})
        self.epoch += 1
        return {k: v / c["steps_per_epoch"] for k, v in sums.items()}

    def validate(self):
        """Held-out MPJPE in mm (root-relative, joints in metres via each window's torso)."""
        if self.val is None:
            return None
        torch = self.torch
        x, y, torso = self.val
        self.model.eval()
        with torch.no_grad():
            pred = self.model(torch.from_numpy(x)).numpy()
        self.train_mode()
        pred = learned.network_output(pred.reshape(-1, pred.shape[-1])).reshape(y.shape)
        err = np.linalg.norm(pred - y, axis=-1).mean(axis=(1, 2)) * torso
        return float(1000 * err.mean())

    def state(self):
        return {"model": self.model.state_dict(), "optimizer": self.optimizer.state_dict(), "epoch": self.epoch,
                "config": self.config}

    def load_state(self, state):
        self.model.load_state_dict(state["model"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.epoch = int(state["epoch"])


def exported_state(arrays, channels, filter_widths, torch):
    """make_model's state dict that computes what an exported network (core.lift.learned
    arrays, batch norm folded) computes, in eval mode: each batch norm an identity (mean 0,
    variance 1 - eps, weight 1) whose bias is the folded bias."""
    def norm(prefix, bias):
        return {f"{prefix}.weight": torch.ones(channels), f"{prefix}.bias": torch.from_numpy(np.array(bias)),
                f"{prefix}.running_mean": torch.zeros(channels),
                f"{prefix}.running_var": torch.full((channels,), 1.0 - BN_EPS),
                f"{prefix}.num_batches_tracked": torch.tensor(0)}

    state = {"expand.weight": torch.from_numpy(np.array(arrays["expand.w"])), **norm("expand_bn", arrays["expand.b"])}
    for i in range(len(filter_widths) - 1):
        for part, layers in (("dilated", "dilated"), ("point", "point")):
            state[f"{layers}.{i}.weight"] = torch.from_numpy(np.array(arrays[f"block{i}.{part}.w"]))
            state.update(norm(f"{layers}_bn.{i}", arrays[f"block{i}.{part}.b"]))
    state["shrink.weight"] = torch.from_numpy(np.array(arrays["shrink.w"]))
    state["shrink.bias"] = torch.from_numpy(np.array(arrays["shrink.b"]))
    return state


def _exported_source(path, torch):
    """(source config, model state) of an exported lifter .npz."""
    arrays, meta = load_weights(path, learned.KIND, learned.ARCHITECTURE_VERSIONS)
    lifter = learned.LearnedLifter(arrays, meta, path)  # checks the shapes against its metadata
    source = {"channels": lifter.channels, "filter_widths": list(lifter.filter_widths)}
    return source, exported_state(arrays, lifter.channels, lifter.filter_widths, torch)


def init_network(trainer, path, torch):
    """Load the network (not the optimizer or epoch) of another run's checkpoint, or of an
    exported lifter .npz, into `trainer`; a narrower source network is widened to this
    run's --channels first (widen_state: the same function, more channels to learn with)."""
    if not os.path.isfile(path):
        raise DanceError(f"--init: {path} is not a file; give a run folder's {CHECKPOINT} or an exported lifter.npz")
    if path.endswith(".npz"):
        source, model_state = _exported_source(path, torch)
        return _load_source(trainer, path, source, model_state, torch)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
        source = state["config"]
    except (OSError, RuntimeError, KeyError, TypeError, ValueError, pickle.UnpicklingError) as exc:
        raise DanceError(f"--init: {path} is not a lifter run's {CHECKPOINT} (torch could not read it: "
                         f"{type(exc).__name__}); give RUN/{CHECKPOINT} of a `train lifter` run") from None
    return _load_source(trainer, path, source, state["model"], torch)


def _load_source(trainer, path, source, model_state, torch):
    if list(source["filter_widths"]) != list(trainer.config["filter_widths"]):
        raise DanceError(f"--init: {path} has filter widths {source['filter_widths']}, this run "
                         f"{trainer.config['filter_widths']}: pass the same --filter-widths")
    if source["channels"] > trainer.config["channels"]:
        raise DanceError(f"--init: {path} has {source['channels']} channels, more than this run's "
                         f"{trainer.config['channels']}: pass --channels {source['channels']} or more")
    if source["channels"] < trainer.config["channels"]:
        rng = np.random.default_rng([trainer.config["seed"], 7])
        model_state = widen_state(model_state, trainer.config["channels"], rng, torch)
    trainer.model.load_state_dict(model_state)


def widen_state(state, channels, rng, torch, jitter=1e-3):
    """Net2WiderNet (Chen et al. 2016) for make_model's network: every layer's channels
    grow to `channels`, each new channel a copy of a random old one; the layers that read
    a copied channel share its weight among the copies, so the widened network computes
    the same function (in eval mode; exactly with jitter 0) and dropout then breaks the
    copies apart. `jitter` (relative to a layer's mean |weight|) perturbs the copies'
    incoming weights a little."""
    old = state["expand.weight"].shape[0]
    source = np.concatenate([np.arange(old), rng.integers(0, old, channels - old)])
    counts = torch.from_numpy(np.bincount(source, minlength=old)[source].astype(np.float32))
    index = torch.from_numpy(source)
    copied = torch.from_numpy(np.arange(channels) >= old)[:, None, None]  # the new channels' rows
    out = {}
    for name, value in state.items():
        layer, _, part = name.rpartition(".")
        if part == "num_batches_tracked":
            out[name] = value
            continue
        v = value
        if layer.startswith("shrink"):
            if part == "weight":
                v = v[:, index] / counts[None, :, None]
            out[name] = v
            continue
        v = v[index]  # output channels (conv weight rows, batch-norm vectors)
        if part == "weight" and v.dim() == 3:
            if not layer.startswith("expand"):
                v = v[:, index] / counts[None, :, None]
            noise = torch.from_numpy(rng.normal(size=tuple(v.shape)).astype(np.float32))
            v = v + jitter * v.abs().mean() * noise * copied
        out[name] = v
    return out


def _config(args):
    return {"seed": args.seed, "channels": args.channels, "filter_widths": list(parse_widths(args.filter_widths)),
            "dropout": args.dropout, "batch": args.batch, "frames": args.frames,
            "steps_per_epoch": args.steps_per_epoch, "lr": args.lr, "final_lr": args.final_lr, "epochs": args.epochs,
            "bone_weight": args.bone_weight, "symmetry_weight": args.symmetry_weight,
            "velocity_weight": args.velocity_weight, "max_yaw": args.max_yaw, "noise": args.noise,
            "data": os.path.abspath(args.data), "fps": LIFTER_FPS,
            "init": os.path.abspath(args.init) if args.init else None, "views": parse_views(args.views),
            "feet_velocity_weight": args.feet_velocity_weight, "planted_weight": args.planted_weight,
            "frozen_norm": bool(args.init and args.init.endswith(".npz"))}


def _check(config):
    for key in ("epochs", "steps_per_epoch", "batch", "frames", "channels"):
        if config[key] < 1:
            raise DanceError(f"--{key.replace('_', '-')} must be at least 1, got {config[key]}")
    for key in ("bone_weight", "symmetry_weight", "velocity_weight", "feet_velocity_weight", "planted_weight", "noise",
                "dropout"):
        if config[key] < 0:
            raise DanceError(f"--{key.replace('_', '-')} must be 0 or positive, got {config[key]}")
    if not (0 < config["final_lr"] and 0 < config["lr"]):
        raise DanceError("--lr and --final-lr must be positive")


def run(args):
    import torch

    from .gan import Progress

    torch.set_num_threads(max(1, args.threads))
    config = _config(args)
    _check(config)
    os.makedirs(args.out, exist_ok=True)
    ckpt_path = os.path.join(args.out, CHECKPOINT)
    if os.path.exists(ckpt_path) and not args.resume:
        raise DanceError(f"{args.out} already holds a run: pass --resume to continue it, or choose another --out")
    log = lambda message: print(message, file=sys.stderr, flush=True)  # noqa: E731
    mocap = load_mocap(args.data, args.cache or os.path.join(args.out, "cache"), log=log)
    trainer = LifterTrainer(mocap, config)
    if args.resume:
        if not os.path.isfile(ckpt_path):
            raise DanceError(f"--resume: {args.out} holds no {CHECKPOINT} to continue")
        state = torch.load(ckpt_path, map_location="cpu", weights_only=True)
        for key, value in SETTING_DEFAULTS.items():  # runs from before the setting existed
            state["config"].setdefault(key, value)
        changed = sorted(k for k in SETTINGS if k not in RESUME_MAY_CHANGE and state["config"].get(k) != config.get(k))
        if changed:
            raise DanceError(f"--resume with different settings than the run in {args.out}: {', '.join(changed)}")
        trainer.load_state(state)
        if state["config"]["epochs"] != config["epochs"]:
            log(f"resuming at epoch {trainer.epoch} with --epochs {config['epochs']} (was {state['config']['epochs']}): "
                f"learning rate {trainer.lr_at(trainer.epoch):.2e} decaying to {config['final_lr']:.0e}")
    elif args.init:
        init_network(trainer, args.init, torch)
        log(f"fine-tuning the network of {args.init}")
    with open(os.path.join(args.out, "config.json"), "w") as f:
        json.dump(config, f, indent=2)
    train_idx, val_idx = mocap.split("train"), mocap.split("val")
    log(f"training on {len(train_idx)} trials ({mocap.frames(train_idx)} frames at {mocap.fps:g} fps), "
        f"held out {len(val_idx)} ({', '.join(mocap.trials[i] for i in val_idx)}); "
        f"{parameter_count(trainer.model)} parameters, receptive field {trainer.rf} frames")
    start = time.time()
    progress = Progress(config["epochs"] * config["steps_per_epoch"], first_step=trainer.epoch * config["steps_per_epoch"],
                        budget_seconds=args.max_minutes * 60 if args.max_minutes else None)
    while trainer.epoch < config["epochs"]:
        t0 = time.time()
        losses = trainer.train_epoch(progress)
        record = {"epoch": trainer.epoch, "seconds": round(time.time() - t0, 2), "lr": trainer.lr_at(trainer.epoch - 1),
                  **{k: round(v, 5) for k, v in losses.items()}, "val_mpjpe_mm": trainer.validate()}
        write_atomically(ckpt_path, lambda tmp: torch.save(trainer.state(), tmp))
        export_lifter(trainer.model, os.path.join(args.out, EXPORT),
                      extra={"epoch": trainer.epoch, "training": {k: config[k] for k in SETTINGS if k != "data"}})
        with open(os.path.join(args.out, LOG), "a") as f:
            f.write(json.dumps(record) + "\n")
        held = "" if record["val_mpjpe_mm"] is None else f", held-out MPJPE {record['val_mpjpe_mm']:.1f} mm"
        log(f"epoch {trainer.epoch}/{config['epochs']}: loss {losses['loss']:.4f} mpjpe {losses['mpjpe']:.4f} "
            f"torso lengths{held}, {record['seconds']:.0f} s")
        if args.max_minutes and time.time() - start > args.max_minutes * 60:
            log(f"stopping after epoch {trainer.epoch}: --max-minutes {args.max_minutes} reached")
            break
    log(f"exported {os.path.join(args.out, EXPORT)}")
    return 0
