"""Training-free kinetic features (FID_k style): per joint, the mean horizontal and
vertical kinetic energy and the mean acceleration magnitude over a clip."""

import numpy as np

from ..skeleton import NUM_JOINTS
from ._checks import positive, sequence
from .frechet import fid


def kinetic_features(poses, fps):
    """(T, 25, 2) body units -> (75,) features: [horizontal KE (25), vertical KE (25),
    mean |acceleration| (25)], with velocities in body units per second."""
    arr = sequence(poses, 2, min_frames=3)
    fps = positive(fps, "fps")
    vel = np.diff(arr, axis=0) * fps
    acc = np.diff(arr, n=2, axis=0) * fps * fps
    horizontal = 0.5 * np.mean(vel[..., 0] ** 2, axis=0)
    vertical = 0.5 * np.mean(vel[..., 1] ** 2, axis=0)
    acceleration = np.mean(np.linalg.norm(acc, axis=-1), axis=0)
    return np.concatenate([horizontal, vertical, acceleration])


KINETIC_NAMES = tuple(
    f"{kind}_{j}" for kind in ("ke_horizontal", "ke_vertical", "acceleration") for j in range(NUM_JOINTS)
)


def kinetic_fid(real_features, generated_features, shrinkage="auto"):
    """FID between kinetic feature sets after z-scoring both with the real statistics."""
    real = np.asarray(real_features, dtype=np.float64)
    gen = np.asarray(generated_features, dtype=np.float64)
    mean = real.mean(axis=0)
    std = real.std(axis=0)
    std = np.where(std > 1e-12, std, 1.0)
    return fid((real - mean) / std, (gen - mean) / std, shrinkage=shrinkage)
