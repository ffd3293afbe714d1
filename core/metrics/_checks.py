"""Input checks shared by the metrics: one clear DanceError for a bad array."""

import numpy as np

from ..errors import DanceError
from ..skeleton import NUM_JOINTS


def sequence(poses, dims=2, name="poses", min_frames=1):
    """Return `poses` as a float64 (T, 25, dims) array with finite values; dims=None
    takes 2D or 3D."""
    arr = np.asarray(poses, dtype=np.float64)
    ok_dims = arr.ndim == 3 and (arr.shape[2] in (2, 3) if dims is None else arr.shape[2] == dims)
    if arr.ndim != 3 or arr.shape[1] != NUM_JOINTS or not ok_dims:
        raise DanceError(
            f"{name}: expected a ({'T'}, {NUM_JOINTS}, {dims or '2 or 3'}) array of BODY_25 joints, got shape {arr.shape}"
        )
    if arr.shape[0] < min_frames:
        raise DanceError(f"{name}: needs at least {min_frames} frames, got {arr.shape[0]}")
    if not np.isfinite(arr).all():
        raise DanceError(f"{name}: contains NaN or infinite joint positions; fill missing joints first")
    return arr


def positive(value, name):
    value = float(value)
    if not np.isfinite(value) or value <= 0:
        raise DanceError(f"{name} must be a positive number, got {value}")
    return value


def npz_arrays(path, required, what, hint):
    """All arrays of an .npz file (no pickles), with one clear error for an unreadable file
    or missing keys: `what` names the file kind, `hint` says how to make a good one."""
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise DanceError(f"{path} is not a readable .npz {what} ({exc})") from None
    missing = [k for k in required if k not in arrays]
    if missing:
        raise DanceError(f"{path} lacks {', '.join(missing)}: {hint}")
    return arrays
