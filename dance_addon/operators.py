"""dance.load_music, dance.add_avatar, dance.detect_styles and dance.generate."""

import os
import traceback

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty

from ..core.errors import DanceError
from ..core.motion.generate import MAX_SEED
from ..core.music.decode import decode_audio
from . import avatar, compat, markers, pipeline
from .progress import ModalJob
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
    bl_description = "Add the built-in 1.75 m 'Dancer': an armature with a smooth mannequin body, at the origin facing -Y"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        _object_mode(context)
        rig = avatar.build_avatar(context)
        self.report({"INFO"}, f"Added {rig.name}")
        return {"FINISHED"}


class DANCE_OT_detect_styles(bpy.types.Operator):
    bl_idname = "dance.detect_styles"
    bl_label = "Detect Styles"
    bl_description = ("Classify the music's style over time and write one timeline marker per segment, "
                      "named after its style; rename or move the markers to change the styles Generate uses "
                      "(markers you made or edited are never touched)")
    bl_options = {"REGISTER", "UNDO"}

    strip: StringProperty(name="Music Strip", default="",
                          description="Sound strip to classify; empty uses the Dance panel's strip, else the first")

    def execute(self, context):
        settings = context.scene.dance
        prefs = preferences(context)
        classifier_path = prefs.classifier_weights if prefs else ""
        try:
            strip = pipeline.find_music(compat.sequencer_scene(context), self.strip or settings.music_strip)
            samples, rate = decode_audio(pipeline.sound_path(strip), pipeline.ANALYSIS_RATE, backend="aud")
            segments, names = markers.detect(samples, rate, bpy.path.abspath(classifier_path) if classifier_path else "")
        except DanceError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        fps = pipeline.scene_fps(context.scene)
        written = markers.write_markers(context.scene, segments, strip.frame_start, fps, names)
        found = ", ".join(f"{s.style} from {s.start:.1f} s ({s.confidence:.0%})" for s in segments)
        self.report({"INFO"}, f"{len(segments)} style segment(s): {found}; {written} marker(s) written")
        return {"FINISHED"}


class DANCE_OT_generate(bpy.types.Operator):
    bl_idname = "dance.generate"
    bl_label = "Generate Dance"
    bl_description = ("Generate a dance for the music strip and key it on the target armature as a new "
                      "action; the previous take moves to a muted NLA track. Auto style follows the style "
                      "markers, detecting them first when there are none")
    bl_options = {"REGISTER", "UNDO"}

    # no hard minimum: Blender would silently turn -1 into 0; execute() refuses it instead
    seed: IntProperty(name="Seed", default=0, soft_min=0, soft_max=MAX_SEED,
                      description="Random seed, 0 or more: the same seed and song always give the same dance")
    style: StringProperty(name="Style", default="AUTO",
                          description="'AUTO' follows the music, or one of the model's style names")
    strip: StringProperty(name="Music Strip", default="",
                          description="Sound strip to dance to; empty uses the first sound strip")
    target: EnumProperty(
        name="Target", default="ACTIVE",
        items=[("ACTIVE", "Active Armature", "Animate the selected armature"),
               ("AVATAR", "Built-in Avatar", "Animate the built-in 'Dancer', creating it if needed")],
        description="Which armature the dance is keyed on")
    beat_sync: BoolProperty(name="Sync to Beat", default=True,
                            description="Time-warp the dance so its accents land on the music's beats")

    _timer = None
    _runner = None

    def _request(self, context):
        prefs = preferences(context)
        return pipeline.Request(
            seed=self.seed, style=self.style, strip=self.strip, target=self.target, beat_sync=self.beat_sync,
            generator_path=prefs.generator_weights if prefs else "",
            classifier_path=prefs.classifier_weights if prefs else "",
            bone_map_folder=prefs.bone_map_folder if prefs else "")

    def _done(self, result):
        detected = f", {result.markers_written} style markers written" if result.markers_written else ""
        self.report({"INFO"}, f"Keyed '{result.action.name}' on {result.armature.name} "
                              f"({result.frames} frames, {result.bone_map}{detected})")

    def execute(self, context):
        _object_mode(context)
        try:
            result = pipeline.run_job(context, self._request(context))
        except DanceError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self._done(result)
        return {"FINISHED"}

    # In the UI the same Job runs one stage per timer tick (progress.ModalJob): Blender
    # keeps drawing, the status bar shows progress, Esc cancels. Headless (no window,
    # timers never fire) invoke() is execute().
    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        _object_mode(context)
        self._runner = ModalJob(pipeline.Job(self._request(context)), context.window_manager, context.workspace)
        self._runner.begin()
        self._timer = context.window_manager.event_timer_add(0.02, window=context.window)
        context.window_manager.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC" and event.value == "PRESS":
            self._stop(context, cancel=True)
            self.report({"WARNING"}, "Dance generation cancelled: nothing was changed")
            return {"CANCELLED"}
        if event.type != "TIMER":
            # looking around is fine; editing the scene under a running job is not
            return {"PASS_THROUGH"} if event.type in _NAVIGATION else {"RUNNING_MODAL"}
        try:
            finished = self._runner.tick(context)
        except DanceError as exc:
            self._stop(context)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        except Exception as exc:  # a bug: still leave Blender clean, then show it
            self._stop(context)
            traceback.print_exc()
            self.report({"ERROR"}, f"Generate failed: {type(exc).__name__}: {exc}")
            return {"CANCELLED"}
        if not finished:
            return {"RUNNING_MODAL"}
        self._stop(context)
        self._done(self._runner.job.result)
        return {"FINISHED"}  # the one undo step of the whole job

    def cancel(self, context):  # Blender ends the modal (new file loaded, window closed)
        self._stop(context, cancel=True)

    def _stop(self, context, cancel=False):
        if self._timer is not None:
            context.window_manager.event_timer_remove(self._timer)
            self._timer = None
        if self._runner is None:
            return
        if cancel:
            self._runner.cancel()
        else:
            self._runner.end()


# events passed on to Blender while Generate runs in the UI: view navigation only
_NAVIGATION = {"MOUSEMOVE", "INBETWEEN_MOUSEMOVE", "MIDDLEMOUSE", "WHEELUPMOUSE", "WHEELDOWNMOUSE",
               "WHEELINMOUSE", "WHEELOUTMOUSE", "TRACKPADPAN", "TRACKPADZOOM", "MOUSEROTATE",
               "NDOF_MOTION", "WINDOW_DEACTIVATE"}


def _object_mode(context):
    if context.mode != "OBJECT":
        bpy.ops.object.mode_set(mode="OBJECT")


CLASSES = (DANCE_OT_load_music, DANCE_OT_add_avatar, DANCE_OT_detect_styles, DANCE_OT_generate)


register, unregister = bpy.utils.register_classes_factory(CLASSES)
