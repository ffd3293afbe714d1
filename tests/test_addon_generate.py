"""The extension in the real bpy module: load music, add the avatar, generate, and the
errors a user can run into."""

import os

import numpy as np
import pytest

from tests import addon_env


@pytest.fixture(scope="session")
def env():
    bpy, state = addon_env.blender()
    song = addon_env.write_song(os.path.join(state["root"], "groove.wav"), seconds=6.0)
    return bpy, state, song


def _setup(env, style="salsa", seed=3):
    bpy, state, song = env
    scene = addon_env.fresh_scene(bpy)
    assert bpy.ops.dance.load_music(filepath=song) == {"FINISHED"}
    assert bpy.ops.dance.add_avatar() == {"FINISHED"}
    return bpy, scene, bpy.data.objects["Dancer"]


def _keys(bpy, obj):
    compat = __import__(addon_env.ADDON + ".dance_addon.compat", fromlist=["x"])
    out = {}
    for fc in compat.action_fcurves(obj.animation_data.action, obj):
        co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        out[(fc.data_path, fc.array_index)] = co.reshape(-1, 2)
    return out


def _foot_low(bpy, scene, obj, frames):
    low = []
    for f in frames:
        scene.frame_set(f)
        mw = obj.matrix_world
        low.append(min(min((mw @ obj.pose.bones[b].head).z, (mw @ obj.pose.bones[b].tail).z)
                       for b in ("Foot.L", "Toe.L", "Foot.R", "Toe.R")))
    return np.array(low)


def test_load_music_adds_strip_sets_range_and_sync(env):
    bpy, state, song = env
    scene = addon_env.fresh_scene(bpy, fps=30)
    assert bpy.ops.dance.load_music(filepath=song) == {"FINISHED"}
    assert bpy.ops.dance.load_music(filepath=song) == {"FINISHED"}  # never removes strips
    strips = [s for s in scene.sequence_editor.strips_all if s.type == "SOUND"]
    assert len(strips) == 2
    assert (scene.frame_start, scene.frame_end) == (1, 180)  # 6 s at 30 fps
    assert scene.sync_mode == "AUDIO_SYNC"


def test_unreadable_music_is_refused_and_nothing_changes(env):
    bpy, state, song = env
    scene = addon_env.fresh_scene(bpy)
    bad = os.path.join(state["root"], "not_music.wav")
    with open(bad, "wb") as f:
        f.write(b"RIFF\x00\x00garbage" * 50)
    frame_end = scene.frame_end
    with pytest.raises(RuntimeError, match="not_music.wav"):
        bpy.ops.dance.load_music(filepath=bad)
    assert scene.sequence_editor is None or len(scene.sequence_editor.strips_all) == 0
    assert scene.frame_end == frame_end


def test_avatar_is_a_175m_humanoid_facing_minus_y(env):
    bpy, scene, rig = _setup(env)
    bones = rig.data.bones
    assert {"Hips", "Head", "UpperArm.L", "Shin.R", "Foot.L"} <= set(bones.keys())
    top = max(b.tail_local.z for b in bones)
    assert 1.7 < top < 1.8
    assert bones["UpperArm.L"].head_local.x > 0  # its left is +X: it faces -Y
    assert bones["Toe.L"].tail_local.y < bones["Foot.L"].head_local.y  # toes point to -Y
    body = bpy.data.objects["Dancer Body"]
    assert body.parent == rig and body.modifiers["Armature"].object == rig
    assert len(body.vertex_groups) == len(bones)


def test_generate_keys_a_moving_grounded_dance(env):
    bpy, scene, rig = _setup(env)
    assert bpy.ops.dance.generate(seed=3, style="salsa") == {"FINISHED"}
    action = rig.animation_data.action
    assert action.name == "groove seed 3"
    assert tuple(action.frame_range) == (scene.frame_start, scene.frame_end)
    keys = _keys(bpy, rig)
    assert len(keys) >= 4 * 21 + 3
    for (path, index), co in keys.items():
        assert len(co) == scene.frame_end - scene.frame_start + 1, path
        assert np.isfinite(co).all(), path
    moved = []
    for name in ("ForeArm.L", "Shin.R", "Head", "Hips"):
        mats = []
        for f in (1, 40, 80):
            scene.frame_set(f)
            mats.append(np.array(rig.pose.bones[name].matrix))
        moved.append(np.abs(mats[0] - mats[1]).max() > 1e-3 or np.abs(mats[1] - mats[2]).max() > 1e-3)
    assert all(moved)
    hips = []
    for f in range(1, scene.frame_end + 1, 10):
        scene.frame_set(f)
        hips.append(np.array(rig.pose.bones["Hips"].head))
    assert np.ptp(np.array(hips), axis=0).max() > 0.01  # root motion
    rest_low = min(min(b.head_local.z, b.tail_local.z) for b in rig.data.bones if b.name[:4] in ("Foot", "Toe."))
    low = _foot_low(bpy, scene, rig, range(1, scene.frame_end + 1, 3))
    # the lowest foot is on the floor, or (the lift's smoothed floor, a step) a few cm above it, never under it;
    # the seeded random test weights jitter far more than a trained generator, so this is their worst case
    above = low - rest_low
    assert above.min() > -0.01 and above.max() < 0.06 and np.abs(above).min() < 0.005


def test_same_seed_same_dance_and_old_action_kept(env):
    bpy, scene, rig = _setup(env)
    rig.animation_data_create()
    old = bpy.data.actions.new("My Take")
    rig.animation_data.action = old
    pb = rig.pose.bones["Head"]
    pb.rotation_mode = "QUATERNION"
    pb.rotation_quaternion = (0.9, 0.1, 0.0, 0.0)
    pb.keyframe_insert("rotation_quaternion", frame=5)
    before = _keys(bpy, rig)
    assert bpy.ops.dance.generate(seed=7, style="pop") == {"FINISHED"}
    first = rig.animation_data.action
    keys_a = _keys(bpy, rig)
    assert bpy.ops.dance.generate(seed=7, style="pop") == {"FINISHED"}
    second = rig.animation_data.action
    assert second != first and first.name in bpy.data.actions  # new action, old kept
    assert first.use_fake_user and old.use_fake_user
    keys_b = _keys(bpy, rig)
    assert keys_a.keys() == keys_b.keys()
    assert all(np.array_equal(keys_a[k], keys_b[k]) for k in keys_a)
    rig.animation_data.action = old
    after = _keys(bpy, rig)
    assert before.keys() == after.keys() and all(np.array_equal(before[k], after[k]) for k in before)
    assert bpy.ops.dance.generate(seed=8, style="pop") == {"FINISHED"}
    keys_c = _keys(bpy, rig)
    assert any(not np.array_equal(keys_a[k], keys_c[k]) for k in keys_a)


def test_forced_style_and_style_markers(env):
    bpy, scene, rig = _setup(env)
    assert bpy.ops.dance.generate(seed=1, style="salsa") == {"FINISHED"}
    plain = rig.animation_data.action
    assert plain["music_to_dance"]["styles"] == "salsa"
    scene.timeline_markers.new("Ballet", frame=73)  # from 3 s on (24 fps)
    scene.timeline_markers.new("camera cut", frame=100)  # not a style: ignored
    assert bpy.ops.dance.generate(seed=1, style="salsa") == {"FINISHED"}
    marked = rig.animation_data.action
    assert marked["music_to_dance"]["styles"] == "salsa,ballet"
    a, b = _keys_of(bpy, rig, plain), _keys_of(bpy, rig, marked)
    late = [np.abs(a[k][80:, 1] - b[k][80:, 1]).max() for k in a]
    assert max(late) > 1e-3  # the dance changes after the marker


def _keys_of(bpy, rig, action):
    rig.animation_data.action = action
    return _keys(bpy, rig)


def test_auto_style_without_classifier_says_what_to_do(env):
    bpy, scene, rig = _setup(env)
    try:
        import core.music.style_timeline  # noqa: F401
        has_classifier = os.path.isfile(os.path.join(addon_env.REPO, "assets", "weights", "classifier.npz"))
    except ImportError:
        has_classifier = False
    if has_classifier:
        assert bpy.ops.dance.generate(seed=0, style="AUTO") == {"FINISHED"}
    else:
        with pytest.raises(RuntimeError, match="(?i)classifier"):
            bpy.ops.dance.generate(seed=0, style="AUTO")
        assert rig.animation_data is None or rig.animation_data.action is None


def test_clear_errors(env):
    bpy, state, song = env
    scene = addon_env.fresh_scene(bpy)
    bpy.ops.dance.add_avatar()
    with pytest.raises(RuntimeError, match="no music"):
        bpy.ops.dance.generate(seed=0, style="salsa")
    bpy.ops.dance.load_music(filepath=song)
    with pytest.raises(RuntimeError, match="unknown style 'tango'"):
        bpy.ops.dance.generate(seed=0, style="tango")
    with pytest.raises(RuntimeError, match="seed -1 is out of range"):
        bpy.ops.dance.generate(seed=-1, style="salsa")  # refused, not silently seed 0
    addon_env.fresh_scene(bpy, weights=os.path.join(state["root"], "missing.npz"))
    bpy.ops.dance.load_music(filepath=song)
    with pytest.raises(RuntimeError, match="no generator weights at .*missing.npz"):
        bpy.ops.dance.generate(seed=0, style="salsa", target="AVATAR")
    assert "Dancer" not in bpy.data.objects  # a failed Generate leaves no half-made avatar
    with pytest.raises(RuntimeError, match="no armature selected"):
        bpy.ops.dance.generate(seed=0, style="salsa")
