"""Writing a solved pose sequence into a new action, fast: whole F-curves through
keyframe_points.add + foreach_set instead of one keyframe_insert per key."""

import bpy
import numpy as np

from . import compat


def _write_curve(fcurve, frames, values):
    points = fcurve.keyframe_points
    points.add(len(frames))
    co = np.empty(2 * len(frames), dtype=np.float32)
    co[0::2], co[1::2] = frames, values
    points.foreach_set("co", co)
    points.foreach_set("interpolation", np.full(len(frames), _LINEAR, dtype=np.int32))
    fcurve.update()


# Keys sit on every frame, so linear interpolation is exact there and cheap to evaluate.
_LINEAR = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value


def write_action(obj, rig, pose, frame_start, name):
    """A NEW action on `obj` with the pose keyed from `frame_start`, made the active
    action. The previous take (the object's previous action, if any) goes onto the NLA:
    its own muted track named after it (unless a strip of this object already holds it),
    and a fake user so it is never lost. If writing fails, the new action is removed and
    the previous one is assigned again."""
    anim = obj.animation_data_create()
    previous, previous_slot = anim.action, anim.action_slot
    had_fake_user = previous is not None and previous.use_fake_user
    if previous is not None:
        previous.use_fake_user = True
    action = bpy.data.actions.new(name)
    track = None
    try:
        anim.action = action
        _write_keys(action, obj, rig, pose, frame_start)
        if previous is not None and not _on_nla(anim, previous):
            track = push_take(anim, previous, previous_slot)
    except BaseException:
        if track is not None:
            anim.nla_tracks.remove(track)
        anim.action = previous
        if previous is not None:
            compat.assign_slot(anim, previous_slot)
            previous.use_fake_user = had_fake_user
        bpy.data.actions.remove(action)
        raise
    return action


def _on_nla(anim, action):
    return any(strip.action == action for track in anim.nla_tracks for strip in track.strips)


def push_take(anim, action, slot):
    """A new muted NLA track (on top) named after `action`, holding it as one strip at
    its first keyed frame, animating the slot the object used."""
    track = anim.nla_tracks.new()
    track.name = action.name
    strip = track.strips.new(action.name, int(round(action.frame_range[0])), action)
    compat.set_strip_slot(strip, slot)
    track.mute = True
    return track


def _write_keys(action, obj, rig, pose, frame_start):
    n = pose.rotations.shape[0]
    frames = frame_start + np.arange(n, dtype=np.float64)
    for i in pose.keyed:
        bone_name = rig.names[i]
        pose_bone = obj.pose.bones[bone_name]
        pose_bone.rotation_mode = "QUATERNION"
        path = f'pose.bones["{bpy.utils.escape_identifier(bone_name)}"]'
        for c in range(4):
            fcurve = compat.ensure_fcurve(action, obj, f"{path}.rotation_quaternion", c, bone_name)
            _write_curve(fcurve, frames, pose.rotations[:, i, c])
        if i == pose.hips:
            for c in range(3):
                fcurve = compat.ensure_fcurve(action, obj, f"{path}.location", c, bone_name)
                _write_curve(fcurve, frames, pose.hips_location[:, c])
