"""Measures of a lifted sequence that need no 3D truth, or that the general metrics
(core.metrics.lifting_error) do not have: which way the torso faces and how steadily,
whether that agrees with the 2D, and frame-to-frame depth flips of the limbs.

All 3D input is (T, 25, 3) in the avatar frame (X right, Y away from the camera, Z up);
a torso yaw of 0 faces the camera (-Y), +-180 degrees shows the back."""

import numpy as np

from ..data.body25 import facing_yaw
from ..skeleton import JOINT_INDEX as J
from ..skeleton import LIMBS
from .lifting import FOOT_JOINTS, LiftOptions, detect_contacts, torso_length

LIMB_BONES = tuple((chain[i], chain[i + 1]) for chain in LIMBS.values() for i in range(len(chain) - 1))
CLEAR_WIDTH = 0.3  # torso lengths: 2D shoulder + hip width that clearly shows front or back


def torso_yaw(joints):
    """(T,) degrees the torso faces, from the hip and shoulder lines; 0 = the camera."""
    return np.degrees(facing_yaw(joints))


def wrap_degrees(angle):
    return (np.asarray(angle) + 180.0) % 360.0 - 180.0


def yaw_jitter(joints):
    """Mean |frame-to-frame change| of the torso yaw, degrees per frame."""
    yaw = torso_yaw(joints)
    return float(np.abs(wrap_degrees(np.diff(yaw))).mean()) if len(yaw) > 1 else 0.0


def yaw_error(pred, true):
    """Mean |torso yaw difference| between two sequences, degrees."""
    return float(np.abs(wrap_degrees(torso_yaw(pred) - torso_yaw(true))).mean())


def facing_in_2d(poses):
    """(T,) +1 where the 2D shows the front (the body's left on the viewer's right, by
    shoulder and hip width summed over more than CLEAR_WIDTH torso lengths), -1 for the
    back, 0 where it is side-on or unclear. poses (T, 25, 2) body units."""
    poses = np.asarray(poses, dtype=np.float64)
    torso = np.median(np.linalg.norm(poses[:, J["Neck"]] - poses[:, J["MidHip"]], axis=-1))
    width = ((poses[:, J["LShoulder"], 0] - poses[:, J["RShoulder"], 0])
             + (poses[:, J["LHip"], 0] - poses[:, J["RHip"], 0])) / max(torso, 1e-9)
    return np.where(width > CLEAR_WIDTH, 1, np.where(width < -CLEAR_WIDTH, -1, 0))


def facing_agreement(poses, joints):
    """Share of the frames whose 2D clearly shows front or back where the lifted torso
    faces the same way (|yaw| < 90 degrees for the front); nan if no frame is clear."""
    seen = facing_in_2d(poses)
    lifted = np.where(np.abs(torso_yaw(joints)) < 90.0, 1, -1)
    clear = seen != 0
    return float((seen[clear] == lifted[clear]).mean()) if clear.any() else float("nan")


def limb_depths(joints):
    """(T, 8) depth difference (child minus parent, Y) and (T, 8) length of the limb bones."""
    joints = np.asarray(joints, dtype=np.float64)
    a = [p for p, _ in LIMB_BONES]
    b = [c for _, c in LIMB_BONES]
    return joints[:, b, 1] - joints[:, a, 1], np.linalg.norm(joints[:, b] - joints[:, a], axis=-1)


def depth_flips_per_second(joints, fps, depth=0.4):
    """Sign changes of a limb's depth between two frames on which it points clearly toward
    or away from the camera (|dY| > `depth` x its length on both): per limb per second.
    Real motion cannot do this at video rates; a lifter that guesses depth signs does."""
    dz, length = limb_depths(joints)
    if len(dz) < 2:
        return 0.0
    deep = np.abs(dz) > depth * length
    flips = (np.sign(dz[1:]) != np.sign(dz[:-1])) & deep[1:] & deep[:-1]
    return float(flips.sum() / dz.shape[1] / (len(dz) / float(fps)))


MOCAP_CONTACT_HEIGHT, MOCAP_CONTACT_SPEED = 0.10, 0.8


def on_own_floor(joints):
    """A copy of (T, 25, 3) motion capture moved down so its lowest foot point's 5th percentile
    is at z = 0 (its markers hold the soles a little above or below the floor)."""
    out = np.array(joints, dtype=np.float64)
    out[..., 2] -= np.percentile(lowest_foot_height(out), 5.0)
    return out


def planted_feet(joints, fps):
    """(T, 2) bool, columns (left, right): where a motion-capture foot is planted, by the
    lifter's contact test (core.lift.lifting.detect_contacts) with fixed bounds (lowest foot
    point within 0.1 torso lengths of the floor, slower than 0.8 torso lengths per second:
    the lifter's defaults until 2026-12-24, kept so the figures stay comparable whatever the
    lifter's own) and the floor at the 5th percentile of the lowest foot point (mocap
    markers float a little)."""
    joints = on_own_floor(joints)
    torso = float(np.median(torso_length(joints)))
    bounds = LiftOptions(contact_height=MOCAP_CONTACT_HEIGHT, contact_speed=MOCAP_CONTACT_SPEED, support_speed=None)
    return detect_contacts(joints, fps, torso, bounds)


def planted_foot_speed(joints, planted, fps):
    """Mean horizontal speed (torso lengths per second) of each ankle between two frames
    on which `planted` (T, 2) says that foot is planted: 3D foot skating where the truth
    has the foot still. nan if no foot is planted on two consecutive frames."""
    joints = np.asarray(joints, dtype=np.float64)
    torso = float(np.median(torso_length(joints)))
    speeds = []
    for k, side in enumerate(("left", "right")):
        ankle = FOOT_JOINTS[side][0]
        step = np.linalg.norm(np.diff(joints[:, ankle, :2], axis=0), axis=-1) * fps / torso
        both = planted[1:, k] & planted[:-1, k]
        speeds.append(step[both])
    speeds = np.concatenate(speeds)
    return float(speeds.mean()) if len(speeds) else float("nan")


def foot_pitch(joints):
    """(T, 2) degrees each foot (columns left, right) points below the horizontal, from the
    ankle to the midpoint of its toes (> 0: toes down). Lifted generated dances are scored
    against real mocap lifted from the same view: a foot whose 2D ankle sits too high over its
    toes lifts pointing down (heels up on a planted foot)."""
    joints = np.asarray(joints, dtype=np.float64)
    out = []
    for side in "LR":
        toes = 0.5 * (joints[:, J[side + "BigToe"]] + joints[:, J[side + "SmallToe"]])
        foot = toes - joints[:, J[side + "Ankle"]]
        sine = -foot[:, 2] / np.maximum(np.linalg.norm(foot, axis=-1), 1e-12)
        out.append(np.degrees(np.arcsin(np.clip(sine, -1.0, 1.0))))
    return np.stack(out, axis=1)


def height_jerk(heights, fps):
    """Mean |third difference| * fps^3 of a (T,) height series: how the body bobs. The lifted
    mid-hip's height in torso lengths against the 2D mid-hip's (body units are torso lengths)
    and the capture's shows what the floor adds (lifter card, "The floor made the body bob")."""
    heights = np.asarray(heights, dtype=np.float64)
    return float(np.abs(np.diff(heights, n=3)).mean() * fps ** 3) if len(heights) > 3 else float("nan")


def hip_height_jerk(joints, fps):
    """height_jerk of the 3D mid-hip, in torso lengths (the sequence's median torso)."""
    joints = np.asarray(joints, dtype=np.float64)
    torso = float(np.median(torso_length(joints)))
    return height_jerk(joints[:, J["MidHip"], 2] / torso, fps)


def lowest_foot_height(joints):
    """(T,) height over z = 0 of each frame's lowest foot point (ankles, heels, toes), in the
    joints' units: > 0 where no foot is on the floor."""
    feet = list(FOOT_JOINTS["left"] + FOOT_JOINTS["right"])
    return np.asarray(joints, dtype=np.float64)[:, feet, 2].min(axis=1)


def off_floor(joints, above=0.01):
    """Share of frames whose lowest foot point is over `above` (metres) off the floor, and that
    height's 99th percentile (metres): how often, and how far, a lifted dancer floats."""
    low = lowest_foot_height(joints)
    return float((low > above).mean()), float(np.percentile(low, 99))

