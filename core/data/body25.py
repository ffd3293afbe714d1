"""Map an imported skeleton (JointMotion) to OpenPose BODY_25 joints in 3D.

Output frame: right-handed, Z up, metres, rotated about Z so the subject's REST pose
faces -Y with its left towards +X (Blender's front view looks at its face). The floor
and the horizontal origin stay where the source put them.

Direct joints: shoulders, elbows, wrists, hips, knees, ankles; neck and mid-hip are the
midpoints of the shoulders and of the hips (as OpenPose's training labels define them).
The face (nose, eyes, ears) is placed from the head joint and the head's rotation, the
heel and the toes from the ankle, the toe tip (when the rig has one) and the foot's
rotation, with offsets of an average adult scaled by the subject's torso length."""

import re

import numpy as np

from ..errors import DanceError
from ..skeleton import JOINT_INDEX, NUM_JOINTS
from .motion import axis_rotation

REFERENCE_TORSO = 0.50  # metres, mid-shoulder to mid-hip of an average adult

# Offsets in the rest pose's body axes (left, forward, up), metres, from the head joint
# (top of the neck / skull base).
FACE_OFFSETS = {
    "Nose": (0.0, 0.11, 0.05),
    "REye": (-0.032, 0.085, 0.08), "LEye": (0.032, 0.085, 0.08),
    "REar": (-0.075, 0.005, 0.065), "LEar": (0.075, 0.005, 0.065),
}
# Foot: (outward, forward, up) from the ankle (heel) or the toe tip (toes).
HEEL_BEHIND_ANKLE = 0.05
BIG_TOE_FROM_TIP = (-0.015, 0.0, 0.0)
SMALL_TOE_FROM_TIP = (0.035, -0.035, 0.0)
TOE_TIP_FROM_ANKLE = (0.0, 0.13, -0.06)  # ball of the foot, for rigs without a toe joint
BALL_TO_TIP = (0.0, 0.05, 0.0)

ASF_ROLES = {
    "hip": "{s}hipjoint", "knee": "{s}femur", "ankle": "{s}tibia", "foot": "{s}foot",
    "ball": "{s}foot", "toe_tip": "{s}toes", "shoulder": "{s}clavicle", "elbow": "{s}humerus", "wrist": "{s}radius",
}
ASF_HEAD = ("upperneck", "head")  # head point, head rotation

BVH_PARTS = {
    "hip": ("upleg", "upperleg", "thigh", "legupper", "femur", "hip"),
    "knee": ("leg", "lowerleg", "leglower", "shin", "calf", "knee", "tibia"),
    "ankle": ("foot", "ankle"),
    "shoulder": ("arm", "upperarm", "armupper", "humerus", "shldr", "shoulder"),
    "elbow": ("forearm", "lowerarm", "armlower", "elbow", "radius"),
    "wrist": ("hand", "wrist"),
}
BVH_BALL = ("toebase", "toe", "toes", "ball")
BVH_TOE_TIP = ("toebaseend", "toeend", "toesend", "ballend", "footend")
SIDES = {"L": ("left", "l"), "R": ("right", "r")}


def _normalise_name(name):
    name = name.split(":")[-1].lower()
    name = re.sub(r"^(mixamorig|bip01|bip001|character1|def)[^a-z]*", "", name)
    return re.sub(r"[^a-z0-9]", "", name)


def _find(lookup, side, parts):
    for part in parts:
        for word in SIDES[side]:
            for candidate in (word + part, part + word):
                if candidate in lookup:
                    return lookup[candidate]
    return None


def resolve_rig(motion):
    """{role: joint index} for roles '<L|R>_<hip|knee|ankle|foot|toe_tip|shoulder|elbow|wrist>'
    plus 'head' and 'head_rot'. 'foot' is the joint whose rotation orients the foot;
    'ball' and 'toe_tip' may be absent (None)."""
    names = motion.names
    rig = {}
    if motion.kind == "asf":
        index = {n: i for i, n in enumerate(names)}
        for side, s in (("L", "l"), ("R", "r")):
            for role, pattern in ASF_ROLES.items():
                rig[f"{side}_{role}"] = index.get(pattern.format(s=s))
        rig["head"], rig["head_rot"] = index.get(ASF_HEAD[0]), index.get(ASF_HEAD[1])
    else:
        lookup = {}
        for i, n in enumerate(names):
            lookup.setdefault(_normalise_name(n), i)
        for side in SIDES:
            for role, parts in BVH_PARTS.items():
                rig[f"{side}_{role}"] = _find(lookup, side, parts)
            rig[f"{side}_foot"] = rig[f"{side}_ankle"]
            rig[f"{side}_ball"] = _find(lookup, side, BVH_BALL)
            rig[f"{side}_toe_tip"] = _find(lookup, side, BVH_TOE_TIP)
        rig["head"] = rig["head_rot"] = lookup.get("head")
    missing = [role for role, idx in rig.items() if idx is None and not role.endswith(("toe_tip", "ball"))]
    if missing:
        raise DanceError(
            f"{motion.source}: cannot find the joint for {', '.join(missing)} among its joints "
            f"({', '.join(names[:12])}{', ...' if len(names) > 12 else ''}); rename the joints to common "
            "names (Hips, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase, LeftArm, LeftForeArm, LeftHand, Head, ...)"
        )
    return rig


def _to_z_up(up):
    """Rotation taking the source's up axis to +Z (Y-up sources: forward +Z goes to -Y)."""
    table = {"z": np.eye(3), "y": axis_rotation("x", np.pi / 2), "x": axis_rotation("y", -np.pi / 2),
             "-z": axis_rotation("x", np.pi), "-y": axis_rotation("x", -np.pi / 2), "-x": axis_rotation("y", np.pi / 2)}
    if up not in table:
        raise DanceError(f"unknown up axis '{up}': use x, y or z (optionally with a minus sign)")
    return table[up]


def _unit(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-9)


def to_body25(motion):
    """(T, 25, 3) float64 BODY_25 positions, Z up, metres (see the module docstring)."""
    rig = resolve_rig(motion)
    a = _to_z_up(motion.up)
    rest = motion.rest @ a.T
    left = rest[rig["L_hip"]] - rest[rig["R_hip"]]
    left[2] = 0.0
    if np.linalg.norm(left) < 1e-6:
        raise DanceError(f"{motion.source}: the rest pose's hips coincide, so the body's facing is unknown")
    left = left / np.linalg.norm(left)
    # rotate about Z so that the rest pose's left is +X (then forward = left x up = -Y)
    b = axis_rotation("z", -np.arctan2(left[1], left[0])) @ a
    pos = motion.positions @ b.T
    rot = b @ motion.rotations @ b.T
    rest = motion.rest @ b.T
    scale = np.linalg.norm(0.5 * (rest[rig["L_shoulder"]] + rest[rig["R_shoulder"]])
                           - 0.5 * (rest[rig["L_hip"]] + rest[rig["R_hip"]])) / REFERENCE_TORSO
    out = np.zeros((motion.frames, NUM_JOINTS, 3))
    J = JOINT_INDEX
    for side in ("L", "R"):
        for role, joint in (("shoulder", "Shoulder"), ("elbow", "Elbow"), ("wrist", "Wrist"),
                            ("hip", "Hip"), ("knee", "Knee"), ("ankle", "Ankle")):
            out[:, J[side + joint]] = pos[:, rig[f"{side}_{role}"]]
    out[:, J["Neck"]] = 0.5 * (out[:, J["LShoulder"]] + out[:, J["RShoulder"]])
    out[:, J["MidHip"]] = 0.5 * (out[:, J["LHip"]] + out[:, J["RHip"]])
    # body axes (left, forward, up) of the rest pose are +X, -Y, +Z
    body_axes = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])
    head, head_rot = pos[:, rig["head"]], rot[:, rig["head_rot"]]
    for name, offset in FACE_OFFSETS.items():
        local = scale * (np.asarray(offset) @ body_axes)
        out[:, J[name]] = head + head_rot @ local
    for side, outward_sign in (("L", 1.0), ("R", -1.0)):
        ankle = pos[:, rig[f"{side}_ankle"]]
        foot_rot = rot[:, rig[f"{side}_foot"]]
        axes = np.array([[outward_sign, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]])  # outward, fwd, up

        def place(origin, offset):
            return origin + foot_rot @ (scale * (np.asarray(offset) @ axes))

        ball_index, tip_index = rig[f"{side}_ball"], rig[f"{side}_toe_tip"]
        if ball_index is not None:
            ball = pos[:, ball_index]
            ball_rest = rest[ball_index]
        else:
            ball = place(ankle, TOE_TIP_FROM_ANKLE)
            ball_rest = rest[rig[f"{side}_ankle"]] + scale * np.asarray(TOE_TIP_FROM_ANKLE) @ axes
        tip = pos[:, tip_index] if tip_index is not None else place(ball, BALL_TO_TIP)
        # the heel sits behind the ankle on the sole, taken as the ball's level in the rest pose
        drop = float((ball_rest - rest[rig[f"{side}_ankle"]])[2])
        heel_local = np.array([0.0, scale * HEEL_BEHIND_ANKLE, drop])  # rest axes: -Y is forward, so back is +Y
        out[:, J[side + "Heel"]] = ankle + foot_rot @ heel_local
        out[:, J[side + "BigToe"]] = place(tip, BIG_TOE_FROM_TIP)
        out[:, J[side + "SmallToe"]] = place(tip, SMALL_TOE_FROM_TIP)
    return out


def facing_yaw(body25):
    """Yaw (radians, about +Z) of the direction each frame's pose faces, from its hip and
    shoulder lines; 0 means facing -Y (the rest facing), pi/2 facing +X."""
    body25 = np.asarray(body25)
    J = JOINT_INDEX
    left = (body25[:, J["LHip"]] - body25[:, J["RHip"]]) + (body25[:, J["LShoulder"]] - body25[:, J["RShoulder"]])
    # facing = left rotated by -90 degrees about Z; left = +X gives facing -Y
    return np.arctan2(left[:, 1], left[:, 0])


def mean_facing(body25):
    """Mean yaw (radians, facing_yaw) of a (T, 25, 3) sequence, averaged on the circle."""
    return float(np.angle(np.exp(1j * facing_yaw(body25)).mean()))


def facing_front(body25):
    """(T, 25, 3) Z-up joints turned about Z by minus the sequence's mean facing: the
    dancer faces -Y, towards the camera of front_view, whose image is this X and Z and
    whose depth is this Y (the lifter's avatar frame)."""
    body25 = np.asarray(body25, dtype=np.float64)
    yaw = mean_facing(body25)
    c, s = np.cos(-yaw), np.sin(-yaw)
    x, y = body25[..., 0], body25[..., 1]
    return np.stack([c * x - s * y, s * x + c * y, body25[..., 2]], axis=-1)


def front_view(body25):
    """(T, 25, 3) Z-up joints -> (T, 25, 2) as an orthographic camera in front of the
    dancer sees them (turned by the sequence's mean facing): x to the viewer's right, y up."""
    return facing_front(body25)[..., [0, 2]]  # facing -Y, the camera
