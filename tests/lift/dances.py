"""Synthetic dances with known 3D truth for the lifting tests."""

import numpy as np

from core.lift import lifting
from core.lift.lifting import DEFAULT_REST_JOINTS, ORDER, J

FPS = 30.0


def _rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    out = np.repeat(np.eye(3)[None], len(angle), axis=0)
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    sign = -1.0 if axis == 1 else 1.0  # R_y has the sine signs swapped
    out[:, i, i], out[:, i, j], out[:, j, i], out[:, j, j] = c, -s * sign, s * sign, c
    return out


def _wave(rng, n, amp, lo=0.2, hi=1.2):
    t = np.arange(n) / FPS
    f, ph = rng.uniform(lo, hi, 2), rng.uniform(0, 2 * np.pi, 2)
    return amp * (0.6 * np.sin(2 * np.pi * f[0] * t + ph[0]) + 0.4 * np.sin(2 * np.pi * f[1] * t + ph[1]))


def synthetic_dance(n=300, seed=0, yaw_amp=0.6):
    """Forward kinematics of DEFAULT_REST_JOINTS with natural joint ranges: knees bend
    forward, elbows flex, the body turns and leans. Returns (N, 25, 3) metres."""
    rng = np.random.default_rng(seed)
    local = {e: np.repeat(np.eye(3)[None], n, axis=0) for e, _, _ in ORDER}
    bone = lambda a, b: lifting.BONE_OF[(J[a], J[b])]
    for side, out in (("L", -1.0), ("R", 1.0)):
        knee = np.abs(_wave(rng, n, 1.0)) + 0.1
        local[bone(f"{side}Hip", f"{side}Knee")] = _rot(0, -(knee * 0.6 + _wave(rng, n, 0.2)))
        local[bone(f"{side}Knee", f"{side}Ankle")] = _rot(0, knee)
        elbow = np.abs(_wave(rng, n, 1.4)) + 0.2
        arm = _rot(1, out * (0.3 + np.abs(_wave(rng, n, 0.8)))) @ _rot(0, -np.abs(_wave(rng, n, 1.0)))
        local[bone(f"{side}Shoulder", f"{side}Elbow")] = arm
        local[bone(f"{side}Elbow", f"{side}Wrist")] = _rot(0, -elbow)
    local[bone("MidHip", "Neck")] = _rot(0, 0.15 + _wave(rng, n, 0.1))
    yaw = _rot(2, _wave(rng, n, yaw_amp, 0.05, 0.2))
    glob, joints = {}, np.zeros((n, 25, 3))
    parent_edge = {b: e for e, a, b in ORDER}
    joints[:, 8] = DEFAULT_REST_JOINTS[8] + np.stack([_wave(rng, n, 0.1), np.zeros(n), np.zeros(n)], -1)
    for e, a, b in ORDER:
        parent = glob[parent_edge[a]] if a in parent_edge else yaw
        glob[e] = parent @ local[e]
        rest = DEFAULT_REST_JOINTS[b] - DEFAULT_REST_JOINTS[a]
        joints[:, b] = joints[:, a] + (glob[e] @ rest)
    joints[..., 2] -= joints[:, list(lifting.FOOT_JOINTS["left"] + lifting.FOOT_JOINTS["right"]), 2].min(1)[:, None]
    return joints
