"""Retargeting math (numpy only): 3D BODY_25 joints -> per-bone local rotations of an
armature, plus the rig description the lifting needs (its rest joints and lengths).

A rig is described like Blender describes it: bone names, parent indices and rest
matrices in armature space (Bone.matrix_local: Y along the bone). A bone map assigns
rig bones to *roles*. Each role is driven by one of three rules:

- direction: the bone turns its rest direction into the target direction with the
  smallest rotation, starting from where its parent carried it, so its twist comes
  from the parent frame (no candy-wrapper twist, no roll flips);
- frame: hips, chest and head take the full rotation between a rest and a target
  frame built from two body vectors;
- spine: bones between hips and chest share the twist between those two frames.

Unmapped bones follow their parent (identity local rotation) and are not keyed.
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import DanceError
from ..skeleton import JOINT_INDEX as J
from ..skeleton import NUM_JOINTS
from .lifting import DEFAULT_REST_JOINTS, FOOT_JOINTS, bone_lengths, torso_length

SIDES = ("L", "R")
REQUIRED_ROLES = ("hips", "chest", "head") + tuple(
    f"{r}.{s}" for s in SIDES for r in ("upper_arm", "forearm", "thigh", "shin"))
OPTIONAL_ROLES = ("spine", "neck") + tuple(
    f"{r}.{s}" for s in SIDES for r in ("shoulder", "hand", "foot", "toe"))
ALL_ROLES = REQUIRED_ROLES + OPTIONAL_ROLES

# direction roles: (from point, to point); points are BODY_25 joints or virtual points
DIRECTION_ROLES = {"neck": ("Neck", "HeadCentre")}
for _s, _side in (("L", "L"), ("R", "R")):
    DIRECTION_ROLES.update({
        f"shoulder.{_s}": ("Neck", f"{_side}Shoulder"),
        f"upper_arm.{_s}": (f"{_side}Shoulder", f"{_side}Elbow"),
        f"forearm.{_s}": (f"{_side}Elbow", f"{_side}Wrist"),
        f"thigh.{_s}": (f"{_side}Hip", f"{_side}Knee"),
        f"shin.{_s}": (f"{_side}Knee", f"{_side}Ankle"),
        f"foot.{_s}": (f"{_side}Ankle", f"{_side}Toes"),
    })
# frame roles: (primary from, primary to), (secondary from, secondary to)
FRAME_ROLES = {
    "hips": (("MidHip", "Neck"), ("RHip", "LHip")),
    "chest": (("MidHip", "Neck"), ("RShoulder", "LShoulder")),
    "head": (("Neck", "HeadCentre"), ("HeadCentre", "Nose")),
}


def points(joints):
    """BODY_25 joints (..., 25, 3) plus the virtual points the roles use."""
    pts = {name: joints[..., i, :] for name, i in J.items()}
    pts["HeadCentre"] = 0.5 * (joints[..., J["LEar"], :] + joints[..., J["REar"], :])
    pts["LToes"] = 0.5 * (joints[..., J["LBigToe"], :] + joints[..., J["LSmallToe"], :])
    pts["RToes"] = 0.5 * (joints[..., J["RBigToe"], :] + joints[..., J["RSmallToe"], :])
    return pts


# ---------------------------------------------------------------- rotation helpers

def normalise(v):
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def frame_from(primary, secondary):
    """Orthonormal frame (..., 3, 3), columns (secondary', primary, cross)."""
    y = normalise(primary)
    x = normalise(secondary - (secondary * y).sum(-1, keepdims=True) * y)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def swing(a, b, fallback_axis):
    """Smallest rotation matrices (..., 3, 3) turning unit vectors a into b; for
    opposite vectors, half a turn about fallback_axis (made perpendicular to a)."""
    v = np.cross(a, b)
    c = (a * b).sum(-1)
    k = np.zeros(a.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2], k[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    k[..., 1, 0], k[..., 2, 0], k[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    eye = np.broadcast_to(np.eye(3), k.shape)
    safe = c > -1.0 + 1e-6
    factor = np.where(safe, 1.0 / np.maximum(1.0 + c, 1e-6), 0.0)
    rot = eye + k + (k @ k) * factor[..., None, None]
    if not safe.all():
        axis = normalise(fallback_axis - (fallback_axis * a).sum(-1, keepdims=True) * a)
        half = 2.0 * axis[..., :, None] * axis[..., None, :] - eye
        rot = np.where(safe[..., None, None], rot, half)
    return rot


def matrix_to_quaternion(m):
    """(..., 3, 3) rotation matrices -> (..., 4) quaternions (w, x, y, z), w >= 0."""
    m = np.asarray(m, dtype=np.float64)
    t = np.stack([
        1 + m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2],
        1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
        1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
        1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
    ], axis=-1)
    best = t.argmax(-1)
    q = np.empty(m.shape[:-2] + (4,))
    s = np.sqrt(np.maximum(np.take_along_axis(t, best[..., None], -1)[..., 0], 1e-12)) * 2.0
    cands = [
        (0.25 * s, (m[..., 2, 1] - m[..., 1, 2]) / s, (m[..., 0, 2] - m[..., 2, 0]) / s, (m[..., 1, 0] - m[..., 0, 1]) / s),
        ((m[..., 2, 1] - m[..., 1, 2]) / s, 0.25 * s, (m[..., 0, 1] + m[..., 1, 0]) / s, (m[..., 0, 2] + m[..., 2, 0]) / s),
        ((m[..., 0, 2] - m[..., 2, 0]) / s, (m[..., 0, 1] + m[..., 1, 0]) / s, 0.25 * s, (m[..., 1, 2] + m[..., 2, 1]) / s),
        ((m[..., 1, 0] - m[..., 0, 1]) / s, (m[..., 0, 2] + m[..., 2, 0]) / s, (m[..., 1, 2] + m[..., 2, 1]) / s, 0.25 * s),
    ]
    for i, cand in enumerate(cands):
        sel = best == i
        q[sel] = np.stack(cand, axis=-1)[sel]
    q = normalise(q)
    return np.where(q[..., :1] < 0, -q, q)


def quaternion_to_matrix(q):
    q = normalise(np.asarray(q, dtype=np.float64))
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def slerp(q0, q1, t):
    dot = (q0 * q1).sum(-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin = np.sin(theta)
    small = sin < 1e-6
    a = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / np.where(small, 1.0, sin))
    b = np.where(small, t, np.sin(t * theta) / np.where(small, 1.0, sin))
    return normalise(a * q0 + b * q1)


def continuous_quaternions(q):
    """Flip signs along time (axis 0) so consecutive quaternions are in the same
    hemisphere: interpolating keys then never takes the long way round."""
    q = q.copy()
    if len(q) > 1:
        flip = (q[1:] * q[:-1]).sum(-1) < 0
        sign = np.where(np.cumsum(flip, axis=0) % 2 == 1, -1.0, 1.0)
        q[1:] *= sign[..., None]
    return q


# ---------------------------------------------------------------- rig description

@dataclass
class RestRig:
    names: list  # bone names
    parents: np.ndarray  # (B,) parent index, -1 for none
    rest: np.ndarray  # (B, 4, 4) Bone.matrix_local (armature space)
    tails: np.ndarray  # (B, 3) tail positions in armature space
    roles: dict = field(default_factory=dict)  # role -> [bone indices]

    def __post_init__(self):
        self.parents = np.asarray(self.parents, dtype=np.int64)
        self.rest = np.asarray(self.rest, dtype=np.float64)
        self.tails = np.asarray(self.tails, dtype=np.float64)
        self.index = {n: i for i, n in enumerate(self.names)}

    @property
    def heads(self):
        return self.rest[:, :3, 3]

    def head(self, role):
        return self.heads[self.roles[role][0]]

    def tail(self, role):
        return self.tails[self.roles[role][-1]]

    def order(self):
        """Bones sorted so every parent comes before its children."""
        depth = np.zeros(len(self.names), dtype=np.int64)
        for i in range(len(self.names)):
            p, d = self.parents[i], 0
            while p >= 0:
                d, p = d + 1, self.parents[p]
            depth[i] = d
        return list(np.argsort(depth, kind="stable"))


def match_bone_map(bone_map, bone_names):
    """Roles of one bone map resolved against a rig's bone names.

    bone_map: {"name", "bones": {role: [names]}, "prefixes": [...]} (as in the JSON
    files). Returns (roles {role: [names]}, missing [names of required bones])."""
    names = set(bone_names)
    best = None
    for prefix in bone_map.get("prefixes", [""]):
        roles, missing = {}, []
        for role, wanted in bone_map["bones"].items():
            if role not in ALL_ROLES:
                raise DanceError(f"bone map '{bone_map.get('name')}': unknown role '{role}'; "
                                 f"roles are {', '.join(ALL_ROLES)}")
            wanted = [wanted] if isinstance(wanted, str) else list(wanted)
            found = [prefix + w for w in wanted if prefix + w in names]
            if role in REQUIRED_ROLES and len(found) < 1:
                missing.append(prefix + wanted[0])
            if found:
                roles[role] = found
        for role in REQUIRED_ROLES:
            if role not in bone_map["bones"]:
                missing.append(f"<{role}>")
        if best is None or len(missing) < len(best[1]):
            best = (roles, missing)
    return best


def detect_bone_map(bone_maps, bone_names, rig_name="the armature"):
    """Pick the first map whose required bones are all present. DanceError otherwise,
    naming the missing bones of the closest map."""
    if not bone_maps:
        raise DanceError("no bone maps found: reinstall the Music to Dance extension")
    scored = []
    for bone_map in bone_maps:
        roles, missing = match_bone_map(bone_map, bone_names)
        if not missing:
            return bone_map, roles
        scored.append((len(missing), bone_map, missing))
    scored.sort(key=lambda item: item[0])
    _, closest, missing = scored[0]
    raise DanceError(
        f"{rig_name} is not a humanoid rig Music to Dance knows: closest bone map "
        f"'{closest['name']}' is missing {', '.join(missing[:12])}"
        f"{' ...' if len(missing) > 12 else ''}. Rename those bones, add a bone map "
        f"JSON file to the add-on's bone_maps folder, or use the built-in avatar.")


def canonical_frame(rest_joints_arm):
    """(M, origin): M (3, 3) columns = the rig's left, back and up axes in armature
    space; origin = the floor point under its mid-hip. avatar frame -> armature:
    x_arm = origin + M @ x_avatar."""
    up = rest_joints_arm[J["Neck"]] - rest_joints_arm[J["MidHip"]]
    left = rest_joints_arm[J["LHip"]] - rest_joints_arm[J["RHip"]]
    frame = frame_from(up, left)  # columns: left', up, left' x up
    m = np.stack([frame[:, 0], -frame[:, 2], frame[:, 1]], axis=-1)  # left, back=up x left, up
    feet = list(FOOT_JOINTS["left"] + FOOT_JOINTS["right"])
    heights = (rest_joints_arm[feet] - rest_joints_arm[J["MidHip"]]) @ m[:, 2]
    origin = rest_joints_arm[J["MidHip"]] + heights.min() * m[:, 2]
    return m, origin


def rig_rest_joints(rig):
    """BODY_25 joints of the rig at rest, in armature space. Joints the rig has no
    bones for (face, heels, small toes) are placed from DEFAULT_REST_JOINTS, scaled by
    the rig's torso and turned into its own frame."""
    r = rig.roles
    joints = np.full((NUM_JOINTS, 3), np.nan)
    for s in SIDES:
        joints[J[f"{s}Hip"]] = rig.head(f"thigh.{s}")
        joints[J[f"{s}Knee"]] = rig.head(f"shin.{s}")
        joints[J[f"{s}Ankle"]] = rig.head(f"foot.{s}") if f"foot.{s}" in r else rig.tail(f"shin.{s}")
        joints[J[f"{s}Shoulder"]] = rig.head(f"upper_arm.{s}")
        joints[J[f"{s}Elbow"]] = rig.head(f"forearm.{s}")
        joints[J[f"{s}Wrist"]] = rig.head(f"hand.{s}") if f"hand.{s}" in r else rig.tail(f"forearm.{s}")
    joints[J["MidHip"]] = 0.5 * (joints[J["LHip"]] + joints[J["RHip"]])
    if "neck" in r:
        joints[J["Neck"]] = rig.head("neck")
    else:
        joints[J["Neck"]] = rig.head("head")
    # Joints from the default body, placed in the rig's frame and scale.
    m, _ = canonical_frame(np.where(np.isnan(joints), 0.0, joints))
    d = DEFAULT_REST_JOINTS
    scale = torso_length(joints) / torso_length(d)
    for name in ("Nose", "REye", "LEye", "REar", "LEar"):
        joints[J[name]] = joints[J["Neck"]] + scale * m @ (d[J[name]] - d[J["Neck"]])
    up = m[:, 2]
    for s in SIDES:
        ankle = joints[J[f"{s}Ankle"]]
        if f"toe.{s}" in r:
            toe = rig.tail(f"toe.{s}")
        elif f"foot.{s}" in r:
            toe = rig.tail(f"foot.{s}")
        else:
            toe = ankle + scale * m @ (d[J[f"{s}BigToe"]] - d[J[f"{s}Ankle"]])
        joints[J[f"{s}BigToe"]] = toe
        joints[J[f"{s}SmallToe"]] = toe + scale * m @ (d[J[f"{s}SmallToe"]] - d[J[f"{s}BigToe"]])
        floor_drop = min(0.0, float((toe - ankle) @ up))
        joints[J[f"{s}Heel"]] = ankle + floor_drop * up + scale * m @ np.array([0.0, 0.05, 0.0])
    return joints


def rest_rig_from_bones(names, parents, rest, tails, roles_by_name):
    rig = RestRig(list(names), parents, rest, tails)
    rig.roles = {role: [rig.index[n] for n in bones] for role, bones in roles_by_name.items()}
    return rig


# ---------------------------------------------------------------- solving

@dataclass
class Pose:
    rotations: np.ndarray  # (N, B, 4) local quaternions (w, x, y, z), sign-continuous
    hips_location: np.ndarray  # (N, 3) location of the hips bone in its rest frame
    keyed: list  # bone indices that carry keys (mapped bones)
    hips: int  # bone index of the hips


def solve_pose(rig, joints_arm, rest_joints_arm=None):
    """Local rotations for every bone so the rig follows (N, 25, 3) joints given in
    armature space, and the hips location. rest_joints_arm: the rig's rest joints
    (rig_rest_joints(rig) if not given)."""
    if rest_joints_arm is None:
        rest_joints_arm = rig_rest_joints(rig)
    joints_arm = np.asarray(joints_arm, dtype=np.float64)
    n, b = len(joints_arm), len(rig.names)
    pts, rest_pts = points(joints_arm), points(rest_joints_arm)
    rest_rot = rig.rest[:, :3, :3]
    role_of = {}
    for role, bones in rig.roles.items():
        for k, bone in enumerate(bones):
            role_of[bone] = (role, k, len(bones))
    delta = np.zeros((b, n, 3, 3))
    identity = np.broadcast_to(np.eye(3), (n, 3, 3))

    def frame_delta(role):
        (pa, pb), (sa, sb) = FRAME_ROLES[role]
        target = frame_from(pts[pb] - pts[pa], pts[sb] - pts[sa])
        rest = frame_from(rest_pts[pb] - rest_pts[pa], rest_pts[sb] - rest_pts[sa])
        return target @ rest.T

    frames = {role: frame_delta(role) for role in FRAME_ROLES}
    frame_q = {role: matrix_to_quaternion(m) for role, m in frames.items()}
    for i in rig.order():
        p = rig.parents[i]
        parent = delta[p] if p >= 0 else identity
        role, k, count = role_of.get(i, (None, 0, 0))
        if role in FRAME_ROLES and k == 0:
            delta[i] = frames[role]
        elif role == "spine":
            t = (k + 1.0) / (count + 1.0)
            delta[i] = quaternion_to_matrix(slerp(frame_q["hips"], frame_q["chest"], t))
        elif role in DIRECTION_ROLES and k == 0:
            a, z = DIRECTION_ROLES[role]
            rest_dir = normalise(rest_pts[z] - rest_pts[a])
            carried = parent @ rest_dir
            target = normalise(pts[z] - pts[a])
            side = parent @ rest_rot[i][:, 0]  # the bone's carried X axis
            delta[i] = swing(carried, target, side) @ parent
        else:
            delta[i] = parent
    basis = np.zeros((n, b, 3, 3))
    for i in range(b):
        p = rig.parents[i]
        parent = delta[p] if p >= 0 else identity
        r = rest_rot[i]
        basis[:, i] = r.T @ np.swapaxes(parent, -1, -2) @ delta[i] @ r
    rotations = continuous_quaternions(matrix_to_quaternion(basis))
    hips = rig.roles["hips"][0]
    hips_head = rig.heads[hips]
    offset = rest_joints_arm[J["MidHip"]] - hips_head
    posed_head = pts["MidHip"] - delta[hips] @ offset
    hips_location = (posed_head - hips_head) @ rest_rot[hips]  # R^T (x) for row vectors
    keyed = sorted(set(role_of))
    return Pose(rotations=rotations, hips_location=hips_location, keyed=keyed, hips=hips)


def forward_kinematics(rig, rotations, hips_location, hips):
    """Posed armature-space bone matrices (N, B, 4, 4), as Blender computes them."""
    n, b = rotations.shape[:2]
    out = np.zeros((n, b, 4, 4))
    basis = np.zeros((n, b, 4, 4))
    basis[:, :, :3, :3] = quaternion_to_matrix(rotations)
    basis[:, :, 3, 3] = 1.0
    basis[:, hips, :3, 3] = hips_location
    for i in rig.order():
        p = rig.parents[i]
        local = rig.rest[i] if p < 0 else np.linalg.inv(rig.rest[p]) @ rig.rest[i]
        base = local if p < 0 else out[:, p] @ local
        out[:, i] = base @ basis[:, i]
    return out


FOOT_ROLES = ("foot.L", "foot.R", "toe.L", "toe.R")


def ground_pose(rig, pose, foot_height, up):
    """Move the hips along `up` (armature space) so the rig's lowest foot point (heads
    and tails of its foot and toe bones, or shin bones if it has none) is `foot_height` (N,) above where
    it is at rest: the posed rig's own feet, not the lifted joints, meet the floor."""
    mats = forward_kinematics(rig, pose.rotations, pose.hips_location, pose.hips)
    feet = [i for role in FOOT_ROLES if role in rig.roles for i in rig.roles[role]]
    feet = feet or [rig.roles[r][-1] for r in ("shin.L", "shin.R")]
    # points of each foot bone at rest, in the bone's own space: head (origin) and tail
    foot_mats = mats[:, feet]
    heads = foot_mats[..., :3, 3]
    tail_local = np.einsum("bij,bj->bi", np.linalg.inv(rig.rest[feet])[:, :3, :3],
                           rig.tails[feet] - rig.heads[feet])
    tails = heads + np.einsum("nbij,bj->nbi", foot_mats[..., :3, :3], tail_local)
    posed = np.concatenate([heads, tails], axis=1) @ up
    rest = np.concatenate([rig.heads[feet], rig.tails[feet]]) @ up
    shift = foot_height - (posed.min(axis=1) - rest.min())
    hips_rot = rig.rest[pose.hips][:3, :3]
    pose.hips_location = pose.hips_location + (shift[:, None] * up[None, :]) @ hips_rot
    return pose


def rig_lengths(rest_joints_arm):
    """(24,) bone lengths of the rig's BODY_25 rest skeleton (armature units)."""
    return bone_lengths(rest_joints_arm)
