"""The built-in avatar: a ~1.75 m humanoid armature named "Dancer" with a smooth
mannequin body skinned to it, built by code, standing at the origin facing -Y.

The body is an artist's wooden mannequin: one closed, smooth-shaded capsule (an ellipsoid
for the head) per bone, each rigidly weighted to its bone, one material. Every bone turns
about its head, and the head of every bone lies inside its parent's capsule as well as
its own, so parent and child overlap in every pose and no gap can open at a joint; the
rounded capsule ends are the ball joints."""

import bpy
import numpy as np
from mathutils import Vector

AVATAR_NAME = "Dancer"
BODY_NAME = f"{AVATAR_NAME} Body"
MATERIAL_NAME = f"{AVATAR_NAME} Skin"
HEIGHT = 1.75
SKIN_COLOUR = (0.80, 0.62, 0.46)  # light wood

# name: (head, tail, parent); retargeting reads these, so they are fixed
_CENTRE = {
    "Hips": ((0, 0, 0.95), (0, 0, 1.10), None),
    "Spine": ((0, 0, 1.10), (0, 0, 1.28), "Hips"),
    "Chest": ((0, 0, 1.28), (0, 0, 1.45), "Spine"),
    "Neck": ((0, 0, 1.45), (0, 0, 1.55), "Chest"),
    "Head": ((0, 0, 1.55), (0, 0, HEIGHT), "Neck"),
}


def _side(sign, s):
    x = lambda v: sign * v
    return {
        f"Shoulder.{s}": ((x(0.02), 0, 1.42), (x(0.19), 0, 1.43), "Chest"),
        f"UpperArm.{s}": ((x(0.19), 0, 1.43), (x(0.21), 0.02, 1.14), f"Shoulder.{s}"),
        f"ForeArm.{s}": ((x(0.21), 0.02, 1.14), (x(0.22), 0, 0.88), f"UpperArm.{s}"),
        f"Hand.{s}": ((x(0.22), 0, 0.88), (x(0.225), 0, 0.70), f"ForeArm.{s}"),
        f"Thigh.{s}": ((x(0.10), 0, 0.93), (x(0.11), -0.01, 0.50), "Hips"),
        f"Shin.{s}": ((x(0.11), -0.01, 0.50), (x(0.12), 0.02, 0.08), f"Thigh.{s}"),
        f"Foot.{s}": ((x(0.12), 0.02, 0.08), (x(0.11), -0.10, 0.02), f"Shin.{s}"),
        f"Toe.{s}": ((x(0.11), -0.10, 0.02), (x(0.10), -0.17, 0.01), f"Foot.{s}"),
    }


BONES = {**_CENTRE, **_side(1.0, "L"), **_side(-1.0, "R")}


# The body part of each bone: a capsule from `a` to `b` (default: the bone's head and tail)
# with elliptical cross-sections, radii (across, through) at a and at b, and rounded ends
# reaching `caps` metres beyond a and b. "Across" is world X projected off the capsule's
# axis (the body's width for the torso, the foot's width); "through" is perpendicular to
# both (the torso's depth, the foot's height, the hand's breadth).
_SHAPE_CENTRE = {
    "Hips": dict(r=((0.150, 0.105), (0.135, 0.095)), caps=(0.12, 0.06)),
    "Spine": dict(r=((0.125, 0.085), (0.135, 0.090))),
    "Chest": dict(r=((0.140, 0.095), (0.165, 0.100)), caps=(0.10, 0.07)),
    "Neck": dict(r=((0.048, 0.048), (0.045, 0.045))),
    "Head": dict(a=(0, -0.008, 1.615), b=(0, -0.012, 1.665), r=((0.075, 0.090), (0.082, 0.098)), caps=(0.085, 0.085)),
}


def _shape_side(s):
    return {
        f"Shoulder.{s}": dict(r=((0.060, 0.060), (0.056, 0.056))),
        f"UpperArm.{s}": dict(r=((0.052, 0.052), (0.040, 0.040))),
        f"ForeArm.{s}": dict(r=((0.040, 0.040), (0.030, 0.032))),
        f"Hand.{s}": dict(r=((0.022, 0.040), (0.016, 0.034)), caps=(0.025, 0.025)),
        f"Thigh.{s}": dict(r=((0.085, 0.085), (0.058, 0.058))),
        f"Shin.{s}": dict(r=((0.058, 0.058), (0.040, 0.040))),
        f"Foot.{s}": dict(r=((0.042, 0.042), (0.042, 0.026)), caps=(0.045, 0.02)),
        f"Toe.{s}": dict(r=((0.040, 0.024), (0.034, 0.016)), caps=(0.02, 0.025)),
    }


SHAPES = {**_SHAPE_CENTRE, **_shape_side("L"), **_shape_side("R")}
_AROUND = 20  # vertices around each ring
_CAP_RINGS, _BODY_RINGS = 5, 6


def capsule(a, b, radii_a, radii_b, cap_a, cap_b, across=(1.0, 0.0, 0.0)):
    """(vertices (V, 3), faces as index tuples) of a closed capsule with outward-facing
    faces: rings of elliptical cross-section from a to b, elliptical end caps."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    axis = b - a
    length = float(np.linalg.norm(axis))
    axis = axis / length if length > 1e-9 else np.array([0.0, 0.0, 1.0])
    u = np.asarray(across, dtype=np.float64) - axis * float(np.dot(across, axis))
    if np.linalg.norm(u) < 1e-6:
        u = np.array([0.0, 1.0, 0.0]) - axis * axis[1]
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    ra, rb = np.asarray(radii_a, dtype=np.float64), np.asarray(radii_b, dtype=np.float64)
    rings = []  # (position along the axis, (radius across, radius through))
    for k in range(1, _CAP_RINGS + 1):
        t = k / _CAP_RINGS * (np.pi / 2)
        rings.append((-cap_a * np.cos(t), ra * np.sin(t)))
    for k in range(1, _BODY_RINGS):
        f = k / _BODY_RINGS
        rings.append((f * length, (1 - f) * ra + f * rb))
    for k in range(_CAP_RINGS, 0, -1):
        t = k / _CAP_RINGS * (np.pi / 2)
        rings.append((length + cap_b * np.cos(t), rb * np.sin(t)))
    angles = np.arange(_AROUND) * (2 * np.pi / _AROUND)
    cos, sin = np.cos(angles)[:, None], np.sin(angles)[:, None]
    verts = [a - axis * cap_a]
    for s, (r_across, r_through) in rings:
        verts.extend(a + axis * s + cos * u * r_across + sin * v * r_through)
    verts.append(b + axis * cap_b)
    last = len(verts) - 1
    faces = [(0, 1 + (i + 1) % _AROUND, 1 + i) for i in range(_AROUND)]
    for ring in range(len(rings) - 1):
        p, q = 1 + ring * _AROUND, 1 + (ring + 1) * _AROUND
        faces += [(p + i, p + (i + 1) % _AROUND, q + (i + 1) % _AROUND, q + i) for i in range(_AROUND)]
    p = 1 + (len(rings) - 1) * _AROUND
    faces += [(last, p + i, p + (i + 1) % _AROUND) for i in range(_AROUND)]
    return np.array(verts), faces


def body_parts():
    """{bone name: (vertices, faces)} of the mannequin in rest position (metres)."""
    parts = {}
    for name, (head, tail, _) in BONES.items():
        shape = SHAPES[name]
        (ra, rb), caps = shape["r"], shape.get("caps", (shape["r"][0][0], shape["r"][1][0]))
        parts[name] = capsule(shape.get("a", head), shape.get("b", tail), ra, rb, *caps)
    return parts


def _skin_material():
    mat = bpy.data.materials.new(MATERIAL_NAME)
    mat.diffuse_color = (*SKIN_COLOUR, 1.0)  # the viewport's solid shading and Workbench
    tree = mat.node_tree
    if tree is None:  # 4.5: node trees are opt-in
        mat.use_nodes = True
        tree = mat.node_tree
    bsdf = next((n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = (*SKIN_COLOUR, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.5
    return mat


def build_avatar(context, location=(0.0, 0.0, 0.0)):
    """Create the armature and its skinned mesh in the active collection; return the
    armature object (made active and selected)."""
    collection = context.collection or context.scene.collection
    arm_data = bpy.data.armatures.new(AVATAR_NAME)
    rig = bpy.data.objects.new(AVATAR_NAME, arm_data)
    rig.location = location
    collection.objects.link(rig)
    view_layer = context.view_layer
    for obj in view_layer.objects:
        obj.select_set(False)
    view_layer.objects.active = rig
    rig.select_set(True)
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        edit = arm_data.edit_bones
        for name, (head, tail, parent) in BONES.items():
            bone = edit.new(name)
            bone.head, bone.tail = head, tail
            bone.align_roll(Vector((0, -1, 0)) if abs(tail[2] - head[2]) > 0.03 else Vector((0, 0, 1)))
            if parent:
                bone.parent = edit[parent]
                bone.use_connect = Vector(edit[parent].tail) == Vector(head)
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")

    verts, faces, groups = [], [], []
    for name, (part_verts, part_faces) in body_parts().items():
        start = sum(len(v) for v in verts)
        verts.append(part_verts)
        faces += [tuple(start + i for i in f) for f in part_faces]
        groups.append((name, range(start, start + len(part_verts))))
    mesh = bpy.data.meshes.new(BODY_NAME)
    mesh.from_pydata(np.concatenate(verts).tolist(), [], faces)
    mesh.polygons.foreach_set("use_smooth", np.ones(len(mesh.polygons), dtype=bool))
    mesh.materials.append(_skin_material())
    mesh.update()
    body = bpy.data.objects.new(BODY_NAME, mesh)
    collection.objects.link(body)
    body.parent = rig
    for name, indices in groups:
        body.vertex_groups.new(name=name).add(list(indices), 1.0, "REPLACE")
    modifier = body.modifiers.new("Armature", "ARMATURE")
    modifier.object = rig
    return rig
