"""dance.load_music, dance.add_avatar and dance.generate."""

import os

import bpy
from bpy.props import EnumProperty, IntProperty, StringProperty

from ..core.audio import decode_audio
from ..core.errors import DanceError
from . import avatar, compat, pipeline
from .properties import preferences


class DANCE_OT_load_music(bpy.types.Operator):
    bl_idname = "dance.load_music"
    bl_label = "Load Music"
    bl_description = "Add a song as a sound strip, fit the scene's frame range to it and turn on audio sync"
    bl_options = {"REGISTER", "UNDO"}

    filepath: StringProperty(name="File", subtype="FILE_PATH",
                             description="Song to load: wav, flac, ogg or mp3")
    filter_glob: StringProperty(default="*.wav;*.flac;*.ogg;*.mp3;*.aif;*.aiff", options={"HIDDEN"})

    def invoke(self, context, event):
        settings = context.scene.dance
        if not self.filepath and settings.music_file:
            self.filepath = settings.music_file
        if self.filepath:
            return self.execute(context)
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        scene = compat.sequencer_scene(context)
        path = bpy.path.abspath(self.filepath)
        try:
            if not self.filepath:
                raise DanceError("no music file given: choose a wav, flac, ogg or mp3 file")
            samples, rate = decode_audio(path, pipeline.ANALYSIS_RATE, backend="aud")  # readable? how long?
        except DanceError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        fps = pipeline.scene_fps(scene)
        channel = 1 + max((s.channel for s in compat.sound_strips(scene)), default=0)
        strip = compat.new_sound_strip(scene, os.path.basename(path), path, channel, scene.frame_start)
        scene.frame_end = scene.frame_start + max(1, int(round(len(samples) / rate * fps))) - 1
        scene.sync_mode = "AUDIO_SYNC"
        context.scene.dance.music_strip = strip.name
        context.scene.dance.music_file = self.filepath
        self.report({"INFO"}, f"Loaded {strip.name}: {len(samples) / rate:.1f} s, frames {scene.frame_start}-{scene.frame_end}")
        return {"FINISHED"}


class DANCE_OT_add_avatar(bpy.types.Operator):
    bl_idname = "dance.add_avatar"
    bl_label = "Add Avatar"
    bl_description = "Add the built-in 1.75 m 'Dancer': an armature with a simple skinned body, at the origin facing -Y"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        if context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        rig = avatar.build_avatar(context)
        self.report({"INFO"}, f"Added {rig.name}")
        return {"FINISHED"}


class DANCE_OT_generate(bpy.types.Operator):
    bl_idname = "dance.generate"
    bl_label = "Generate Dance"
    bl_description = ("Generate a dance for the music strip and key it on the target armature "
                      "as a new action (existing actions are kept)")
    bl_options = {"REGISTER", "UNDO"}

    seed: IntProperty(name="Seed", default=0, min=0,
                      description="Random seed: the same seed and song always give the same dance")
    style: StringProperty(name="Style", default="AUTO",
                          description="'AUTO' follows the music, or one of the model's style names")
    strip: StringProperty(name="Music Strip", default="",
                          description="Sound strip to dance to; empty uses the first sound strip")
    target: EnumProperty(
        name="Target", default="ACTIVE",
        items=[("ACTIVE", "Active Armature", "Animate the selected armature"),
               ("AVATAR", "Built-in Avatar", "Animate the built-in 'Dancer', creating it if needed")],
        description="Which armature the dance is keyed on")

    _timer = None
    _job = None

    def _request(self, context):
        prefs = preferences(context)
        return pipeline.Request(
            seed=self.seed, style=self.style, strip=self.strip, target=self.target,
            generator_path=prefs.generator_weights if prefs else "",
            classifier_path=prefs.classifier_weights if prefs else "",
            bone_map_folder=prefs.bone_map_folder if prefs else "")

    def _done(self, result):
        self.report({"INFO"}, f"Keyed '{result.action.name}' on {result.armature.name} "
                              f"({result.frames} frames, {result.bone_map})")

    def execute(self, context):
        if context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        try:
            result = pipeline.run_job(context, self._request(context))
        except DanceError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._done(result)
        return {"FINISHED"}

    # In the UI the job runs one stage per timer tick: Blender keeps drawing, the status
    # bar shows progress, Esc cancels. Headless, invoke() is execute().
    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        if context.mode != "OBJECT":
            bpy.ops.object.mode_set(mode="OBJECT")
        self._result = pipeline.Result()
        self._job = pipeline.dance_job(context, self._request(context), self._result)
        self._step = 0
        wm = context.window_manager
        wm.progress_begin(0, len(pipeline.STAGES))
        self._timer = wm.event_timer_add(0.05, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _finish(self, context):
        wm = context.window_manager
        wm.event_timer_remove(self._timer)
        wm.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            self._job.close()  # runs the job's cleanup; nothing was keyed
            self._finish(context)
            self.report({"WARNING"}, "Dance generation cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            stage = next(self._job)
        except StopIteration:
            self._finish(context)
            self._done(self._result)
            return {"FINISHED"}
        except DanceError as exc:
            self._finish(context)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._step += 1
        context.window_manager.progress_update(self._step)
        context.workspace.status_text_set(f"Music to Dance: {stage} ({self._step}/{len(pipeline.STAGES)}), Esc to cancel")
        return {"RUNNING_MODAL"}


CLASSES = (DANCE_OT_load_music, DANCE_OT_add_avatar, DANCE_OT_generate)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
