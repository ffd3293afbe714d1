"""Put the neck and the mid-hip back where BODY_25 defines them: on the midpoints of the
shoulders and of the hips.

Why: the training poses hold that exactly (core.data.body25 builds both joints as the
midpoints, as OpenPose's labels define them), but the generator predicts all 25 joints
freely. Its mid-hip sat 0.02-0.06 torso lengths off the hips' midpoint, and its left and
right hip bones differed in length (their ratio's spread was 0.8-4 where real data has 0):
one hip swinging about a still pelvis, which the 2D check reads as a pelvis twisting
back and forth (pop's right hip had 1.7 x the horizontal kinetic energy of its mid-hip;
real hips move with it).

How: the torso (neck, mid-hip, head) stays, so the root path and the lean are the
network's own. Each pair of limbs moves rigidly: both legs, hips and feet included, by one
offset that brings the hips' midpoint onto the mid-hip; both arms likewise onto the
neck. The limbs keep their shapes and the hip and shoulder lines their direction and
width. The step is linear and idempotent, so dances that already hold the definition are
unchanged: one fixed (25, 25) joint matrix (`centre_limbs_matrix`), which the GAN trainer
also puts after the generator (`--centre-limbs`) so its losses score what ships. numpy only
(runs in Blender)."""

import numpy as np

from .. import skeleton
from ..errors import DanceError


def _limb(root):
    """`root` and every joint below it in the skeleton's tree."""
    out, stack = [], [root]
    while stack:
        joint = stack.pop()
        out.append(joint)
        stack.extend(skeleton.children(joint))
    return tuple(sorted(out))


_J = skeleton.JOINT_INDEX
# (centre joint, right root, left root, joints carried with the right root, with the left)
PAIRS = (
    (skeleton.MID_HIP, _J["RHip"], _J["LHip"], _limb(_J["RHip"]), _limb(_J["LHip"])),
    (skeleton.NECK, _J["RShoulder"], _J["LShoulder"], _limb(_J["RShoulder"]), _limb(_J["LShoulder"])),
)


def centre_limbs_matrix():
    """(25, 25) M with centred joints = M @ joints: each limb joint gains its pair's offset
    (centre - (right + left) / 2); the pairs' limbs and centres are disjoint, so one pass
    is exact."""
    matrix = np.eye(skeleton.NUM_JOINTS)
    for centre, right, left, right_limb, left_limb in PAIRS:
        for joint in right_limb + left_limb:
            matrix[joint, centre] += 1.0
            matrix[joint, right] -= 0.5
            matrix[joint, left] -= 0.5
    return matrix


CENTRE_LIMBS = centre_limbs_matrix()


def centre_limbs(poses):
    """(..., 25, 2 or 3) poses -> the same, with each pair of legs and of arms moved so
    the hips' midpoint is on the mid-hip and the shoulders' on the neck."""
    arr = np.asarray(poses)
    if arr.ndim < 2 or arr.shape[-2] != skeleton.NUM_JOINTS:
        raise DanceError(f"poses must have {skeleton.NUM_JOINTS} joints on their second-to-last axis; got shape "
                         f"{arr.shape}")
    dtype = arr.dtype if np.issubdtype(arr.dtype, np.floating) else np.float64
    return np.matmul(CENTRE_LIMBS.astype(dtype), arr.astype(dtype))


def midpoint_error(poses):
    """The largest distance of the mid-hip or the neck from its pair's midpoint, per frame
    (0 for poses that hold the BODY_25 definition)."""
    arr = np.asarray(poses, dtype=np.float64)
    errors = [np.linalg.norm(arr[..., c, :] - 0.5 * (arr[..., r, :] + arr[..., l, :]), axis=-1)
              for c, r, l, _, _ in PAIRS]
    return np.maximum(*errors)
