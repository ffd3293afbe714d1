"""Rigs other than the built-in avatar, built in the test: Mixamo names (FBX-style
Y-up armature, centimetres, rotated object) and Blender metarig names; and a rig that
is not a humanoid."""

import math
import os

import numpy as np
import pytest

from tests import addon_env

# a humanoid at metres, Z up, facing -Y: (name, head, tail, parent)
_Z = [
    ("hips", (0, 0, 0.95), (0, 0, 1.05), None), ("spine1", (0, 0, 1.05), (0, 0, 1.15), "hips"),
    ("spine2", (0, 0, 1.15), (0, 0, 1.28), "spine1"), ("chest", (0, 0, 1.28), (0, 0, 1.45), "spine2"),
    ("neck1", (0, 0, 1.45), (0, 0, 1.50), "chest"), ("neck2", (0, 0, 1.50), (0, 0, 1.55), "neck1"),
    ("head", (0, 0, 1.55), (0, 0, 1.75), "neck2"),
]
for _s, _x in (("L", 1), ("R", -1)):
    _Z += [
        (f"shoulder.{_s}", (_x * 0.02, 0, 1.42), (_x * 0.18, 0, 1.42), "chest"),
        (f"upper_arm.{_s}", (_x * 0.18, 0, 1.42), (_x * 0.45, 0, 1.40), f"shoulder.{_s}"),  # T-pose
        (f"forearm.{_s}", (_x * 0.45, 0, 1.40), (_x * 0.70, 0, 1.40), f"upper_arm.{_s}"),
        (f"hand.{_s}", (_x * 0.70, 0, 1.40), (_x * 0.88, 0, 1.40), f"forearm.{_s}"),
        (f"thigh.{_s}", (_x * 0.10, 0, 0.93), (_x * 0.11, -0.01, 0.50), "hips"),
        (f"shin.{_s}", (_x * 0.11, -0.01, 0.50), (_x * 0.12, 0.02, 0.08), f"thigh.{_s}"),
        (f"foot.{_s}", (_x * 0.12, 0.02, 0.08), (_x * 0.11, -0.10, 0.02), f"shin.{_s}"),
        (f"toe.{_s}", (_x * 0.11, -0.10, 0.02), (_x * 0.10, -0.17, 0.01), f"foot.{_s}"),
        (f"extra.{_s}", (_x * 0.10, 0.05, 0.95), (_x * 0.10, 0.05, 1.05), "hips"),  # unmapped bone
    ]

METARIG = {"hips": "spine", "spine1": "spine.001", "spine2": "spine.002", "chest": "spine.003",
           "neck1": "spine.004", "neck2": "spine.005", "head": "spine.006"}
MIXAMO = {"hips": "Hips", "spine1": "Spine", "spine2": "Spine1", "chest": "Spine2", "neck1": "Neck",
          "neck2": "NeckMid", "head": "Head"}
for _s, _side in (("L", "Left"), ("R", "Right")):
    METARIG.update({f"extra.{_s}": f"pelvis.{_s}"})
    MIXAMO.update({f"shoulder.{_s}": f"{_side}Shoulder", f"upper_arm.{_s}": f"{_side}Arm",
                   f"forearm.{_s}": f"{_side}ForeArm", f"hand.{_s}": f"{_side}Hand",
                   f"thigh.{_s}": f"{_side}UpLeg", f"shin.{_s}": f"{_side}Leg",
                   f"foot.{_s}": f"{_side}Foot", f"toe.{_s}": f"{_side}ToeBase", f"extra.{_s}": f"{_side}Extra"})


@pytest.fixture(scope="session")
def env():
    bpy, state = addon_env.blender()
    song = addon_env.write_song(os.path.join(state["root"], "rigs.wav"), seconds=4.0, seed=1)
    return bpy, state, song


def _armature(bpy, name, rename, prefix="", y_up_cm=False):
    """Build the test humanoid with renamed bones. y_up_cm: like an FBX import, the
    armature data is Y-up in centimetres and the object is rotated and scaled back."""
    data = bpy.data.armatures.new(name)
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    obj.select_set(True)
    convert = (lambda p: (100 * p[0], 100 * p[2], -100 * p[1])) if y_up_cm else (lambda p: p)
    bpy.ops.object.mode_set(mode="EDIT")
    for bone, head, tail, parent in _Z:
        eb = data.edit_bones.new(prefix + rename.get(bone, bone))
        eb.head, eb.tail = convert(head), convert(tail)
        if parent:
            eb.parent = data.edit_bones[prefix + rename.get(parent, parent)]
    bpy.ops.object.mode_set(mode="OBJECT")
    if y_up_cm:
        obj.rotation_euler = (math.pi / 2, 0, 0)
        obj.scale = (0.01, 0.01, 0.01)
    return obj


def _check_animates(bpy, scene, obj, foot_bones):
    action = obj.animation_data.action
    assert tuple(action.frame_range) == (scene.frame_start, scene.frame_end)
    bpy.context.view_layer.update()
    rest_low = min(min((obj.matrix_world @ b.head_local).z, (obj.matrix_world @ b.tail_local).z)
                   for b in obj.data.bones if b.name in foot_bones)
    lows, arm = [], []
    for f in range(scene.frame_start, scene.frame_end + 1, 8):
        scene.frame_set(f)
        mw = obj.matrix_world
        lows.append(min(min((mw @ obj.pose.bones[b].head).z, (mw @ obj.pose.bones[b].tail).z) for b in foot_bones))
        arm.append(np.array(obj.pose.bones[foot_bones[0]].matrix))
    # on the floor, or a few cm above it (the lift's smoothed floor, a step; the seeded random test weights
    # jitter far more than a trained generator), never under it
    above = np.array(lows) - rest_low
    assert above.min() > -0.01 and above.max() < 0.06 and np.abs(above).min() < 0.005
    assert max(np.abs(m - arm[0]).max() for m in arm) > 1e-3


@pytest.mark.parametrize("prefix", ["mixamorig:", ""])
def test_mixamo_rig_animates(env, prefix):
    bpy, state, song = env
    scene = addon_env.fresh_scene(bpy)
    bpy.ops.dance.load_music(filepath=song)
    obj = _armature(bpy, "Mixamo", MIXAMO, prefix=prefix, y_up_cm=True)
    assert bpy.ops.dance.generate(seed=2, style="ballet") == {"FINISHED"}
    assert obj.animation_data.action["music_to_dance"]["bone_map"] == "Mixamo"
    keyed = {fc.data_path for fc in __import__(addon_env.ADDON + ".dance_addon.compat", fromlist=["x"])
             .action_fcurves(obj.animation_data.action, obj)}
    assert f'pose.bones["{prefix}Hips"].location' in keyed
    assert not any("Extra" in p for p in keyed)  # unmapped bones are left alone
    _check_animates(bpy, scene, obj, [prefix + n for n in ("LeftFoot", "LeftToeBase", "RightFoot", "RightToeBase")])


def test_metarig_animates(env):
    bpy, state, song = env
    scene = addon_env.fresh_scene(bpy)
    bpy.ops.dance.load_music(filepath=song)
    obj = _armature(bpy, "metarig", METARIG)
    assert bpy.ops.dance.generate(seed=2, style="pop") == {"FINISHED"}
    assert obj.animation_data.action["music_to_dance"]["bone_map"] == "Blender human metarig"
    _check_animates(bpy, scene, obj, ["foot.L", "toe.L", "foot.R", "toe.R"])


def test_non_humanoid_armature_is_refused_listing_missing_bones(env):
    bpy, state, song = env
    scene = addon_env.fresh_scene(bpy)
    bpy.ops.dance.load_music(filepath=song)
    data = bpy.data.armatures.new("Crane")
    obj = bpy.data.objects.new("Crane", data)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    for i in range(3):
        eb = data.edit_bones.new(f"Bone.{i:03d}")
        eb.head, eb.tail = (0, 0, i), (0, 0, i + 1)
    bpy.ops.object.mode_set(mode="OBJECT")
    with pytest.raises(RuntimeError, match="armature 'Crane' is not a humanoid.*missing Hips"):
        bpy.ops.dance.generate(seed=0, style="pop")
    assert obj.animation_data is None
