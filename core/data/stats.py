"""Sanity and root-motion statistics of motion data (real or generated), for
comparing training data with generated dances. Foot skating comes from core.metrics."""

import numpy as np

from ..skeleton import MID_HIP, NECK
from .normalise import to_body_units


def joint_speeds(positions, fps):
    """(T-1, J) speeds in units per second of a (T, J, D) sequence."""
    positions = np.asarray(positions, dtype=np.float64)
    return np.linalg.norm(np.diff(positions, axis=0), axis=-1) * float(fps)


def body_height(body25_3d):
    """Median over frames of the vertical extent (Z up) of a (T, 25, 3) sequence, metres."""
    z = np.asarray(body25_3d)[..., 2]
    return float(np.median(z.max(axis=1) - z.min(axis=1)))


def _summary(values):
    values = np.asarray(values, dtype=np.float64)
    return {"mean": float(values.mean()), "median": float(np.median(values)), "p90": float(np.percentile(values, 90))}


def root_motion(windows, normalisation="root_window"):
    """Root (mid-hip) statistics over (M, T, 25, 2) windows after mapping them to body
    units (torso lengths): net travel first->last frame, path length, vertical bounce
    (std of the mid-hip height within a window) and horizontal range."""
    body = to_body_units(np.asarray(windows, dtype=np.float64), normalisation)
    root = body[:, :, MID_HIP]
    travel = np.linalg.norm(root[:, -1] - root[:, 0], axis=-1)
    path = np.linalg.norm(np.diff(root, axis=1), axis=-1).sum(axis=1)
    bounce = root[:, :, 1].std(axis=1)
    span = np.ptp(root[:, :, 0], axis=1)
    return {"travel": _summary(travel), "path": _summary(path), "bounce_std": _summary(bounce),
            "x_range": _summary(span), "windows": int(len(body))}


def foot_skating(windows, fps, normalisation="root_window", limit=None, seed=0):
    """2D foot-skating ratio (core.metrics.feet) pooled over windows in body units;
    `limit` evaluates a seeded random subset of that many windows."""
    from ..metrics.feet import foot_skating_2d

    windows = np.asarray(windows, dtype=np.float64)
    if limit is not None and len(windows) > limit:
        windows = windows[np.random.default_rng(seed).choice(len(windows), limit, replace=False)]
    body = to_body_units(windows, normalisation)
    contact = skate = 0
    for w in body:
        r = foot_skating_2d(w, fps)
        contact += r["contact_frames"]
        skate += r["skating_frames"]
    return {"ratio": skate / contact if contact else 0.0, "contact_frames": contact, "skating_frames": skate,
            "contact_share": contact / (2.0 * len(body) * (body.shape[1] - 1)) if len(body) else 0.0}


def torso_ratio(windows, normalisation="root_window"):
    """Median torso length per window in body units (1 by construction for real
    root_window data; a check on generated data)."""
    body = to_body_units(np.asarray(windows, dtype=np.float64), normalisation)
    return np.median(np.linalg.norm(body[:, :, NECK] - body[:, :, MID_HIP], axis=-1), axis=1)
