"""The learned 2D-to-3D lifter in numpy (runs inside Blender: no torch, no scipy).

A temporal convolutional network (Pavllo et al. 2019, "3D human pose estimation in
video with temporal convolutions and semi-supervised training"): an expanding
convolution over `filter_widths[0]` frames, then residual blocks of a dilated
convolution (dilation = the product of the earlier widths) and a 1x1 convolution, each
followed by batch norm and ReLU, then a 1x1 convolution to the output. Batch norm is
folded into the convolutions at export, so inference is matrix products only.

Input per frame: the 24 joints other than the mid-hip, minus the mid-hip, divided by the
sequence's median 2D torso length (the body-unit poses of core.cli generate, whose torso
median is already ~1). Output per frame: the 25 joints in the avatar frame (X right, Y
away from the camera, Z up; core.lift.lifting), minus the mid-hip, in units of the 3D
torso length. Sequences are edge-padded by half the receptive field, so every frame gets
a prediction. Other frame rates are interpolated to the model's rate and back."""

import os

import numpy as np

from ..errors import DanceError
from ..skeleton import MID_HIP, NECK, NUM_JOINTS
from ..weights import check_shapes, load_weights

KIND = "lifter"
ARCHITECTURE_VERSIONS = (1,)
INPUT_JOINTS = tuple(j for j in range(NUM_JOINTS) if j != MID_HIP)
IN_CHANNELS = 2 * len(INPUT_JOINTS)
OUT_CHANNELS = 3 * len(INPUT_JOINTS)


def network_input(poses):
    """(N, 25, 2) body-unit poses -> (N, 48) float32 network input."""
    poses = np.asarray(poses, dtype=np.float64)
    rel = poses - poses[:, MID_HIP:MID_HIP + 1]
    torso = float(np.median(np.linalg.norm(rel[:, NECK], axis=-1)))
    if not torso > 1e-6:
        raise DanceError("the poses' neck and mid-hip coincide in most frames: check they are BODY_25 joints")
    return (rel[:, INPUT_JOINTS] / torso).reshape(len(poses), -1).astype(np.float32)


def network_output(flat):
    """(N, 72) network output -> (N, 25, 3) root-relative joints (mid-hip at 0)."""
    out = np.zeros((len(flat), NUM_JOINTS, 3), dtype=np.float64)
    out[:, INPUT_JOINTS] = np.asarray(flat, dtype=np.float64).reshape(len(flat), len(INPUT_JOINTS), 3)
    return out


def receptive_field(filter_widths):
    return int(np.prod(filter_widths))


def layer_shapes(channels, filter_widths):
    """Array name -> shape of an exported (batch norm folded) network."""
    shapes = {"expand.w": (channels, IN_CHANNELS, filter_widths[0]), "expand.b": (channels,)}
    for i, width in enumerate(filter_widths[1:]):
        shapes[f"block{i}.dilated.w"] = (channels, channels, width)
        shapes[f"block{i}.dilated.b"] = (channels,)
        shapes[f"block{i}.point.w"] = (channels, channels, 1)
        shapes[f"block{i}.point.b"] = (channels,)
    shapes["shrink.w"] = (OUT_CHANNELS, channels, 1)
    shapes["shrink.b"] = (OUT_CHANNELS,)
    return shapes


def _conv(x, taps, b, dilation=1):
    """Valid 1D convolution of (T, C_in) with taps (k, C_in, C_out), each tap a
    contiguous matrix (a strided weight slice makes the product ~25x slower):
    (T - (k-1) d, C_out)."""
    k = taps.shape[0]
    t_out = x.shape[0] - (k - 1) * dilation
    out = x[:t_out] @ taps[0] + b
    for i in range(1, k):
        out += x[i * dilation:i * dilation + t_out] @ taps[i]
    return out


class LearnedLifter:
    """A loaded lifter network: `predict(poses, fps)` -> (N, 25, 3)."""

    def __init__(self, arrays, meta, path="<memory>"):
        self.meta = meta
        self.path = path
        try:
            self.channels = int(meta["channels"])
            self.filter_widths = tuple(int(w) for w in meta["filter_widths"])
            self.fps = float(meta["fps"])
        except (KeyError, TypeError, ValueError):
            raise DanceError(f"{path}: lifter metadata needs channels, filter_widths and fps") from None
        if not self.filter_widths or any(w < 1 or w % 2 == 0 for w in self.filter_widths) or self.fps <= 0:
            raise DanceError(f"{path}: filter widths must be odd and positive and fps positive, "
                             f"got {self.filter_widths}, {self.fps}")
        check_shapes(path, arrays, layer_shapes(self.channels, self.filter_widths))
        # (C_out, C_in, k) -> (k, C_in, C_out): one contiguous matrix per tap
        self.w = {name: np.ascontiguousarray(np.transpose(arrays[name], (2, 1, 0)) if name.endswith(".w")
                                             else arrays[name], dtype=np.float32)
                  for name in layer_shapes(self.channels, self.filter_widths)}

    @property
    def receptive_field(self):
        return receptive_field(self.filter_widths)

    def forward(self, x):
        """(T, 48) float32 -> (T - receptive_field + 1, 72), no padding (the torch model's forward)."""
        w = self.w
        h = np.maximum(_conv(x, w["expand.w"], w["expand.b"]), 0.0)
        dilation = self.filter_widths[0]
        for i, width in enumerate(self.filter_widths[1:]):
            pad = (width - 1) * dilation // 2
            res = h[pad:h.shape[0] - pad]
            h = np.maximum(_conv(h, w[f"block{i}.dilated.w"], w[f"block{i}.dilated.b"], dilation), 0.0)
            h = res + np.maximum(_conv(h, w[f"block{i}.point.w"], w[f"block{i}.point.b"]), 0.0)
            dilation *= width
        return _conv(h, w["shrink.w"], w["shrink.b"])

    def predict(self, poses, fps=None):
        """(N, 25, 2) body-unit poses at `fps` (default the model's) -> (N, 25, 3)
        root-relative joints in the avatar frame, 3D torso lengths."""
        poses = np.asarray(poses, dtype=np.float64)
        n = len(poses)
        fps = self.fps if fps is None else float(fps)
        resampled = abs(fps - self.fps) > 1e-6
        if resampled:
            model_frames = max(1, int(round((n - 1) * self.fps / fps)) + 1)
            poses = _interpolate(poses, (np.arange(model_frames) / self.fps) * fps)
        x = network_input(poses)
        half = (self.receptive_field - 1) // 2
        padded = np.concatenate([np.repeat(x[:1], half, 0), x, np.repeat(x[-1:], half, 0)])
        joints = network_output(self.forward(padded))
        if resampled:
            joints = _interpolate(joints, np.arange(n) / fps * self.fps)
        return joints


def _interpolate(x, positions):
    """Linear interpolation of (T, ...) `x` at fractional frame `positions`."""
    pos = np.clip(positions, 0, len(x) - 1)
    lo = np.floor(pos).astype(np.int64)
    hi = np.minimum(lo + 1, len(x) - 1)
    frac = (pos - lo).reshape((-1,) + (1,) * (x.ndim - 1))
    return x[lo] * (1.0 - frac) + x[hi] * frac


_CACHE = {}


def load_lifter(path):
    """The LearnedLifter in `path` (kept loaded while the file is unchanged)."""
    path = os.fspath(path)
    try:
        stamp = os.stat(path).st_mtime_ns
    except OSError:
        raise DanceError(f"lifter weights not found: {path} (reinstall the add-on, or lift with "
                         "LiftOptions(method='heuristic'))") from None
    cached = _CACHE.get(path)
    if cached and cached[0] == stamp:
        return cached[1]
    arrays, meta = load_weights(path, KIND, ARCHITECTURE_VERSIONS)
    lifter = LearnedLifter(arrays, meta, path)
    _CACHE[path] = (stamp, lifter)
    return lifter
