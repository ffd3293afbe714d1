"""The two pose normalisations for training windows, each with an exact inverse.

All input is 2D, y UP (camera.py output, or OpenPose pixels after openpose.py flips y).

"bbox" (the paper's, per frame): centre each frame on its joints' bounding-box centre,
divide by the box diagonal, add 0.5, so a pose fills about [0, 1]^2. It erases global
translation, jumps and bounce: an avatar driven by it dances in place.

"root_window" (per window, keeps root motion): subtract the window's first-frame
mid-hip and divide by the window's median torso length |neck - mid-hip|. A window in
this form IS the "body units" pose space of the generator (x to the viewer's right,
y up, unit = median torso length, origin = first frame's mid-hip).

`normalise(poses, method)` works on (..., T, 25, 2), one window per leading index, and
returns (normalised, params); `denormalise(normalised, params, method)` undoes it.
`to_body_units(normalised, method)` maps a generated window to body units without
params (for bbox only up to the erased translation and scale)."""

import numpy as np

from ..errors import DanceError
from ..skeleton import MID_HIP, NECK, NUM_JOINTS

METHODS = ("bbox", "root_window")
DEFAULT_METHOD = "root_window"
EPS = 1e-6


def _check(poses, method):
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim < 3 or poses.shape[-2:] != (NUM_JOINTS, 2):
        raise DanceError(f"poses: expected (..., frames, 25, 2), got shape {poses.shape}")
    if method not in METHODS:
        raise DanceError(f"unknown normalisation '{method}': use one of {', '.join(METHODS)}")
    return poses


def torso_lengths(poses):
    return np.linalg.norm(poses[..., NECK, :] - poses[..., MID_HIP, :], axis=-1)


def normalise(poses, method=DEFAULT_METHOD):
    """-> (normalised (..., T, 25, 2), params). bbox params (..., T, 3): box centre x, y
    and diagonal per frame; root_window params (..., 3): origin x, y and scale."""
    poses = _check(poses, method)
    if method == "bbox":
        lo, hi = poses.min(axis=-2), poses.max(axis=-2)
        centre = 0.5 * (lo + hi)
        diagonal = np.maximum(np.linalg.norm(hi - lo, axis=-1), EPS)
        out = (poses - centre[..., None, :]) / diagonal[..., None, None] + 0.5
        return out, np.concatenate([centre, diagonal[..., None]], axis=-1)
    origin = poses[..., 0, MID_HIP, :]
    scale = np.median(torso_lengths(poses), axis=-1)
    if np.any(scale < EPS):
        raise DanceError("a window's neck and mid-hip coincide in most frames (torso length 0): "
                         "check the joints are in BODY_25 order")
    out = (poses - origin[..., None, None, :]) / scale[..., None, None, None]
    return out, np.concatenate([origin, scale[..., None]], axis=-1)


def denormalise(normalised, params, method=DEFAULT_METHOD):
    """Exact inverse of normalise()."""
    normalised = _check(normalised, method)
    params = np.asarray(params, dtype=np.float64)
    if method == "bbox":
        return (normalised - 0.5) * params[..., None, 2:3] + params[..., None, 0:2]
    return normalised * params[..., None, None, 2:3] + params[..., None, None, 0:2]


def to_body_units(normalised, method=DEFAULT_METHOD):
    """A normalised window -> body units: origin at the first frame's mid-hip, unit =
    median torso length, y up. Identity for root_window."""
    normalised = _check(normalised, method)
    if method == "root_window":
        return normalised.copy()
    centred = normalised - 0.5
    body, _ = normalise(centred, "root_window")
    return body
