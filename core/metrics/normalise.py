"""Bring a 2D BODY_25 sequence into body units (metrics.md, "Normalise first"):
root-relative to the first frame's mid-hip, divided by the clip's median torso length
(neck to mid-hip), y up, resampled to one frame rate."""

import numpy as np

from ..errors import DanceError
from ..skeleton import MID_HIP, NECK
from ._checks import positive, sequence


def torso_length(poses):
    """Median |neck - mid-hip| over the clip (works for 2D and 3D)."""
    poses = np.asarray(poses, dtype=np.float64)
    return float(np.median(np.linalg.norm(poses[:, NECK] - poses[:, MID_HIP], axis=-1)))


def resample(poses, fps, target_fps):
    """Linear interpolation in time; frame i sits at i / fps. The last output frame is
    the last one at or before the input's last frame."""
    poses = np.asarray(poses, dtype=np.float64)
    fps = positive(fps, "fps")
    target_fps = positive(target_fps, "target fps")
    if abs(fps - target_fps) < 1e-9:
        return poses.copy()
    duration = (len(poses) - 1) / fps
    count = int(np.floor(duration * target_fps + 1e-9)) + 1
    t_out = np.arange(count) / target_fps
    pos = t_out * fps
    lo = np.clip(np.floor(pos).astype(np.int64), 0, len(poses) - 1)
    hi = np.clip(lo + 1, 0, len(poses) - 1)
    w = (pos - lo)[:, None, None]
    return (1.0 - w) * poses[lo] + w * poses[hi]


def normalise_2d(poses, fps=None, target_fps=None, y_down=False):
    """(T, 25, 2) image or body coordinates -> body units. `y_down=True` for image
    coordinates (OpenPose pixels). Resamples when both rates are given."""
    arr = sequence(poses, 2)
    if y_down:
        arr = arr * np.array([1.0, -1.0])
    length = torso_length(arr)
    if not length > 1e-9:
        raise DanceError("poses: the neck and mid-hip coincide in most frames, so the torso length is 0; "
                         "check the joint order is BODY_25")
    arr = (arr - arr[0, MID_HIP]) / length
    if fps is not None and target_fps is not None:
        arr = resample(arr, fps, target_fps)
    return arr


def windows(poses, length=64, stride=32):
    """Cut a sequence into overlapping windows (M, length, ...); each window is shifted
    so its first frame's mid-hip is the origin. A sequence shorter than one window gives
    no windows."""
    poses = np.asarray(poses)
    starts = range(0, len(poses) - length + 1, stride)
    out = [poses[s:s + length] - poses[s, MID_HIP] for s in starts]
    if not out:
        return np.zeros((0, length) + poses.shape[1:], dtype=poses.dtype)
    return np.stack(out)
