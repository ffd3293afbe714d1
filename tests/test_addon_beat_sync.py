"""Sync to Beat in the real bpy module: on by default, and turning it off keys the dance
as generated (the keyed motion differs, the frame range does not)."""

import os

import numpy as np
import pytest

from tests import addon_env


@pytest.fixture(scope="module")
def env():
    bpy, state = addon_env.blender()
    song = addon_env.write_song(os.path.join(state["root"], "beat_sync_groove.wav"), seconds=8.0)
    shipped = os.path.join(addon_env.REPO, "assets", "weights", "generator.npz")
    return bpy, song, shipped


def _keyed(bpy, song, weights, **generate):
    addon_env.fresh_scene(bpy, weights=weights)
    assert bpy.ops.dance.load_music(filepath=song) == {"FINISHED"}
    assert bpy.ops.dance.generate(seed=2, style="pop", target="AVATAR", **generate) == {"FINISHED"}
    obj = bpy.data.objects["Dancer"]
    compat = __import__(addon_env.ADDON + ".dance_addon.compat", fromlist=["x"])
    curves = {}
    for fc in compat.action_fcurves(obj.animation_data.action, obj):
        co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        curves[(fc.data_path, fc.array_index)] = co.reshape(-1, 2)
    return curves


def test_sync_to_beat_is_on_by_default(env):
    bpy, song, weights = env
    scene = addon_env.fresh_scene(bpy, weights=weights)
    assert scene.dance.beat_sync is True
    assert bpy.ops.dance.generate.get_rna_type().properties["beat_sync"].default is True


def test_sync_to_beat_on_and_off_key_different_motion(env):
    bpy, song, weights = env
    on = _keyed(bpy, song, weights)  # the default: on
    again = _keyed(bpy, song, weights, beat_sync=True)
    off = _keyed(bpy, song, weights, beat_sync=False)
    assert on.keys() == off.keys()
    for key in on:
        assert np.array_equal(on[key][:, 0], off[key][:, 0])  # same frames keyed
        assert np.array_equal(on[key], again[key])  # same seed, same dance
    rotations = [k for k in on if k[0].endswith("rotation_quaternion")]
    assert max(np.abs(on[k][:, 1] - off[k][:, 1]).max() for k in rotations) > 0.05
