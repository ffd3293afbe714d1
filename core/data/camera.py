"""Virtual pinhole cameras around a dancer (Z up, metres) producing 2D BODY_25 poses,
x to the viewer's right and y UP, in units of the image plane at focal length `focal`
(with the default focal = distance, one unit is one metre at the target's depth).

yaw 0 puts the camera in front of a dancer facing -Y (camera on the -Y side looking
towards +Y), so the viewer's right is +X, the dancer's left; positive yaw moves the
camera counter-clockwise seen from above. `elevation` raises the camera and tilts it
down towards the target. `mirror` flips x and swaps left/right joint labels, which is
the image of the mirror-symmetric dance."""

from dataclasses import dataclass

import numpy as np

from ..errors import DanceError
from ..skeleton import MIRROR

MIN_DEPTH = 0.2  # metres; closer points mean the camera sits inside the dance


@dataclass(frozen=True)
class Camera:
    yaw: float = 0.0  # radians
    elevation: float = 0.0  # radians
    distance: float = 5.0  # metres from the target
    target: tuple = (0.0, 0.0, 1.0)
    focal: float = None  # image-plane units; None means equal to `distance`
    mirror: bool = False

    @property
    def position(self):
        ce = np.cos(self.elevation)
        offset = np.array([np.sin(self.yaw) * ce, -np.cos(self.yaw) * ce, np.sin(self.elevation)])
        return np.asarray(self.target, dtype=np.float64) + self.distance * offset

    def axes(self):
        """(right, up, forward) unit vectors of the camera in world axes."""
        forward = np.asarray(self.target, dtype=np.float64) - self.position
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, (0.0, 0.0, 1.0))
        right /= np.linalg.norm(right)
        return right, np.cross(right, forward), forward


def project(points3d, camera):
    """(T, J, 3) world points -> (T, J, 2) image points (y up). With camera.mirror the
    result is flipped in x and, for 25-joint input, left/right joints are swapped."""
    points3d = np.asarray(points3d, dtype=np.float64)
    if points3d.shape[-1] != 3:
        raise DanceError(f"project: expected 3D points (..., 3), got shape {points3d.shape}")
    if camera.distance <= 0:
        raise DanceError(f"camera distance must be positive, got {camera.distance}")
    right, up, forward = camera.axes()
    rel = points3d - camera.position
    depth = rel @ forward
    if np.min(depth) < MIN_DEPTH:
        raise DanceError(
            f"camera at distance {camera.distance:.2f} m, yaw {np.degrees(camera.yaw):.0f} deg has a joint only "
            f"{np.min(depth):.2f} m in front of it: use a larger camera distance")
    focal = camera.distance if camera.focal is None else camera.focal
    image = np.stack([rel @ right, rel @ up], axis=-1) * (focal / depth)[..., None]
    if camera.mirror:
        image = image * np.array([-1.0, 1.0])
        if image.shape[-2] == len(MIRROR):
            image = image[..., list(MIRROR), :]
    return image


def mirror_2d(poses):
    """Mirror (T, 25, 2) y-up poses about x = 0 and swap left/right labels."""
    poses = np.asarray(poses)
    return (poses * np.array([-1.0, 1.0]))[..., list(MIRROR), :]


# the GAN's training cameras (camera_rig's ranges): metres away, degrees above, aim height in metres
RIG_DISTANCE = (4.0, 6.5)
RIG_ELEVATION = (0.0, 10.0)
RIG_HEIGHT = (0.9, 1.5)


def camera_rig(centre, facing, yaws, rng, distance=RIG_DISTANCE, elevation=RIG_ELEVATION, height=RIG_HEIGHT):
    """Cameras around a dancer at `centre` (x, y) who faces yaw `facing` (radians, as
    body25.facing_yaw): one per yaw in `yaws` (degrees, relative to the facing), each
    with a distance (m), elevation (deg) and aim height (m) drawn uniformly from the
    given ranges with `rng`, so the same seed gives the same cameras."""
    cams = []
    for yaw in yaws:
        target = (float(centre[0]), float(centre[1]), float(rng.uniform(*height)))
        cams.append(Camera(
            yaw=float(facing + np.radians(yaw)), elevation=float(np.radians(rng.uniform(*elevation))),
            distance=float(rng.uniform(*distance)), target=target,
        ))
    return cams
