"""Every Blender 4.5 vs 5.0 API difference the add-on touches, in one place.

- Sequencer: `SequenceEditor.strips` / `strips_all` (4.4+) replace `sequences`
  (removed in 5.0); `context.sequencer_scene` (5.0) may be None.
- Actions are slotted (4.4+); `Action.fcurves` is gone in 5.0: F-curves live in the
  channelbag of the slot the object uses.
"""

import bpy

VERSION = bpy.app.version


def sequencer_scene(context):
    """The scene whose sequencer holds the music (5.0 can edit another scene's strips)."""
    return getattr(context, "sequencer_scene", None) or context.scene


def strips(editor):
    """Top-level strips of a sequence editor."""
    return editor.strips if hasattr(editor, "strips") else editor.sequences


def all_strips(editor):
    """Strips including those inside meta strips."""
    return editor.strips_all if hasattr(editor, "strips_all") else editor.sequences_all


def new_sound_strip(scene, name, filepath, channel, frame_start):
    editor = scene.sequence_editor or scene.sequence_editor_create()
    return strips(editor).new_sound(name, filepath, channel, frame_start)


def sound_strips(scene):
    editor = scene.sequence_editor
    if editor is None:
        return []
    return [s for s in all_strips(editor) if s.type == "SOUND"]


def ensure_fcurve(action, obj, data_path, index, group):
    """An F-curve of `action` for `obj`, in the slot the object uses."""
    if hasattr(action, "fcurve_ensure_for_datablock"):  # 4.4+
        return action.fcurve_ensure_for_datablock(obj, data_path, index=index, group_name=group)
    fcurve = action.fcurves.find(data_path, index=index)
    return fcurve or action.fcurves.new(data_path, index=index, action_group=group)


def action_fcurves(action, obj):
    """The F-curves of `action` that animate `obj`."""
    if not hasattr(action, "slots"):
        return list(action.fcurves)
    from bpy_extras import anim_utils

    anim = obj.animation_data
    slot = anim.action_slot if anim is not None and anim.action == action else None
    if slot is None and len(action.slots):
        slot = action.slots[0]
    if slot is None:
        return []
    bag = anim_utils.action_get_channelbag_for_slot(action, slot)
    return list(bag.fcurves) if bag is not None else []
