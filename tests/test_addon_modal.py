"""The UI path of Generate, without a window: progress.ModalJob runs the same
pipeline.Job stages the operator's modal() runs one per timer tick. It must make the
same dance as execute(), show every stage, and leave nothing behind when cancelled
(Esc) after any stage."""

import os
import sys

import numpy as np
import pytest

from tests import addon_env


@pytest.fixture(scope="module")
def env():
    bpy, state = addon_env.blender()
    song = addon_env.write_song(os.path.join(state["root"], "modal.wav"), seconds=3.0, seed=4)
    pipeline = sys.modules[addon_env.ADDON + ".dance_addon.pipeline"]
    progress = sys.modules[addon_env.ADDON + ".dance_addon.progress"]
    compat = sys.modules[addon_env.ADDON + ".dance_addon.compat"]
    return bpy, state, song, pipeline, progress, compat


def _scene(env):
    bpy, state, song, *_ = env
    addon_env.fresh_scene(bpy)
    assert bpy.ops.dance.load_music(filepath=song) == {"FINISHED"}


def _keys(compat, obj):
    out = {}
    for fc in compat.action_fcurves(obj.animation_data.action, obj):
        co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        out[(fc.data_path, fc.array_index)] = co
    return out


class _Status:
    """Records the status-bar texts (a workspace of the file, if Blender has one)."""

    def __init__(self, workspace):
        self.texts, self._ws = [], workspace

    def status_text_set(self, text):
        self.texts.append(text)
        if self._ws is not None:
            self._ws.status_text_set(text)


def test_stage_by_stage_makes_the_same_dance_as_execute(env):
    bpy, state, song, pipeline, progress, compat = env
    _scene(env)
    assert bpy.ops.dance.generate(seed=5, style="pop", target="AVATAR") == {"FINISHED"}
    reference = _keys(compat, bpy.data.objects["Dancer"])

    _scene(env)
    request = pipeline.Request(seed=5, style="pop", target="AVATAR", generator_path=state["weights"])
    status = _Status(bpy.data.workspaces[0] if len(bpy.data.workspaces) else None)
    runner = progress.ModalJob(pipeline.Job(request), bpy.context.window_manager, status)
    runner.begin()
    ticks = 0
    while not runner.tick(bpy.context):
        ticks += 1
    assert ticks == len(pipeline.STAGES) - 1
    assert list(runner.job.result.timings) == list(pipeline.STAGE_NAMES)
    shown = [t for t in status.texts if t]
    assert [t.split(": ")[1].split(" (")[0] for t in shown] == list(pipeline.STAGE_NAMES)
    assert "Esc" in shown[0] and shown[-1].endswith(f"({len(pipeline.STAGES)}/{len(pipeline.STAGES)}) - Esc to cancel")
    assert status.texts[-1] is None  # the status bar is given back
    keys = _keys(compat, bpy.data.objects["Dancer"])
    assert keys.keys() == reference.keys() and all(np.array_equal(keys[k], reference[k]) for k in keys)


def test_cancel_after_any_stage_leaves_the_file_unchanged(env):
    bpy, state, song, pipeline, progress, compat = env
    for stop in range(len(pipeline.STAGES)):
        _scene(env)
        before = {kind: set(getattr(bpy.data, kind).keys()) for kind in ("objects", "armatures", "meshes", "actions")}
        request = pipeline.Request(seed=1, style="ballet", target="AVATAR", generator_path=state["weights"])
        runner = progress.ModalJob(pipeline.Job(request), bpy.context.window_manager, None)
        runner.begin()
        for _ in range(stop):
            assert not runner.tick(bpy.context)
        if stop:
            assert "Dancer" in bpy.data.objects  # the avatar exists while the job runs
        runner.cancel()
        after = {kind: set(getattr(bpy.data, kind).keys()) for kind in before}
        assert after == before, (pipeline.STAGE_NAMES[stop], after, before)


def test_a_stage_that_fails_cancels_the_job(env):
    bpy, state, song, pipeline, progress, compat = env
    _scene(env)
    request = pipeline.Request(seed=1, style="ballet", target="AVATAR",
                               generator_path=os.path.join(state["root"], "gone.npz"))
    status = _Status(None)
    runner = progress.ModalJob(pipeline.Job(request), bpy.context.window_manager, status)
    runner.begin()
    runner.tick(bpy.context)  # prepare
    runner.tick(bpy.context)  # decode
    assert "Dancer" in bpy.data.objects
    with pytest.raises(Exception, match="no generator weights"):
        runner.tick(bpy.context)  # load
    assert "Dancer" not in bpy.data.objects and "Dancer" not in bpy.data.armatures
    assert status.texts[-1] is None
