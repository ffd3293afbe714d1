"""The built-in avatar's body in the real bpy module: a smooth mannequin of closed parts,
one per bone, rigidly skinned, one material, and no gap at any joint in any pose."""

import numpy as np
import pytest

from tests import addon_env


@pytest.fixture(scope="module")
def dancer():
    bpy, _ = addon_env.blender()
    addon_env.fresh_scene(bpy)
    assert bpy.ops.dance.add_avatar() == {"FINISHED"}
    return bpy, bpy.data.objects["Dancer"], bpy.data.objects["Dancer Body"]


def _parts(body):
    """{group name: (vertex indices, polygons as vertex index tuples)} of the rest mesh."""
    mesh = body.data
    names = {g.index: g.name for g in body.vertex_groups}
    owner = np.full(len(mesh.vertices), -1)
    for v in mesh.vertices:
        groups = [(g.group, g.weight) for g in v.groups]
        assert len(groups) == 1 and groups[0][1] == 1.0  # rigid: one bone, full weight
        owner[v.index] = groups[0][0]
    parts = {}
    for poly in mesh.polygons:
        verts = tuple(poly.vertices)
        (group,) = {owner[i] for i in verts}  # no polygon spans two parts
        parts.setdefault(names[group], []).append(verts)
    return owner, names, parts


def test_rest_skeleton_is_unchanged(dancer):
    _, rig, _ = dancer
    bones = rig.data.bones
    expect = {"Hips": ((0, 0, 0.95), (0, 0, 1.10)), "Head": ((0, 0, 1.55), (0, 0, 1.75)),
              "Hand.L": ((0.22, 0, 0.88), (0.225, 0, 0.70)), "Toe.R": ((-0.11, -0.10, 0.02), (-0.10, -0.17, 0.01)),
              "UpperArm.R": ((-0.19, 0, 1.43), (-0.21, 0.02, 1.14))}
    for name, (head, tail) in expect.items():
        assert np.allclose(bones[name].head_local, head, atol=1e-6) and np.allclose(bones[name].tail_local, tail, atol=1e-6)
    assert len(bones) == 21


def test_body_is_closed_smooth_parts_one_per_bone_with_one_material(dancer):
    _, rig, body = dancer
    owner, names, parts = _parts(body)
    assert set(parts) == set(rig.data.bones.keys())
    mesh = body.data
    co = np.array([tuple(v.co) for v in mesh.vertices])
    for name, polys in parts.items():
        edges = {}
        for poly in polys:
            for a, b in zip(poly, poly[1:] + poly[:1]):
                edges[(a, b)] = edges.get((a, b), 0) + 1
        # closed and consistently wound: every edge is used once in each direction
        assert all(edges.get((b, a)) == 1 and n == 1 for (a, b), n in edges.items()), name
        volume = sum(np.dot(co[p[0]], np.cross(co[p[i]], co[p[i + 1]])) for p in polys for i in range(1, len(p) - 1)) / 6
        assert volume > 0, name  # faces point outwards
    assert len(mesh.materials) == 1 and mesh.materials[0] is not None
    assert all(p.use_smooth for p in mesh.polygons)
    assert len(mesh.vertices) < 8000  # the camera framing evaluates every vertex of every frame
    top = co[:, 2].max()
    assert 1.72 < top < 1.78 and co[:, 2].min() > -0.03  # 1.75 m, standing on the floor


def _random_pose(rig, rng, max_degrees):
    from mathutils import Quaternion

    for bone in rig.pose.bones:
        axis = rng.normal(size=3)
        angle = np.radians(rng.uniform(0, max_degrees))
        bone.rotation_mode = "QUATERNION"
        bone.rotation_quaternion = Quaternion(tuple(axis / np.linalg.norm(axis)), angle)
    rig.pose.bones["Hips"].location = tuple(rng.uniform(-0.3, 0.3, size=3))


def test_no_gap_at_any_joint_in_wild_poses(dancer):
    """Every bone's head (the joint it turns about) is at least 1 cm inside its own part
    and its parent's, so the two stay joined however the joint turns (the old box-man's
    boxes only met at the joint, and opened when it bent)."""
    bpy, rig, body = dancer
    from mathutils import Vector
    from mathutils.bvhtree import BVHTree

    owner, names, parts = _parts(body)
    rng = np.random.default_rng(0)
    try:
        for trial in range(4):
            _random_pose(rig, rng, 150.0)
            bpy.context.view_layer.update()
            depsgraph = bpy.context.evaluated_depsgraph_get()
            evaluated = body.evaluated_get(depsgraph)
            mesh = evaluated.to_mesh()
            co = [tuple(v.co) for v in mesh.vertices]
            evaluated.to_mesh_clear()
            trees = {name: BVHTree.FromPolygons(co, polys) for name, polys in parts.items()}
            for bone in rig.pose.bones:
                if bone.parent is None:
                    continue
                joint = Vector(bone.head)  # armature space = the body's space (both at the origin)
                for part in (bone.name, bone.parent.name):
                    location, normal, _, distance = trees[part].find_nearest(joint)
                    assert (joint - location).dot(normal) < 0 and distance >= 0.01, (trial, bone.name, part, distance)
    finally:
        for bone in rig.pose.bones:
            bone.rotation_quaternion, bone.location = (1, 0, 0, 0), (0, 0, 0)
