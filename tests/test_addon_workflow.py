"""The artist's workflow in the real bpy module: style markers Detect Styles writes and the
artist edits, Generate following them, takes on the NLA, undo, and the preview after
Generate. The demo song is ballet, then salsa from 12 s."""

import math
import os
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from tests import addon_env

SONG = os.path.join(addon_env.REPO, "assets", "demo", "demo_song.ogg")
FPS = 24


@pytest.fixture(scope="module")
def env():
    bpy, state = addon_env.blender()
    markers = sys.modules[addon_env.ADDON + ".dance_addon.markers"]
    compat = sys.modules[addon_env.ADDON + ".dance_addon.compat"]
    return bpy, markers, compat


def _scene(bpy, chorus=True):
    scene = addon_env.fresh_scene(bpy, fps=FPS)
    assert bpy.ops.dance.load_music(filepath=SONG) == {"FINISHED"}
    if chorus:
        scene.timeline_markers.new("chorus", frame=100)  # the artist's own marker
    return scene


def _marks(scene):
    return sorted((m.name, m.frame) for m in scene.timeline_markers)


def _styles(rig):
    return rig.animation_data.action["music_to_dance"]["styles"].split(",")


def _window(bpy):
    return bpy.context.window_manager.windows[0]


class _Layout:
    """Stands in for UILayout: records the text of every label the panel draws."""

    def __init__(self, labels):
        self.labels = labels

    def _child(self, *args, **kwargs):
        return _Layout(self.labels)

    box = row = column = _child

    def label(self, text="", **kwargs):
        self.labels.append(text)

    def operator(self, *args, **kwargs):
        return SimpleNamespace()

    def prop(self, *args, **kwargs):
        pass

    prop_search = prop


def _panel_labels(bpy):
    panels = sys.modules[addon_env.ADDON + ".dance_addon.panels"]
    labels = []
    panels.DANCE_PT_main.draw(SimpleNamespace(layout=_Layout(labels)), bpy.context)
    return labels


def test_detect_styles_marks_ballet_then_salsa_and_replaces_only_its_own(env):
    bpy, markers, _ = env
    scene = _scene(bpy)
    scene.timeline_markers.new("Salsa", frame=500)  # an artist's style marker
    assert bpy.ops.dance.detect_styles() == {"FINISHED"}
    marks = _marks(scene)
    ballet = [f for n, f in marks if n == "ballet"]
    salsa = [f for n, f in marks if n == "salsa"]
    assert ballet == [1]  # the song starts at frame 1
    assert len(salsa) == 1 and abs(salsa[0] - (1 + 12 * FPS)) <= 2 * FPS  # the change at 12 s
    assert ("chorus", 100) in marks and ("Salsa", 500) in marks
    rows = markers.segment_rows(scene)
    assert [(style, state) for _, style, _, state in rows] == [("ballet", ""), ("salsa", "")]
    assert rows[0][0] == "0:00.0" and all(0.5 < conf <= 1.0 for _, _, conf, _ in rows)
    labels = _panel_labels(bpy)  # the Dance panel lists them: time, style, confidence
    assert labels[labels.index("0:00.0") + 1] == "ballet" and labels[labels.index("0:00.0") + 2].endswith("%")
    assert "salsa" in labels and "Edit or rename the markers to change styles" in labels
    assert bpy.ops.dance.detect_styles() == {"FINISHED"}  # again: its markers replaced, not doubled
    assert _marks(scene) == marks


def test_renamed_markers_make_generate_pop_and_stay_as_the_artist_left_them(env):
    bpy, markers, _ = env
    scene = _scene(bpy)
    assert bpy.ops.dance.detect_styles() == {"FINISHED"}
    bpy.ops.dance.add_avatar()
    assert bpy.ops.dance.generate(seed=2, style="AUTO", target="AVATAR") == {"FINISHED"}
    rig = bpy.data.objects["Dancer"]
    assert _styles(rig) == ["ballet", "salsa"]
    for m in scene.timeline_markers:
        if m.name == "ballet":
            m.name = "pop"
        elif m.name == "salsa":
            m.name, m.frame = "pop", m.frame - 5  # renamed and moved
    left = _marks(scene)
    assert [f for n, f in left if n == "pop"] and len(left) == 3
    assert bpy.ops.dance.generate(seed=2, style="AUTO", target="AVATAR") == {"FINISHED"}
    assert set(_styles(rig)) == {"pop"}
    assert _marks(scene) == left  # Generate neither renamed nor moved nor added markers
    assert [state for *_, state in markers.segment_rows(scene)] == ["edited", "edited"]
    # the renamed markers are the artist's now: Detect Styles leaves them, and writes
    # nothing on a frame where the artist already set a style
    assert bpy.ops.dance.detect_styles() == {"FINISHED"}
    after = _marks(scene)
    assert set(left) <= set(after)
    assert not [f for n, f in after if n == "ballet"]  # frame 1 is the artist's 'pop'


def test_auto_generate_detects_first_only_when_there_are_no_style_markers(env):
    bpy, _, _ = env
    scene = _scene(bpy)
    bpy.ops.dance.add_avatar()
    assert bpy.ops.dance.generate(seed=1, style="salsa", target="AVATAR") == {"FINISHED"}
    assert _marks(scene) == [("chorus", 100)]  # a forced style writes no markers
    assert bpy.ops.dance.generate(seed=1, style="AUTO", target="AVATAR") == {"FINISHED"}
    marks = _marks(scene)
    assert ("chorus", 100) in marks and ("ballet", 1) in marks and [f for n, f in marks if n == "salsa"]
    assert _styles(bpy.data.objects["Dancer"]) == ["ballet", "salsa"]
    assert bpy.ops.dance.generate(seed=4, style="AUTO", target="AVATAR") == {"FINISHED"}
    assert _marks(scene) == marks


def _pose(bpy, scene, rig, frame):
    scene.frame_set(frame)
    return np.array([np.array(b.matrix) for b in rig.pose.bones])


def test_takes_go_to_muted_nla_tracks_and_undo_restores_in_one_step(env):
    bpy, _, compat = env
    scene = _scene(bpy, chorus=False)
    bpy.ops.dance.add_avatar()
    rig = bpy.data.objects["Dancer"]
    assert bpy.ops.dance.generate(seed=1, style="ballet") == {"FINISHED"}
    first = rig.animation_data.action
    first_slot = rig.animation_data.action_slot
    first_pose = _pose(bpy, scene, rig, 40)
    assert len(rig.animation_data.nla_tracks) == 0
    with bpy.context.temp_override(window=_window(bpy)):
        bpy.ops.ed.undo_push(message="one take")
        assert bpy.ops.dance.generate("EXEC_DEFAULT", True, seed=2, style="salsa") == {"FINISHED"}
    anim = rig.animation_data
    assert anim.action != first and anim.action.name == "demo_song seed 2"
    (track,) = anim.nla_tracks
    (strip,) = track.strips
    assert track.name == first.name and track.mute
    assert strip.action == first and strip.action_slot == first_slot
    assert strip.frame_start == first.frame_range[0] == scene.frame_start
    second_pose = _pose(bpy, scene, rig, 40)
    assert np.abs(second_pose - first_pose).max() > 1e-3  # the new take plays, the muted one does not
    track.mute = False
    anim.action = None  # soloing the old take shows it again
    assert np.abs(_pose(bpy, scene, rig, 40) - first_pose).max() < 1e-4
    anim.action = bpy.data.actions["demo_song seed 2"]
    track.mute = True
    with bpy.context.temp_override(window=_window(bpy)):
        assert bpy.ops.ed.undo() == {"FINISHED"}
    rig = bpy.data.objects["Dancer"]  # undo rebuilt the data: fetch it again
    assert rig.animation_data.action.name == "demo_song seed 1"
    assert len(rig.animation_data.nla_tracks) == 0
    assert "demo_song seed 2" not in bpy.data.actions


def test_generate_turns_on_audio_sync_and_frames_the_dancer(env):
    bpy, _, _ = env
    scene = _scene(bpy, chorus=False)
    scene.sync_mode = "NONE"
    area = next(a for a in _window(bpy).screen.areas if a.type == "VIEW_3D")
    view = area.spaces.active.region_3d
    view.view_location, view.view_distance = (30.0, 30.0, 30.0), 100.0
    bpy.ops.dance.add_avatar()
    rig = bpy.data.objects["Dancer"]
    rig.location = (4.0, -2.0, 0.0)
    assert bpy.ops.dance.generate(seed=1, style="pop") == {"FINISHED"}
    assert scene.sync_mode == "AUDIO_SYNC"
    heads = []
    for f in range(scene.frame_start, scene.frame_end + 1, 24):
        scene.frame_set(f)
        heads += [rig.matrix_world @ b.head for b in rig.pose.bones]
    heads = np.array([tuple(h) for h in heads])
    # every joint at every sampled frame lies inside the view's narrower field of view
    region = next(r for r in area.regions if r.type == "WINDOW")
    aspect = region.width / max(1, region.height)
    half_angle = math.atan(0.5 * 72.0 / area.spaces.active.lens * min(aspect, 1.0 / aspect))
    off_centre = np.linalg.norm(heads - np.array(view.view_location), axis=1)
    assert off_centre.max() < view.view_distance * math.sin(half_angle)
    centre = 0.5 * (heads.min(axis=0) + heads.max(axis=0))
    assert np.linalg.norm(np.array(view.view_location) - centre) < 1.0  # on the dancer, not the old spot
    assert 1.0 < view.view_distance < 20.0


def test_a_packed_song_whose_file_is_gone_still_detects_and_generates(env, tmp_path):
    bpy, _, _ = env
    addon_env.fresh_scene(bpy, fps=FPS)
    song = tmp_path / "farm_song.ogg"
    song.write_bytes(open(SONG, "rb").read())
    assert bpy.ops.dance.load_music(filepath=str(song)) == {"FINISHED"}
    scene = bpy.context.scene
    next(s for s in scene.sequence_editor.strips_all if s.type == "SOUND").sound.pack()
    song.unlink()  # the .blend opened on another machine
    assert bpy.ops.dance.detect_styles() == {"FINISHED"}
    assert ("ballet", 1) in _marks(scene)
    assert bpy.ops.dance.generate(seed=1, style="AUTO", target="AVATAR") == {"FINISHED"}
    assert bpy.data.objects["Dancer"].animation_data.action.name == "farm_song seed 1"
