"""After Generate: the timeline plays the dance with its song, and every 3D View of the
open windows (none when headless) frames the dancer over the whole dance."""

import math

import numpy as np

VIEW_SENSOR_MM = 72.0  # a 3D View's lens acts on twice the 36 mm camera sensor
BODY_MARGIN_M = 0.25  # the body around the joints: head, hands, shoulders


def view_fit(points, lens_mm, aspect=16 / 9, margin=1.1):
    """(centre (3,), distance) that puts every point (P, 3) inside a perspective view
    of focal length `lens_mm` looking at the centre, whatever the view's direction.
    aspect: the view's width / height (the sensor spans the longer side, so the shorter
    side limits what fits)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    low, high = points.min(axis=0), points.max(axis=0)
    centre = 0.5 * (low + high)
    radius = 0.5 * float(np.linalg.norm(high - low)) + BODY_MARGIN_M
    aspect = max(aspect, 1e-3)
    half = math.atan(0.5 * VIEW_SENSOR_MM / lens_mm * min(aspect, 1.0 / aspect))
    return centre, margin * radius / math.sin(half)


def _views(context):
    for window in getattr(context.window_manager, "windows", ()):
        screen = window.screen
        for area in screen.areas if screen is not None else ():
            if area.type != "VIEW_3D":
                continue
            region = next((r for r in area.regions if r.type == "WINDOW"), None)
            space = area.spaces.active
            if region is None or space.region_3d is None:
                continue
            yield area, region, space


def show_dance(context, obj, joints):
    """joints: (N, J, 3) joint (bone head) positions of the dance in the armature's space."""
    scene = context.scene
    scene.sync_mode = "AUDIO_SYNC"  # playback keeps pace with the song, dropping frames if it must
    matrix = np.array(obj.matrix_world)
    points = np.asarray(joints, dtype=np.float64).reshape(-1, 3) @ matrix[:3, :3].T + matrix[:3, 3]
    for area, region, space in _views(context):
        view = space.region_3d
        if view.view_perspective == "CAMERA":  # looking through the artist's camera: leave it
            continue
        centre, distance = view_fit(points, space.lens, region.width / max(1, region.height))
        view.view_location = tuple(centre)
        view.view_distance = distance
        area.tag_redraw()
