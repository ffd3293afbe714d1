"""Knees bend forwards (numpy only).

Why: a knee bends one way. In CMU motion capture the knee sits behind the hip-ankle line
(in the pelvis's forward direction) by more than 3 % of the leg's length in 0.2-0.7 % of
frames, while lifted generated dances bent it backwards that far in 2.6-5.5 % (pop and
salsa; `~/runs/exp25/knees.py`): the 2D shows a bent leg and the lifted depth put the knee
behind it, a bird's leg.

How: per frame and leg, the knee's offset from the hip-ankle line has a part along the
pelvis's forward direction (made perpendicular to the leg). A backward part is mirrored
forwards: the knee turns about the hip-ankle line to the mirror position, so it keeps its
distance from the hip and from the ankle (bone lengths stay exact), its sideways part, the
hip, the ankle and the feet. A knee on the line or pointing sideways does not move, so the
motion stays continuous."""

import numpy as np

from ..skeleton import LIMBS

LEGS = (LIMBS["right_leg"], LIMBS["left_leg"])  # (hip, knee, ankle), right then left
HIPS = (LEGS[0][0], LEGS[1][0])


def pelvis_forward(joints):
    """(N, 3) unit horizontal forward of the pelvis (Z up; right hip minus left hip, turned
    a quarter turn): -Y for the avatar's rest pose, which faces -Y."""
    right = joints[:, HIPS[0]] - joints[:, HIPS[1]]
    forward = np.cross(np.array([0.0, 0.0, 1.0]), right)
    forward[:, 2] = 0.0
    return forward / np.maximum(np.linalg.norm(forward, axis=-1, keepdims=True), 1e-9)


def _ahead(joints, hip, ankle, forward):
    """Unit forward made perpendicular to the hip-ankle line, and its length before."""
    axis = joints[:, ankle] - joints[:, hip]
    axis = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-9)
    ahead = forward - (forward * axis).sum(-1, keepdims=True) * axis
    size = np.linalg.norm(ahead, axis=-1)
    return ahead / np.maximum(size, 1e-9)[:, None], size


def knee_forward_offsets(joints):
    """(N, 2) signed offset of each knee (right, left) from its hip-ankle line along the
    pelvis's forward direction, over the hip-ankle distance: > 0 bent forwards."""
    joints = np.asarray(joints, dtype=np.float64)
    forward = pelvis_forward(joints)
    out = []
    for hip, knee, ankle in LEGS:
        ahead, _ = _ahead(joints, hip, ankle, forward)
        leg = np.linalg.norm(joints[:, ankle] - joints[:, hip], axis=-1)
        out.append(((joints[:, knee] - joints[:, hip]) * ahead).sum(-1) / np.maximum(leg, 1e-9))
    return np.stack(out, axis=-1)


def fold_knees_forward(joints):
    """(N, 25, 3) joints -> the same with every knee bent backwards mirrored forwards
    about its hip-ankle line (see the module docstring)."""
    out = np.array(joints, dtype=np.float64, copy=True)
    forward = pelvis_forward(out)
    for hip, knee, ankle in LEGS:
        ahead, size = _ahead(out, hip, ankle, forward)
        part = ((out[:, knee] - out[:, hip]) * ahead).sum(-1)  # the line passes through the hip
        backwards = (part < 0.0) & (size > 1e-6)  # a leg along the forward axis has no front
        out[:, knee] -= np.where(backwards, 2.0 * part, 0.0)[:, None] * ahead
    return out
