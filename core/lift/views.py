"""Paired 2D/3D data for the learned lifter: 3D motion capture seen by a virtual camera
gives the 2D poses (body units, like generated dances) and, in the same camera's
gravity-aligned "avatar frame", the 3D joints the lifter should return.

Avatar frame (core.lift.lifting): X the camera's horizontal right, Y horizontal and away
from the camera, Z up. The camera may look slightly down; the 3D truth stays upright, so
a lifted avatar stands on a level floor whatever elevation the 2D was seen from.

Cameras (`sample_view`): the GAN's rig (core.data.camera.camera_rig: 4-6.5 m, 0-10 deg
elevation, aim 0.9-1.5 m), an orthographic view (the body-unit space's own camera,
core.lift.lifting.project), and a wide perspective (2.5-4 m, -5 to 20 deg), at a yaw
within +-`max_yaw` degrees of where the dancer faces, half of them mirrored.
`corrupt` adds what generated poses have and mocap does not: 2D noise (white and slow),
bone-length wobble, and joints and frames dropped and filled by interpolation."""

from dataclasses import dataclass

import numpy as np

from ..data.body25 import mean_facing
from ..data.camera import RIG_DISTANCE, RIG_ELEVATION, RIG_HEIGHT, Camera
from ..data.normalise import normalise
from ..skeleton import MID_HIP, MIRROR, NECK

VIEW_KINDS = ("gan", "orthographic", "wide")
MIN_CAMERA_DEPTH = 0.5  # metres between the camera and the nearest joint


@dataclass(frozen=True)
class View:
    kind: str  # one of VIEW_KINDS
    camera: Camera  # yaw, elevation, distance, target (orthographic: the direction only)
    mirror: bool


def dancer_facing(joints):
    """Mean yaw (radians, core.data.body25.facing_yaw) of a (T, 25, 3) sequence."""
    return mean_facing(joints)


def sample_view(joints, rng, max_yaw=60.0, kinds=VIEW_KINDS, mirror=True):
    """A random camera for the (T, 25, 3) world joints `joints`, facing the dancer's
    mean facing within +-max_yaw degrees."""
    kind = kinds[int(rng.integers(len(kinds)))]
    centre = joints[:, MID_HIP, :2].mean(axis=0)
    yaw = dancer_facing(joints) + np.radians(rng.uniform(-max_yaw, max_yaw))
    if kind == "gan":
        distance, elevation, height = rng.uniform(*RIG_DISTANCE), rng.uniform(*RIG_ELEVATION), rng.uniform(*RIG_HEIGHT)
    elif kind == "wide":
        distance, elevation, height = rng.uniform(2.5, 4.0), rng.uniform(-5.0, 20.0), rng.uniform(0.8, 1.6)
    else:
        distance, elevation, height = 10.0, rng.uniform(0.0, 15.0), 1.0
    camera = Camera(yaw=float(yaw), elevation=float(np.radians(elevation)), distance=float(distance),
                    target=(float(centre[0]), float(centre[1]), float(height)))
    return View(kind=kind, camera=camera, mirror=bool(mirror and rng.random() < 0.5))


def render(joints, view):
    """(T, 25, 3) world joints -> (image (T, 25, 2), y up, camera units; avatar-frame
    joints (T, 25, 3), metres, the world origin at the camera's target)."""
    joints = np.asarray(joints, dtype=np.float64)
    camera = view.camera
    right, up, forward = camera.axes()
    ahead = np.cross((0.0, 0.0, 1.0), right)  # horizontal forward
    target = np.asarray(camera.target, dtype=np.float64)
    rel = joints - target
    avatar = np.stack([rel @ right, rel @ ahead, rel[..., 2]], axis=-1)
    if view.kind == "orthographic":
        image = np.stack([rel @ right, rel @ up], axis=-1)
    else:
        # push the camera back if the dancer comes too close (a travelling window)
        depth = (joints - camera.position) @ forward
        distance = camera.distance + max(0.0, MIN_CAMERA_DEPTH - float(depth.min()))
        position = target - distance * forward
        d = (joints - position) @ forward
        image = np.stack([rel @ right, rel @ up], axis=-1) * (distance / d)[..., None]
    if view.mirror:
        image = image[..., list(MIRROR), :] * np.array([-1.0, 1.0])
        avatar = avatar[..., list(MIRROR), :] * np.array([-1.0, 1.0, 1.0])
    return image, avatar


def body_units(image):
    """A (T, 25, 2) window in body units (core.data.normalise 'root_window', as the
    generator's output): origin at the first frame's mid-hip, unit the median torso."""
    out, _ = normalise(image, "root_window")
    return out


def root_relative_3d(avatar):
    """Avatar-frame joints minus the mid-hip, in units of the median 3D torso length."""
    rel = avatar - avatar[:, MID_HIP:MID_HIP + 1]
    torso = np.median(np.linalg.norm(rel[:, NECK], axis=-1))
    return rel / max(torso, 1e-6)


def _fill_span(x, joint, a, b):
    """Replace frames a..b-1 of one joint of (T, 25, 2) `x` by linear interpolation
    between the frames either side (held at the sequence's ends)."""
    n = len(x)
    left = x[a - 1, joint] if a > 0 else x[min(b, n - 1), joint]
    right = x[b, joint] if b < n else left
    t = (np.arange(a, b) - (a - 1)) / (b - a + 1)
    x[a:b, joint] = left + t[:, None] * (right - left)


def _slow_noise(rng, shape, sigma_frames):
    raw = rng.normal(size=shape)
    radius = int(3 * sigma_frames)
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma_frames) ** 2)
    k /= np.sqrt((k ** 2).sum())  # unit variance after filtering
    padded = np.concatenate([raw[:1].repeat(radius, 0), raw, raw[-1:].repeat(radius, 0)])
    out = np.zeros(shape)
    for i, w in enumerate(k):
        out += w * padded[i:i + shape[0]]
    return out


def corrupt(poses, rng, strength=1.0):
    """Generated-dance-like damage to a (T, 25, 2) body-unit window (a new array).
    strength 0 returns the poses unchanged; 1 is the training default."""
    x = np.array(poses, dtype=np.float64)
    if strength <= 0:
        return x
    n = len(x)
    x *= 1.0 + strength * rng.uniform(-0.1, 0.1)
    x += rng.normal(size=x.shape) * strength * rng.uniform(0.0, 0.015)
    x += _slow_noise(rng, x.shape, rng.uniform(2.0, 6.0)) * strength * rng.uniform(0.0, 0.03)
    for _ in range(rng.poisson(strength * 0.03 * n)):  # single joints dropped for a few frames
        a = int(rng.integers(n))
        _fill_span(x, int(rng.integers(25)), a, min(n, a + int(rng.integers(1, 7))))
    for _ in range(rng.poisson(strength * 0.01 * n)):  # whole outlier frames dropped
        a = int(rng.integers(n))
        b = min(n, a + int(rng.integers(1, 3)))
        for j in range(25):
            _fill_span(x, j, a, b)
    return x
