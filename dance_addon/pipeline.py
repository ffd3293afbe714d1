"""The Generate job as a fixed list of named stages (STAGES), run by the same `Job`
object in one go (`run_job`, used by execute() and scripts) or one stage per timer tick
(the modal UI path in progress.py). Both paths call exactly the same stage functions.

Nothing in the scene changes before the last stage, except that the built-in avatar is
created in "prepare" when it is the target; `Job.cancel()` (failure, Esc) removes it
again, so a job that does not finish leaves the file as it was."""

import os
import tempfile
import time
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core import paths
from ..core.errors import DanceError
from ..core.lift import retarget
from ..core.lift.lifting import lift
from ..core.motion.generate import check_seed, generate_dance
from ..core.motion.runtime import GeneratorRuntime
from ..core.music.beats import track as track_beats
from ..core.music.decode import decode_audio
from ..core.music.style_timeline import style_segments
from ..core.music.timeline import markers_to_segments, style_id
from . import avatar, compat, keying, markers, preview
from .rig import describe_armature

ANALYSIS_RATE = 16000

_runtime_cache = {}


@dataclass
class Request:
    seed: int = 0
    style: str = "AUTO"
    strip: str = ""  # sound strip name; empty: the first sound strip
    target: str = "ACTIVE"  # or "AVATAR"
    beat_sync: bool = True  # time-warp the dance onto the music's beats
    generator_path: str = ""
    classifier_path: str = ""
    bone_map_folder: str = ""


@dataclass
class Result:
    action: object = None
    armature: object = None
    bone_map: str = ""
    segments: list = field(default_factory=list)
    frames: int = 0
    markers_written: int = 0  # style markers Generate wrote (Auto style on a song with none)
    timings: dict = field(default_factory=dict)  # stage name -> seconds


def load_runtime(path):
    path = bpy.path.abspath(path) if path else paths.DEFAULT_GENERATOR
    if not os.path.isfile(path):
        raise DanceError(
            f"no generator weights at {path}: set 'Generator weights' in the Music to Dance "
            "preferences to a .npz file (python -m core export ...), or reinstall the extension")
    key = (path, os.path.getmtime(path))
    if key not in _runtime_cache:
        _runtime_cache.clear()
        _runtime_cache[key] = GeneratorRuntime.load(path)
    return _runtime_cache[key]


def find_music(scene, strip_name):
    strips = compat.sound_strips(scene)
    if strip_name:
        for strip in strips:
            if strip.name == strip_name:
                return strip
        raise DanceError(f"no sound strip named '{strip_name}' in the sequencer: pick one in the Dance panel")
    if not strips:
        raise DanceError("no music: load a song with Load Music in the Dance panel (or add a sound strip)")
    return min(strips, key=lambda s: (s.frame_start, s.channel))


def scene_fps(scene):
    return scene.render.fps / scene.render.fps_base


def _target(context, request):
    """(armature object, created_now)."""
    if request.target == "AVATAR":
        existing = bpy.data.objects.get(avatar.AVATAR_NAME)
        if existing is not None and existing.type == "ARMATURE":
            return existing, False
        return avatar.build_avatar(context), True
    obj = context.active_object
    if obj is None or obj.type != "ARMATURE":
        raise DanceError("no armature selected: select the armature to animate, or set Target to 'Built-in avatar'")
    return obj, False


def sound_path(strip):
    """Absolute path of a sound strip's file. A song packed into the .blend (a render-farm
    scene opened elsewhere) whose file is not here is read from a copy of the packed data
    in Blender's temporary folder."""
    sound = strip.sound
    path = bpy.path.abspath(sound.filepath, library=sound.library)
    if os.path.isfile(path) or sound.packed_file is None:
        return path
    folder = os.path.join(bpy.app.tempdir or tempfile.gettempdir(), "music_to_dance_packed")
    os.makedirs(folder, exist_ok=True)
    copy = os.path.join(folder, os.path.basename(path) or f"{sound.name}.audio")  # same name: same song name
    with open(copy, "wb") as out:
        out.write(sound.packed_file.data)
    return copy


def _still_there(obj):
    """The armature, unless it was deleted while the job ran (the UI path lets Blender
    run between stages)."""
    try:
        obj.name
    except ReferenceError:
        raise DanceError("the target armature was deleted while the dance was being made: run Generate again") from None
    return obj


# ---------------------------------------------------------------- stages
# Each stage reads what earlier stages left on the job and gets the context of its own
# call: a context must not be kept from one operator callback to the next.

def _prepare(job, context):
    request = job.request
    check_seed(request.seed)  # before anything is made: the built-in avatar too
    strip = find_music(compat.sequencer_scene(context), request.strip)
    job.sound_path = sound_path(strip)
    job.frame_start = strip.frame_start
    job.song = os.path.splitext(os.path.basename(job.sound_path))[0] or strip.name
    job.fps = scene_fps(context.scene)
    obj, made = _target(context, request)
    if made:
        job.created = obj
    job.armature = obj
    if obj.animation_data is not None and obj.animation_data.use_tweak_mode:
        raise DanceError(f"'{obj.name}' is in NLA tweak mode: leave it (Tab in the NLA editor), then Generate again")
    job.rig, job.result.bone_map = describe_armature(obj, request.bone_map_folder)
    job.rest = retarget.rig_rest_joints(job.rig)
    job.lengths = retarget.rig_lengths(job.rest)
    job.frame_m, job.origin = retarget.canonical_frame(job.rest)


def _decode(job, context):
    job.samples, job.rate = decode_audio(job.sound_path, ANALYSIS_RATE, backend="aud")
    job.duration = len(job.samples) / float(job.rate)


def _load(job, context):
    job.runtime = load_runtime(job.request.generator_path)


def _classify(job, context):
    """Style markers decide from their frame on (the artist's and Detect Styles' alike).
    Auto with no style marker in the song classifies the music; the key stage then writes
    the detected segments as markers (nothing in the scene changes before it)."""
    style = job.request.style.strip()
    style = "auto" if style.lower() == "auto" else style
    names = job.runtime.style_names
    marks = [(t, s) for t, s in markers.style_markers(context.scene, job.frame_start, job.fps, names)
             if 0.0 <= t < job.duration]
    job.detected = None
    if style == "auto" and not marks:
        segments, _ = markers.detect(job.samples, job.rate, _abspath(job.request.classifier_path))
        for seg in segments:
            style_id(names, seg.style)  # a classifier style this generator cannot dance: a clear error
        job.detected = segments
    elif style == "auto" and min(t for t, _ in marks) <= 0.0:
        segments = []  # the markers cover the whole song: no need to classify
    else:
        classifier = _abspath(job.request.classifier_path) or None
        segments, _ = style_segments(style, job.samples, job.rate, job.runtime, classifier)
    job.result.segments = markers_to_segments(segments, marks, job.duration, names)


def _abspath(path):
    return bpy.path.abspath(path) if path else ""


def _generate(job, context):
    beats = track_beats(job.samples, job.rate) if job.request.beat_sync else None
    job.dance = generate_dance(job.runtime, job.duration, job.request.seed, job.result.segments, fps=job.fps,
                               beats=beats, beat_sync=job.request.beat_sync)


def _lift(job, context):
    job.lifted = lift(job.dance.poses, job.lengths, job.fps)
    job.joints = job.origin + job.lifted.joints @ job.frame_m.T


def _retarget(job, context):
    pose = retarget.solve_pose(job.rig, job.joints, job.rest)
    pose = retarget.ground_pose(job.rig, pose, job.lifted.foot_height, job.frame_m[:, 2])
    if not np.isfinite(pose.rotations).all() or not np.isfinite(pose.hips_location).all():
        raise DanceError("retargeting produced invalid rotations: check the armature's rest pose")
    job.pose = pose


def _key(job, context):
    obj = _still_there(job.armature)
    result, request = job.result, job.request
    action = keying.write_action(obj, job.rig, job.pose, job.frame_start, f"{job.song} seed {request.seed}")
    action["music_to_dance"] = {"seed": int(request.seed), "song": job.song, "bone_map": result.bone_map,
                                "styles": ",".join(s.style for s in result.segments)}
    result.action, result.armature, result.frames = action, obj, len(job.dance.poses)
    if job.detected is not None:
        result.markers_written = markers.write_markers(context.scene, job.detected, job.frame_start, job.fps,
                                                       job.runtime.style_names)
    step = max(1, len(job.pose.rotations) // 200)  # enough frames to bound the dance
    posed = retarget.forward_kinematics(job.rig, job.pose.rotations[::step], job.pose.hips_location[::step],
                                        job.pose.hips)
    preview.show_dance(context, obj, posed[..., :3, 3])


STAGES = (("prepare", _prepare), ("decode", _decode), ("load", _load), ("classify", _classify),
          ("generate", _generate), ("lift", _lift), ("retarget", _retarget), ("key", _key))
STAGE_NAMES = tuple(name for name, _ in STAGES)


class Job:
    """One Generate run: `run_next(context)` runs the next stage; `cancel()` undoes
    what an unfinished job changed."""

    def __init__(self, request):
        self.request = request
        self.result = Result()
        self.step = 0  # stages done
        self.created = None  # the avatar this job made, until the job finishes

    @property
    def done(self):
        return self.step == len(STAGES)

    @property
    def stage(self):
        """Name of the stage that runs next."""
        return STAGES[self.step][0] if not self.done else "done"

    def run_next(self, context):
        name, run = STAGES[self.step]
        start = time.perf_counter()
        try:
            run(self, context)
        except BaseException:
            self.cancel()
            raise
        self.result.timings[name] = time.perf_counter() - start
        self.step += 1
        if self.done:
            self.created = None  # it is part of the result now

    def cancel(self):
        if self.created is not None and not self.done:
            _remove_avatar(self.created)
        self.created = None


def _remove_avatar(obj):
    try:
        data = obj.data
        children = list(obj.children)
    except ReferenceError:  # already gone
        return
    for child in children:
        mesh = child.data if child.type == "MESH" else None
        materials = [m for m in mesh.materials if m is not None] if mesh is not None else []
        bpy.data.objects.remove(child)
        if mesh is not None and mesh.users == 0:
            bpy.data.meshes.remove(mesh)
        for material in materials:
            if material.users == 0:
                bpy.data.materials.remove(material)
    bpy.data.objects.remove(obj)
    if data.users == 0:
        bpy.data.armatures.remove(data)


def run_job(context, request):
    """The whole job at once (execute(), scripts, headless)."""
    job = Job(request)
    while not job.done:
        job.run_next(context)
    return job.result
