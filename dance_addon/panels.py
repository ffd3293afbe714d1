"""View3D > Sidebar > Dance."""

import bpy

from . import compat, markers


class DANCE_PT_main(bpy.types.Panel):
    bl_idname = "DANCE_PT_main"
    bl_label = "Music to Dance"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "Dance"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.dance
        scene = compat.sequencer_scene(context)

        box = layout.box()
        box.label(text="Music", icon="SOUND")
        row = box.row(align=True)
        row.prop(settings, "music_file", text="")
        op = row.operator("dance.load_music", text="", icon="IMPORT")
        op.filepath = settings.music_file
        if scene.sequence_editor is not None:
            box.prop_search(settings, "music_strip", scene.sequence_editor, compat.STRIPS_PROPERTY,
                            text="Strip", icon="SOUND")

        _draw_styles(layout, context)

        col = layout.column()
        col.prop(settings, "style")
        col.prop(settings, "seed")
        col.prop(settings, "target")
        col.prop(settings, "beat_sync")
        obj = context.active_object
        if settings.target == "ACTIVE" and (obj is None or obj.type != "ARMATURE"):
            col.label(text="Select an armature", icon="INFO")

        col = layout.column(align=True)
        col.operator("dance.add_avatar", icon="ARMATURE_DATA")
        op = col.operator("dance.generate", icon="PLAY")
        op.seed, op.style, op.target, op.strip = settings.seed, settings.style, settings.target, settings.music_strip
        op.beat_sync = settings.beat_sync


def _draw_styles(layout, context):
    """Detect Styles, the segments it found and how to change them."""
    settings = context.scene.dance
    box = layout.box()
    row = box.row()
    row.label(text="Styles", icon="MARKER_HLT")
    op = row.operator("dance.detect_styles", icon="VIEWZOOM")
    op.strip = settings.music_strip
    rows = markers.segment_rows(context.scene)
    if not rows:
        box.label(text="Auto style detects them on Generate")
        return
    col = box.column(align=True)
    for time, style, confidence, state in rows:
        line = col.row()
        line.label(text=time)
        line.label(text=style)
        line.label(text=f"{confidence:.0%}" if not state else "edited")
    box.label(text="Edit or rename the markers to change styles", icon="INFO")


CLASSES = (DANCE_PT_main,)


register, unregister = bpy.utils.register_classes_factory(CLASSES)
