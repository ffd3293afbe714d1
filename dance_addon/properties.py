"""Scene settings of the Dance panel and the add-on preferences."""

import bpy
from bpy.props import BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty, StringProperty

from ..core.motion.generate import MAX_SEED
from . import ADDON_ID

_style_items = []  # Blender needs the strings of dynamic enum items kept alive


def preferences(context):
    addon = context.preferences.addons.get(ADDON_ID)
    return addon.preferences if addon is not None else None


def _styles(self, context):
    from .pipeline import load_runtime

    items = [("AUTO", "Auto", "Classify the music's style over time and follow it")]
    prefs = preferences(context)
    try:
        runtime = load_runtime(prefs.generator_weights if prefs else "")
        items += [(s, s.title(), f"Dance {s} for the whole song") for s in runtime.style_names]
    except Exception:  # no usable weights yet: Generate reports the problem clearly
        pass
    _style_items[:] = items
    return _style_items


class DanceSegment(bpy.types.PropertyGroup):
    """One detected style segment and the marker written for it (see markers.py)."""

    frame: IntProperty(name="Frame", description="Frame of the segment's marker, as written")
    style: StringProperty(name="Style", description="Detected style: the marker's name, as written")
    start: FloatProperty(name="Start", unit="TIME_ABSOLUTE", description="Segment start, seconds into the song")
    end: FloatProperty(name="End", unit="TIME_ABSOLUTE", description="Segment end, seconds into the song")
    confidence: FloatProperty(name="Confidence", min=0.0, max=1.0, subtype="FACTOR",
                              description="The classifier's mean probability of the style over the segment")


class DanceSettings(bpy.types.PropertyGroup):
    music_file: StringProperty(
        name="Music File", subtype="FILE_PATH",
        description="Song to dance to (wav, flac, ogg or mp3); Load Music adds it as a sound strip")
    music_strip: StringProperty(
        name="Music Strip",
        description="Sound strip in the sequencer to dance to; empty uses the first sound strip")
    style: EnumProperty(
        name="Style", items=_styles,
        description="Dance style: Auto follows the music; timeline markers named after a style force it from their frame on")
    seed: IntProperty(
        name="Seed", default=0, min=0, max=MAX_SEED,
        description="Random seed, 0 or more: the same seed and song always give the same dance")
    target: EnumProperty(
        name="Target",
        items=[("ACTIVE", "Active Armature", "Animate the selected armature (built-in avatar, metarig/Rigify or Mixamo bone names)"),
               ("AVATAR", "Built-in Avatar", "Animate the built-in 'Dancer', creating it if needed")],
        description="Which armature the dance is keyed on")
    beat_sync: BoolProperty(
        name="Sync to Beat", default=True,
        description="Time-warp the dance (0.8-1.25x, smoothly) so its accents land on the music's beats")
    segments: CollectionProperty(
        type=DanceSegment, name="Detected Styles",
        description="The style segments Detect Styles found and the markers it wrote for them")


class DancePreferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_ID

    generator_weights: StringProperty(
        name="Generator Weights", subtype="FILE_PATH",
        description="Dance generator .npz; empty uses the weights shipped with the extension")
    classifier_weights: StringProperty(
        name="Classifier Weights", subtype="FILE_PATH",
        description="Music style classifier .npz for Auto style; empty uses the shipped weights")
    bone_map_folder: StringProperty(
        name="Extra Bone Maps", subtype="DIR_PATH",
        description="Folder with your own bone map .json files for rigs with other bone names")

    def draw(self, context):
        for name in ("generator_weights", "classifier_weights", "bone_map_folder"):
            self.layout.prop(self, name)


CLASSES = (DanceSegment, DanceSettings, DancePreferences)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.dance = PointerProperty(type=DanceSettings)


def unregister():
    del bpy.types.Scene.dance
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
