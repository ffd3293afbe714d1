"""Every Blender 4.5 vs 5.0 API difference the add-on touches, in one place
(blender_version_min is 4.5, so nothing older is handled).

- Sequencer: 4.5 has `SequenceEditor.strips` / `strips_all` and still the deprecated
  `sequences`; 5.0 removed `sequences`. `context.sequencer_scene` exists only in 5.0
  (and may be None there).
- Actions are slotted in both. `Action.fcurves` is a legacy accessor in 4.5 and gone in
  5.0: F-curves live in the channelbag of the slot the object uses.
  `Action.fcurve_ensure_for_datablock` takes `group_name` only in 5.0; in 4.5 the curve
  is put into the channelbag's group afterwards.
- NLA strips hold an action *and a slot* of it (`NlaStrip.action_slot`, both versions);
  `NlaStrips.new` picks a slot by itself, which for an action with several slots need not
  be the one the object used, so the add-on sets it explicitly.
"""

import bpy
from bpy_extras import anim_utils

VERSION = bpy.app.version
_ENSURE_TAKES_GROUP = "group_name" in bpy.types.Action.bl_rna.functions["fcurve_ensure_for_datablock"].parameters


def sequencer_scene(context):
    """The scene whose sequencer holds the music (5.0 can edit another scene's strips)."""
    return getattr(context, "sequencer_scene", None) or context.scene


def strips(editor):
    """Top-level strips of a sequence editor."""
    return editor.strips


def all_strips(editor):
    """Strips including those inside meta strips."""
    return editor.strips_all


STRIPS_PROPERTY = "strips"  # for UILayout.prop_search over a sequence editor


def new_sound_strip(scene, name, filepath, channel, frame_start):
    editor = scene.sequence_editor or scene.sequence_editor_create()
    return strips(editor).new_sound(name, filepath, channel, frame_start)


def sound_strips(scene):
    editor = scene.sequence_editor
    if editor is None:
        return []
    return [s for s in all_strips(editor) if s.type == "SOUND"]


def _channelbag(action, obj):
    anim = obj.animation_data
    slot = anim.action_slot if anim is not None and anim.action == action else None
    if slot is None and len(action.slots):
        slot = action.slots[0]
    return anim_utils.action_get_channelbag_for_slot(action, slot) if slot is not None else None


def ensure_fcurve(action, obj, data_path, index, group):
    """An F-curve of `action` for `obj`, in the slot the object uses, in channel group
    `group` (the bone's name, so the Dope Sheet groups channels per bone)."""
    if _ENSURE_TAKES_GROUP:  # 5.0
        return action.fcurve_ensure_for_datablock(obj, data_path, index=index, group_name=group)
    fcurve = action.fcurve_ensure_for_datablock(obj, data_path, index=index)  # 4.5
    if fcurve.group is None or fcurve.group.name != group:
        bag = _channelbag(action, obj)
        fcurve.group = bag.groups.get(group) or bag.groups.new(group)
    return fcurve


def action_fcurves(action, obj):
    """The F-curves of `action` that animate `obj`."""
    bag = _channelbag(action, obj)
    return list(bag.fcurves) if bag is not None else []


def set_strip_slot(strip, slot):
    """Make an NLA strip animate `slot` of its action (the slot the object used)."""
    if slot is not None and strip.action_slot != slot:
        strip.action_slot = slot


def assign_slot(anim, slot):
    """Give animation data back the slot it used with its (re-assigned) action."""
    if slot is not None and anim.action is not None and anim.action_slot != slot:
        anim.action_slot = slot
