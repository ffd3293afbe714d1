"""Scene set-up for the headless render (Blender side, no core imports): a camera that
follows the dancer and keeps the whole body in view, a checker floor, a sun, the avatar's
colour, engine and output settings, and the final encode of rendered PNG frames plus the
song into an H.264/AAC MP4."""

import math
import os

import bpy
import numpy as np

from _framing import fit_camera, half_tangents

ENGINES = {"WORKBENCH": ("BLENDER_WORKBENCH",), "EEVEE": ("BLENDER_EEVEE", "BLENDER_EEVEE_NEXT"),
           "CYCLES": ("CYCLES",)}
AVATAR_COLOUR = (0.90, 0.32, 0.06)  # saturated orange: easy to tell from the grey floor and the sky
FLOOR_COLOURS = ((0.50, 0.50, 0.50), (0.36, 0.36, 0.36))
SKY_COLOUR = (0.16, 0.18, 0.22)
LENS_MM, SENSOR_MM = 35.0, 36.0


# ---------------------------------------------------------------- world, floor, light, materials

def _material(name, rgb):
    return _colour(bpy.data.materials.new(name), rgb)


def _colour(mat, rgb):
    mat.diffuse_color = (*rgb, 1.0)  # what Workbench shows (colour type MATERIAL)
    tree = mat.node_tree
    if tree is None:  # 4.5: node trees are opt-in
        mat.use_nodes = True
        tree = mat.node_tree
    bsdf = next((n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if bsdf is not None:
        bsdf.inputs["Base Color"].default_value = (*rgb, 1.0)
        bsdf.inputs["Roughness"].default_value = 0.6
    return mat


def paint_avatar(body):
    """The avatar's material (its one material, or a new one) in the render's colour."""
    materials = [m for m in body.data.materials if m is not None]
    if not materials:
        body.data.materials.append(_material("Dancer Skin", AVATAR_COLOUR))
    for mat in materials:
        _colour(mat, AVATAR_COLOUR)


def add_world(scene):
    world = bpy.data.worlds.new("Dance Sky")
    world.color = SKY_COLOUR  # Workbench background
    tree = world.node_tree
    if tree is None:
        world.use_nodes = True
        tree = world.node_tree
    background = next((n for n in tree.nodes if n.type == "BACKGROUND"), None)
    if background is not None:
        background.inputs["Color"].default_value = (*SKY_COLOUR, 1.0)
        background.inputs["Strength"].default_value = 1.0
    scene.world = world


def add_floor(scene, centre_xy, half_size, tile=1.0):
    """A checkerboard of `tile`-metre squares at z = 0 (so travel is visible even though
    the camera follows the dancer)."""
    n = max(2, int(math.ceil(2 * half_size / tile)))
    x0, y0 = centre_xy[0] - n * tile / 2, centre_xy[1] - n * tile / 2
    grid = np.arange(n + 1) * tile
    xs, ys = np.meshgrid(x0 + grid, y0 + grid, indexing="ij")
    verts = np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)])
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()
    faces = np.column_stack([a, a + n + 1, a + n + 2, a + 1])
    mesh = bpy.data.meshes.new("Dance Floor")
    mesh.from_pydata(verts.tolist(), [], faces.tolist())
    mesh.polygons.foreach_set("material_index", ((i + j) % 2).ravel().astype(np.int32))
    for k, rgb in enumerate(FLOOR_COLOURS):
        mesh.materials.append(_material(f"Floor {k}", rgb))
    mesh.update()
    floor = bpy.data.objects.new("Dance Floor", mesh)
    scene.collection.objects.link(floor)
    return floor


def add_light(scene):
    data = bpy.data.lights.new("Dance Sun", "SUN")
    data.energy = 3.0
    data.angle = math.radians(3.0)
    sun = bpy.data.objects.new("Dance Sun", data)
    sun.rotation_euler = (math.radians(50), 0.0, math.radians(25))
    scene.collection.objects.link(sun)
    return sun


# ---------------------------------------------------------------- camera

def body_points(scene, body, frames):
    """(len(frames), V, 3) world positions of the deformed body mesh at each frame."""
    out = []
    for f in frames:
        scene.frame_set(f)
        depsgraph = bpy.context.evaluated_depsgraph_get()
        evaluated = body.evaluated_get(depsgraph)
        mesh = evaluated.to_mesh()
        co = np.empty(3 * len(mesh.vertices), dtype=np.float64)
        mesh.vertices.foreach_get("co", co)
        matrix = np.array(evaluated.matrix_world)
        evaluated.to_mesh_clear()
        co = co.reshape(-1, 3)
        out.append(co @ matrix[:3, :3].T + matrix[:3, 3])
    return np.stack(out)


def _fcurve(action, obj, data_path, index):
    """An F-curve of `action` for `obj` (slotted actions: 4.5 and 5.0; only 5.0 takes a
    channel group here, and the camera needs none)."""
    ensure = bpy.types.Action.bl_rna.functions["fcurve_ensure_for_datablock"]
    if "group_name" in ensure.parameters:
        return action.fcurve_ensure_for_datablock(obj, data_path, index=index, group_name="Object Transforms")
    return action.fcurve_ensure_for_datablock(obj, data_path, index=index)


def add_camera(scene, points, frame_start, margin=0.1):
    """A level camera looking along +Y that follows the dancer, keyed on every frame of
    `points` (frames frame_start..). Returns (camera object, CameraTrack)."""
    data = bpy.data.cameras.new("Dance Camera")
    data.lens, data.sensor_width, data.sensor_fit = LENS_MM, SENSOR_MM, "HORIZONTAL"
    data.clip_start, data.clip_end = 0.05, 500.0
    cam = bpy.data.objects.new("Dance Camera", data)
    scene.collection.objects.link(cam)
    scene.camera = cam
    tan_x, tan_y = half_tangents(LENS_MM, SENSOR_MM, scene.render.resolution_x, scene.render.resolution_y)
    fps = scene.render.fps / scene.render.fps_base
    track = fit_camera(points, tan_x, tan_y, fps, margin=margin)
    cam.rotation_euler = (math.pi / 2, 0.0, 0.0)
    cam.location = tuple(track.locations[0])
    action = bpy.data.actions.new("Dance Camera follow")
    cam.animation_data_create().action = action
    n = len(track.locations)
    frames = frame_start + np.arange(n, dtype=np.float64)
    linear = bpy.types.Keyframe.bl_rna.properties["interpolation"].enum_items["LINEAR"].value
    for c in range(3):
        fcurve = _fcurve(action, cam, "location", c)
        fcurve.keyframe_points.add(n)
        co = np.empty(2 * n, dtype=np.float32)
        co[0::2], co[1::2] = frames, track.locations[:, c]
        fcurve.keyframe_points.foreach_set("co", co)
        fcurve.keyframe_points.foreach_set("interpolation", np.full(n, linear, dtype=np.int32))
        fcurve.update()
    return cam, track


# ---------------------------------------------------------------- engine and output

def set_engine(scene, engine):
    """engine: WORKBENCH, EEVEE or CYCLES (the identifiers differ between 4.5 and 5.0)."""
    for identifier in ENGINES[engine]:
        try:
            scene.render.engine = identifier
            break
        except TypeError:
            continue
    else:
        raise ValueError(f"this Blender has no {engine} render engine")
    if engine == "WORKBENCH":
        shading = scene.display.shading
        shading.light, shading.color_type = "STUDIO", "MATERIAL"
        shading.show_shadows = True
        shading.shadow_intensity = 0.4
        scene.display.render_aa = "FXAA"  # 8x multisampling costs ~3x the time on a CPU (llvmpipe)
    elif engine == "EEVEE":
        scene.eevee.taa_render_samples = 8  # on a CPU (llvmpipe) each sample costs seconds
    else:
        scene.cycles.device = "CPU"
        scene.cycles.samples = 32
        scene.cycles.use_denoising = True
    scene.view_settings.view_transform = "Standard"  # the colours as set, no filmic desaturation


def set_resolution(scene, width, height, fps):
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    scene.render.fps, scene.render.fps_base = fps, 1.0


def _media_type(settings, kind):
    if hasattr(settings, "media_type"):  # 5.0: choose image/video before the file format
        settings.media_type = kind


def png_output(scene, pattern):
    settings = scene.render.image_settings
    _media_type(settings, "IMAGE")
    settings.file_format = "PNG"
    settings.color_mode, settings.color_depth, settings.compression = "RGB", "8", 15
    scene.render.filepath = pattern
    scene.render.use_file_extension = True
    # no wall-clock date, render time or .blend name in the PNG metadata: a frame is the
    # same file whichever process or farm node renders it
    scene.render.use_stamp_date = scene.render.use_stamp_render_time = scene.render.use_stamp_filename = False


def movie_output(scene, path):
    """H.264 in MP4 with AAC audio, written to `path` exactly (it ends in .mp4)."""
    settings = scene.render.image_settings
    _media_type(settings, "VIDEO")
    settings.file_format = "FFMPEG"
    ff = scene.render.ffmpeg
    ff.format, ff.codec = "MPEG4", "H264"
    ff.constant_rate_factor, ff.ffmpeg_preset = "HIGH", "GOOD"
    ff.gopsize = max(1, int(round(scene.render.fps / scene.render.fps_base)))
    ff.audio_codec, ff.audio_channels, ff.audio_mixrate, ff.audio_bitrate = "AAC", "STEREO", 48000, 192
    scene.render.filepath = path
    scene.render.use_file_extension = True


def encode_movie(source, frame_files, sound_path, sound_frame, out_path):
    """Encode rendered PNG frames (one per frame of `source`'s range, in order) plus the song
    (starting at scene frame `sound_frame`) into `out_path`, through a temporary sequencer
    scene so `source` stays as the artist will get it."""
    scene = bpy.data.scenes.new("Music to Dance encode")
    try:
        set_resolution(scene, source.render.resolution_x, source.render.resolution_y, source.render.fps)
        scene.render.fps_base = source.render.fps_base
        scene.frame_start, scene.frame_end = source.frame_start, source.frame_end
        scene.view_settings.view_transform = "Standard"  # frames are display-ready already
        scene.render.use_sequencer, scene.render.use_compositing = True, False
        editor = scene.sequence_editor_create()
        strips = editor.strips if hasattr(editor, "strips") else editor.sequences
        folder = os.path.dirname(frame_files[0])
        images = strips.new_image("Frames", frame_files[0], 2, source.frame_start)
        for path in frame_files[1:]:
            if os.path.dirname(path) != folder:
                raise ValueError("all frames must be in one folder")
            images.elements.append(os.path.basename(path))
        strips.new_sound("Song", sound_path, 1, int(sound_frame))
        movie_output(scene, out_path)
        result = bpy.ops.render.render(animation=True, scene=scene.name)
        if "FINISHED" not in result or not os.path.isfile(out_path):
            raise RuntimeError(f"Blender did not write the movie {out_path}")
    finally:
        bpy.data.scenes.remove(scene)
