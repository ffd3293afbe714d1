"""The built-in avatar: a ~1.75 m humanoid armature named "Dancer" with a simple mesh
skinned to it, built by code, standing at the origin facing -Y."""

import bpy
from mathutils import Vector

AVATAR_NAME = "Dancer"
HEIGHT = 1.75

# name: (head, tail, parent, half-width of the body part around it in metres)
_CENTRE = {
    "Hips": ((0, 0, 0.95), (0, 0, 1.10), None, 0.14),
    "Spine": ((0, 0, 1.10), (0, 0, 1.28), "Hips", 0.13),
    "Chest": ((0, 0, 1.28), (0, 0, 1.45), "Spine", 0.15),
    "Neck": ((0, 0, 1.45), (0, 0, 1.55), "Chest", 0.05),
    "Head": ((0, 0, 1.55), (0, 0, HEIGHT), "Neck", 0.10),
}


def _side(sign, s):
    x = lambda v: sign * v
    return {
        f"Shoulder.{s}": ((x(0.02), 0, 1.42), (x(0.19), 0, 1.43), "Chest", 0.05),
        f"UpperArm.{s}": ((x(0.19), 0, 1.43), (x(0.21), 0.02, 1.14), f"Shoulder.{s}", 0.045),
        f"ForeArm.{s}": ((x(0.21), 0.02, 1.14), (x(0.22), 0, 0.88), f"UpperArm.{s}", 0.04),
        f"Hand.{s}": ((x(0.22), 0, 0.88), (x(0.225), 0, 0.70), f"ForeArm.{s}", 0.035),
        f"Thigh.{s}": ((x(0.10), 0, 0.93), (x(0.11), -0.01, 0.50), "Hips", 0.075),
        f"Shin.{s}": ((x(0.11), -0.01, 0.50), (x(0.12), 0.02, 0.08), f"Thigh.{s}", 0.055),
        f"Foot.{s}": ((x(0.12), 0.02, 0.08), (x(0.11), -0.10, 0.02), f"Shin.{s}", 0.045),
        f"Toe.{s}": ((x(0.11), -0.10, 0.02), (x(0.10), -0.17, 0.01), f"Foot.{s}", 0.04),
    }


BONES = {**_CENTRE, **_side(1.0, "L"), **_side(-1.0, "R")}


def _box(head, tail, half):
    """8 corners of a box around the segment head-tail."""
    head, tail = Vector(head), Vector(tail)
    axis = (tail - head).normalized()
    helper = Vector((0, 0, 1)) if abs(axis.z) < 0.9 else Vector((0, -1, 0))
    u = axis.cross(helper).normalized() * half
    v = axis.cross(u).normalized() * half
    return [p + a * u + b * v for p in (head, tail) for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]


_FACES = ((0, 1, 2, 3), (7, 6, 5, 4), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0))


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
        for name, (head, tail, parent, _) in BONES.items():
            bone = edit.new(name)
            bone.head, bone.tail = head, tail
            bone.align_roll(Vector((0, -1, 0)) if abs(tail[2] - head[2]) > 0.03 else Vector((0, 0, 1)))
            if parent:
                bone.parent = edit[parent]
                bone.use_connect = Vector(edit[parent].tail) == Vector(head)
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")

    verts, faces, groups = [], [], []
    for name, (head, tail, _, half) in BONES.items():
        start = len(verts)
        verts += _box(head, tail, half)
        faces += [tuple(start + i for i in f) for f in _FACES]
        groups.append((name, range(start, start + 8)))
    mesh = bpy.data.meshes.new(f"{AVATAR_NAME} Body")
    mesh.from_pydata([tuple(v) for v in verts], [], faces)
    mesh.update()
    body = bpy.data.objects.new(f"{AVATAR_NAME} Body", mesh)
    collection.objects.link(body)
    body.parent = rig
    for name, indices in groups:
        body.vertex_groups.new(name=name).add(list(indices), 1.0, "REPLACE")
    modifier = body.modifiers.new("Armature", "ARMATURE")
    modifier.object = rig
    return rig
