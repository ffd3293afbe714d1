"""2D-to-3D lifting error against 3D ground truth (motion capture): project the truth
to 2D with a known camera, lift, compare. All 3D arrays are (T, 25, 3), Z up, metres,
the camera looking along +Y (Blender's front view), so depth is the Y coordinate."""

import numpy as np

from ..errors import DanceError
from ..skeleton import LIMBS, MID_HIP
from ._checks import positive, sequence
from .normalise import normalise_2d

LIMB_BONES = tuple((chain[i], chain[i + 1]) for chain in LIMBS.values() for i in range(len(chain) - 1))


def _pair(pred, true):
    p = sequence(pred, 3, name="lifted joints")
    t = sequence(true, 3, name="true 3D joints")
    if p.shape != t.shape:
        raise DanceError(f"lifted and true joints differ in shape: {p.shape} vs {t.shape}")
    return p, t


def mpjpe(pred, true):
    """Mean per-joint position error (in the truth's units) after moving both roots
    (mid-hip) to the origin and scaling the prediction by the per-frame least-squares
    factor."""
    p, t = _pair(pred, true)
    p = p - p[:, MID_HIP:MID_HIP + 1]
    t = t - t[:, MID_HIP:MID_HIP + 1]
    num = np.sum(p * t, axis=(1, 2))
    den = np.sum(p * p, axis=(1, 2))
    scale = np.where(den > 1e-12, num / np.where(den > 1e-12, den, 1.0), 1.0)
    return float(np.mean(np.linalg.norm(scale[:, None, None] * p - t, axis=-1)))


def pa_mpjpe(pred, true):
    """MPJPE after a per-frame similarity (rotation, scale, translation) alignment."""
    p, t = _pair(pred, true)
    errors = []
    for a, b in zip(p, t):
        a0, b0 = a - a.mean(axis=0), b - b.mean(axis=0)
        u, s, vt = np.linalg.svd(a0.T @ b0)
        d = np.sign(np.linalg.det(u @ vt))
        fix = np.diag([1.0, 1.0, d])
        rot = u @ fix @ vt
        norm = np.sum(a0 * a0)
        scale = np.sum(s * np.diag(fix)) / norm if norm > 1e-12 else 1.0
        errors.append(np.linalg.norm(scale * a0 @ rot - b0, axis=-1).mean())
    return float(np.mean(errors))


def depth_flip_rate(pred, true, margin=0.2):
    """Share of limb bones whose front/back order (child nearer or farther than its
    parent) is wrong. Bones whose true depth difference is under `margin` times their
    length are too close to the image plane to call and are skipped."""
    p, t = _pair(pred, true)
    counted = flips = 0
    for parent, child in LIMB_BONES:
        true_dz = t[:, child, 1] - t[:, parent, 1]
        pred_dz = p[:, child, 1] - p[:, parent, 1]
        length = np.linalg.norm(t[:, child] - t[:, parent], axis=-1)
        clear = np.abs(true_dz) > margin * length
        counted += int(clear.sum())
        flips += int((clear & (np.sign(true_dz) != np.sign(pred_dz))).sum())
    return flips / counted if counted else 0.0


def project_to_body_units(joints, camera_distance=None):
    """Project (T, 25, 3) Z-up joints to the 2D pose space the generator speaks: an
    orthographic front view (x = X, y = Z), or a pinhole camera `camera_distance`
    metres in front of the first frame's mid-hip (on -Y) when given; then body units."""
    arr = sequence(joints, 3, name="3D joints")
    if camera_distance is None:
        flat = arr[..., [0, 2]]
    else:
        distance = positive(camera_distance, "camera distance")
        cam = arr[0, MID_HIP] - np.array([0.0, distance, 0.0])
        rel = arr - cam
        depth = rel[..., 1]
        if (depth <= 0.05).any():
            raise DanceError(f"camera distance {distance} m puts joints behind the camera; use a larger one")
        flat = np.stack([rel[..., 0], rel[..., 2]], axis=-1) * (distance / depth)[..., None]
    return normalise_2d(flat)
