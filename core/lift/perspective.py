"""The generator's camera looks down at the dancer: take that out of the lifted bones (numpy only).

Why: the GAN learned its 2D from motion capture seen by `core.data.camera.camera_rig`,
perspective cameras 4-6.5 m away aimed at 0.9-1.5 m and raised 0-10 degrees, so the
generated poses are such views. Seen from above, a point farther from the camera shows
higher in the image: a flat foot pointing at the camera shows its heel above its toe
(the rig's training windows: 0.06-0.10 torso lengths at the median), a thigh raised
forwards shows lower than it is. The lifter takes each bone's image-plane part from the
2D and only its depth from the network, so without this step those offsets become real
tilts in 3D: heels ride above the toes on a planted foot (assets/models/lifter.md).

How: a small displacement of a point seen along a ray that runs `theta` below the
horizontal moves its image up by dz cos(theta) + dy sin(theta) (dy away from the
camera), so with the network's depth dy the bone's true rise is
dz = (v - dy sin(theta)) / cos(theta). `theta` follows the bone's height above the floor:
steepest at the feet (about 18 degrees for the rig's mean camera), near 0 at the head.
"""

from dataclasses import dataclass

import numpy as np

from ..data.camera import RIG_DISTANCE, RIG_ELEVATION, RIG_HEIGHT
from ..errors import DanceError

CMU_TORSO_M = 0.49  # median neck-to-mid-hip length of the CMU training skeletons


@dataclass(frozen=True)
class ViewCamera:
    """A camera level with the dancer's centre line: lens `height` above the floor and
    `distance` away horizontally, both in torso lengths."""
    height: float
    distance: float

    def ray_angles(self, heights):
        """Angles (radians, > 0 looking down) of the rays to points at `heights` (torso lengths)."""
        return np.arctan2(self.height - np.asarray(heights, dtype=np.float64), self.distance)


def rig_camera(distance_m=np.mean(RIG_DISTANCE), elevation_deg=np.mean(RIG_ELEVATION), aim_m=np.mean(RIG_HEIGHT),
               torso_m=CMU_TORSO_M):
    """The camera_rig's mean camera (distance 4-6.5 m, elevation 0-10 deg, aim 0.9-1.5 m:
    5.25 m, 5 deg, 1.2 m) in torso lengths: the view the generator's dances imitate."""
    e = np.radians(elevation_deg)
    return ViewCamera(height=(aim_m + distance_m * np.sin(e)) / torso_m, distance=distance_m * np.cos(e) / torso_m)


CAMERAS = {"generator": rig_camera(), "level": None}


def camera_named(name):
    if name not in CAMERAS:
        raise DanceError(f"unknown lifting camera '{name}': use one of {', '.join(CAMERAS)}")
    return CAMERAS[name]


def untilt(u, bone_heights, camera):
    """Unit bone directions u (N, B, 3) (x right, y away from the camera, z image up)
    seen by `camera`, with their midpoints at `bone_heights` (N, B) torso lengths above the
    floor -> the same bones' directions with the view's downward look taken out of z."""
    theta = camera.ray_angles(bone_heights)
    out = u.copy()
    out[..., 2] = (u[..., 2] - u[..., 1] * np.sin(theta)) / np.cos(theta)
    return out / np.maximum(np.linalg.norm(out, axis=-1, keepdims=True), 1e-9)
