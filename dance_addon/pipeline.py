"""The Generate job, as a Python generator of named stages so the same code runs in
one go (execute) or one stage per timer tick (modal, with progress and Esc).

Nothing in the scene changes before the last stage, except that the built-in avatar
is created at the start when it is the target (and removed again if the job fails or
is cancelled)."""

import os
import time
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core import paths, retarget_math
from ..core.audio import decode_audio
from ..core.cmd_generate import style_segments
from ..core.errors import DanceError
from ..core.generate import generate_dance
from ..core.lifting import lift
from ..core.runtime import GeneratorRuntime
from ..core.timeline import markers_to_segments
from . import avatar, compat, keying
from .rig import describe_armature

ANALYSIS_RATE = 16000
STAGES = ("prepare", "decode", "load", "classify", "generate", "lift", "retarget", "key")

_runtime_cache = {}


@dataclass
class Request:
    seed: int = 0
    style: str = "AUTO"
    strip: str = ""  # sound strip name; empty: the first sound strip
    target: str = "ACTIVE"  # or "AVATAR"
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
    timings: dict = field(default_factory=dict)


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


def _style_markers(scene, frame_start, fps, style_names):
    by_lower = {s.lower(): s for s in style_names}
    return [((m.frame - frame_start) / fps, by_lower[m.name.strip().lower()])
            for m in scene.timeline_markers if m.name.strip().lower() in by_lower]


def dance_job(context, request, result):
    """Yields each stage's name before running it; fills `result`."""
    created = None
    try:
        t = time.perf_counter()
        yield "prepare"
        scene = context.scene
        strip = find_music(compat.sequencer_scene(context), request.strip)
        obj, made = _target(context, request)
        created = obj if made else None
        rig, result.bone_map = describe_armature(obj, request.bone_map_folder)
        rest = retarget_math.rig_rest_joints(rig)
        lengths = retarget_math.rig_lengths(rest)
        frame_m, origin = retarget_math.canonical_frame(rest)
        fps = scene_fps(scene)

        def lap(name):
            nonlocal t
            now = time.perf_counter()
            result.timings[name] = result.timings.get(name, 0.0) + now - t
            t = now

        lap("prepare")
        yield "decode"
        sound_path = bpy.path.abspath(strip.sound.filepath, library=strip.sound.library)
        samples, rate = decode_audio(sound_path, ANALYSIS_RATE, backend="aud")
        duration = len(samples) / float(rate)
        lap("decode")
        yield "load"
        runtime = load_runtime(request.generator_path)
        lap("load")
        yield "classify"
        style = request.style.strip()
        style = "auto" if style.lower() == "auto" else style
        segments, _ = style_segments(style, samples, rate, runtime, request.classifier_path or None)
        markers = _style_markers(scene, strip.frame_start, fps, runtime.style_names)
        segments = markers_to_segments(segments, markers, duration, runtime.style_names)
        result.segments = segments
        lap("classify")
        yield "generate"
        dance = generate_dance(runtime, duration, request.seed, segments, fps=fps)
        lap("generate")
        yield "lift"
        lifted = lift(dance.poses, lengths, fps)
        joints = origin + lifted.joints @ frame_m.T
        lap("lift")
        yield "retarget"
        pose = retarget_math.solve_pose(rig, joints, rest)
        pose = retarget_math.ground_pose(rig, pose, lifted.foot_height, frame_m[:, 2])
        if not np.isfinite(pose.rotations).all() or not np.isfinite(pose.hips_location).all():
            raise DanceError("retargeting produced invalid rotations: check the armature's rest pose")
        lap("retarget")
        yield "key"
        song = os.path.splitext(os.path.basename(sound_path))[0] or strip.name
        action = keying.write_action(obj, rig, pose, strip.frame_start, f"{song} seed {request.seed}")
        action["music_to_dance"] = {"seed": int(request.seed), "song": song, "bone_map": result.bone_map,
                                    "styles": ",".join(s.style for s in segments)}
        lap("key")
        result.action, result.armature, result.frames = action, obj, len(dance.poses)
        created = None
    finally:
        if created is not None:  # failed or cancelled: leave no half-made avatar behind
            _remove_avatar(created)


def _remove_avatar(obj):
    data = obj.data
    for child in list(obj.children):
        mesh = child.data if child.type == "MESH" else None
        bpy.data.objects.remove(child)
        if mesh is not None and mesh.users == 0:
            bpy.data.meshes.remove(mesh)
    bpy.data.objects.remove(obj)
    if data.users == 0:
        bpy.data.armatures.remove(data)


def run_job(context, request):
    result = Result()
    for _ in dance_job(context, request, result):
        pass
    return result
