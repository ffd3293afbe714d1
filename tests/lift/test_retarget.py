"""Retargeting math on rigs built in numpy: directions reached, no twist, no flips."""

import numpy as np
import pytest

from core.errors import DanceError
from core.lift import retarget as rm
from core.lift.lifting import DEFAULT_REST_JOINTS, J, bone_lengths

D = DEFAULT_REST_JOINTS


def _rest_matrix(head, tail, roll_vec):
    y = rm.normalise(tail - head)
    x = rm.normalise(roll_vec - (roll_vec @ y) * y)
    m = np.eye(4)
    m[:3, :3] = np.stack([x, y, np.cross(x, y)], axis=-1)
    m[:3, 3] = head
    return m


def build_rig(rotation=np.eye(3), seed=0, prefix=""):
    """A humanoid rig on DEFAULT_REST_JOINTS with random bone rolls; `rotation` turns
    the armature space (e.g. Y-up like an FBX import)."""
    rng = np.random.default_rng(seed)
    mid = lambda a, b, t=0.5: (1 - t) * D[J[a]] + t * D[J[b]]
    bones = {  # name: (head, tail, parent, role)
        "Hips": (D[J["MidHip"]], mid("MidHip", "Neck", 0.3), None, "hips"),
        "Spine": (mid("MidHip", "Neck", 0.3), mid("MidHip", "Neck", 0.65), "Hips", "spine"),
        "Chest": (mid("MidHip", "Neck", 0.65), D[J["Neck"]], "Spine", "chest"),
        "Neck": (D[J["Neck"]], D[J["Neck"]] + [0, 0, 0.09], "Chest", "neck"),
        "Head": (D[J["Neck"]] + [0, 0, 0.09], D[J["Neck"]] + [0, 0, 0.3], "Neck", "head"),
    }
    for s in "LR":
        bones.update({
            f"Shoulder.{s}": (D[J["Neck"]] - [0, 0, 0.03], D[J[f"{s}Shoulder"]], "Chest", f"shoulder.{s}"),
            f"UpperArm.{s}": (D[J[f"{s}Shoulder"]], D[J[f"{s}Elbow"]], f"Shoulder.{s}", f"upper_arm.{s}"),
            f"ForeArm.{s}": (D[J[f"{s}Elbow"]], D[J[f"{s}Wrist"]], f"UpperArm.{s}", f"forearm.{s}"),
            f"Hand.{s}": (D[J[f"{s}Wrist"]], D[J[f"{s}Wrist"]] - [0, 0, 0.15], f"ForeArm.{s}", f"hand.{s}"),
            f"Thigh.{s}": (D[J[f"{s}Hip"]], D[J[f"{s}Knee"]], "Hips", f"thigh.{s}"),
            f"Shin.{s}": (D[J[f"{s}Knee"]], D[J[f"{s}Ankle"]], f"Thigh.{s}", f"shin.{s}"),
            f"Foot.{s}": (D[J[f"{s}Ankle"]], D[J[f"{s}BigToe"]] + [0, 0.07, 0], f"Shin.{s}", f"foot.{s}"),
            f"Toe.{s}": (D[J[f"{s}BigToe"]] + [0, 0.07, 0], D[J[f"{s}BigToe"]], f"Foot.{s}", f"toe.{s}"),
        })
    names = list(bones)
    rest = np.array([_rest_matrix(h, t, rng.normal(size=3)) for h, t, _, _ in bones.values()])
    world = np.eye(4)
    world[:3, :3] = rotation
    rest = world @ rest
    tails = np.array([t for _, t, _, _ in bones.values()]) @ rotation.T
    parents = [names.index(p) if p else -1 for _, _, p, _ in bones.values()]
    roles = {}
    for name, (_, _, _, role) in bones.items():
        roles.setdefault(role, []).append(prefix + name)
    return rm.rest_rig_from_bones([prefix + n for n in names], parents, rest, tails, roles)


def _dance(rig, n=120, seed=0):
    """Target joints: the rig's rest joints with limbs swung around smoothly."""
    rest = rm.rig_rest_joints(rig)
    m, origin = rm.canonical_frame(rest)
    canon = (rest - origin) @ m
    rng = np.random.default_rng(seed)
    t = np.arange(n) / 30.0
    joints = np.repeat(canon[None], n, axis=0)
    for chain in (("LShoulder", "LElbow", "LWrist"), ("RHip", "RKnee", "RAnkle", "RBigToe", "RSmallToe", "RHeel")):
        pivot = canon[J[chain[0]]]
        ang = 0.8 * np.sin(2 * np.pi * rng.uniform(0.3, 1.0) * t)
        c, s = np.cos(ang), np.sin(ang)
        rot = np.zeros((n, 3, 3))
        rot[:, 0, 0] = 1
        rot[:, 1, 1], rot[:, 1, 2], rot[:, 2, 1], rot[:, 2, 2] = c, -s, s, c
        for name in chain[1:]:
            joints[:, J[name]] = pivot + np.einsum("nij,j->ni", rot, canon[J[name]] - pivot)
    joints[:, :, 0] += 0.2 * np.sin(t)[:, None]  # root motion
    return origin + joints @ m.T, rest


@pytest.mark.parametrize("rotation", [np.eye(3), np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])])
def test_rest_joints_give_the_rest_pose(rotation):
    rig = build_rig(rotation)
    rest = rm.rig_rest_joints(rig)
    pose = rm.solve_pose(rig, rest[None].repeat(3, 0), rest)
    assert np.allclose(pose.rotations[..., 0], 1.0, atol=1e-6)
    assert np.allclose(pose.hips_location, 0.0, atol=1e-9)


@pytest.mark.parametrize("rotation", [np.eye(3), np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])])
def test_posed_rig_follows_target_directions_and_root(rotation):
    rig = build_rig(rotation, seed=4)
    joints, rest = _dance(rig)
    pose = rm.solve_pose(rig, joints, rest)
    mats = rm.forward_kinematics(rig, pose.rotations, pose.hips_location, pose.hips)
    pts, rest_pts = rm.points(joints), rm.points(rest)
    for role, (a, b) in rm.DIRECTION_ROLES.items():
        i = rig.roles[role][0]
        rest_local = np.linalg.inv(rig.rest[i][:3, :3]) @ rm.normalise(rest_pts[b] - rest_pts[a])
        posed = np.einsum("nij,j->ni", mats[:, i, :3, :3], rest_local)
        assert np.allclose(posed, rm.normalise(pts[b] - pts[a]), atol=1e-6), role
    thighs = [rig.roles["thigh.L"][0], rig.roles["thigh.R"][0]]
    posed_mid = mats[:, thighs][..., :3, 3].mean(axis=1)
    assert np.allclose(posed_mid, joints[:, J["MidHip"]], atol=1e-6)


def test_limb_rotations_have_no_twist_and_no_flips():
    rig = build_rig(seed=2)
    joints, rest = _dance(rig, n=200, seed=3)
    pose = rm.solve_pose(rig, joints, rest)
    for role in ("upper_arm.L", "forearm.L", "thigh.R", "shin.R"):
        i = rig.roles[role][0]
        q = pose.rotations[:, i]
        # swing only: the rotation axis is perpendicular to the bone's rest direction
        a, b = rm.DIRECTION_ROLES[role]
        pts = rm.points(rest)
        local_dir = rig.rest[i][:3, :3].T @ rm.normalise(pts[b] - pts[a])
        assert np.abs(q[:, 1:] @ local_dir).max() < 1e-6, role
        assert ((q[1:] * q[:-1]).sum(-1) > 0.98).all(), role  # smooth, sign-continuous


def test_unmapped_rig_is_refused_with_missing_bones():
    bone_map = {"name": "Test", "bones": {r: [r.replace(".", "_")] for r in rm.REQUIRED_ROLES}}
    names = [r.replace(".", "_") for r in rm.REQUIRED_ROLES]
    roles, missing = rm.match_bone_map(bone_map, names)
    assert not missing and roles["hips"] == ["hips"]
    with pytest.raises(DanceError, match="missing.*forearm_L"):
        rm.detect_bone_map([bone_map], [n for n in names if n != "forearm_L"], "Cube")


def test_bone_map_prefixes():
    bone_map = {"name": "Prefixed", "prefixes": ["mixamorig:", ""],
                "bones": {r: [r] for r in rm.REQUIRED_ROLES}}
    found, roles = rm.detect_bone_map([bone_map], ["mixamorig:" + r for r in rm.REQUIRED_ROLES])
    assert roles["head"] == ["mixamorig:head"]
    found, roles = rm.detect_bone_map([bone_map], list(rm.REQUIRED_ROLES))
    assert roles["head"] == ["head"]


def test_quaternion_round_trip():
    rng = np.random.default_rng(0)
    q = rm.normalise(rng.normal(size=(500, 4)))
    q[:, 0] = np.abs(q[:, 0])
    assert np.allclose(rm.matrix_to_quaternion(rm.quaternion_to_matrix(q)), q, atol=1e-9)
    a, b = rm.normalise(rng.normal(size=(500, 3))), rm.normalise(rng.normal(size=(500, 3)))
    r = rm.swing(a, b, rng.normal(size=(500, 3)))
    assert np.allclose(np.einsum("nij,nj->ni", r, a), b, atol=1e-9)
    assert np.allclose(np.einsum("nij,nj->ni", rm.swing(a, -a, b), a), -a, atol=1e-9)
