"""Camera framing for the headless render, pure numpy (no bpy): a level camera in front
of the dancer (looking along +Y, the dancer faces -Y) that follows the dancer's smoothed
floor position at one fixed distance, far enough that every body point of every frame
projects inside the image with a margin."""

from dataclasses import dataclass

import numpy as np


@dataclass
class CameraTrack:
    locations: np.ndarray  # (N, 3) camera position per frame, world metres
    distance: float        # camera to tracked point along +Y
    height: float          # camera z (constant)


def half_tangents(lens_mm, sensor_width_mm, width_px, height_px):
    """tan(half field of view) horizontally and vertically for a horizontal sensor fit."""
    tx = 0.5 * sensor_width_mm / lens_mm
    return tx, tx * height_px / width_px


def smooth_track(xy, fps, seconds=0.75):
    """Gaussian-smoothed (sigma = `seconds`) floor track (N, 2), edges padded by reflection,
    so the camera follows travel but not every sway of the hips."""
    xy = np.asarray(xy, dtype=np.float64)
    sigma = max(1e-6, seconds * fps)
    radius = int(np.ceil(3 * sigma))
    if len(xy) < 2 or radius < 1:
        return xy.copy()
    taps = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    taps /= taps.sum()
    padded = np.pad(xy, ((radius, radius), (0, 0)), mode="reflect" if len(xy) > radius else "edge")
    return np.stack([np.convolve(padded[:, c], taps, mode="valid") for c in range(xy.shape[1])], 1)


def fit_camera(points, tan_x, tan_y, fps, margin=0.1, min_distance=1.0, smooth_seconds=0.75, floor_z=0.0):
    """points: (N, P, 3) world positions of the body (mesh vertices) per frame; any part
    below `floor_z` is hidden by the floor and framed as if on it.

    The camera (level, looking along +Y) sits at (cx, cy - D, H) where (cx, cy) is the
    smoothed track of the body's centre; H is the middle of the body's vertical range over
    all frames; D is the smallest distance (>= min_distance) at which every point of every
    frame lies inside the image shrunk by `margin` (a fraction of the half-width/height)."""
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 3 or points.shape[2] != 3 or points.shape[0] == 0:
        raise ValueError(f"points must be (frames, points, 3), got {points.shape}")
    points = points.copy()
    points[..., 2] = np.maximum(points[..., 2], floor_z)
    low, high = points[..., 2].min(), points[..., 2].max()
    height = 0.5 * (low + high)
    centre = 0.5 * (points[..., :2].min(axis=1) + points[..., :2].max(axis=1))
    track = smooth_track(centre, fps, smooth_seconds)
    sx, sy = tan_x * (1 - margin), tan_y * (1 - margin)
    # depth of a point = D + (p.y - track.y) must be >= |p.x - track.x| / sx and |p.z - H| / sy
    need = np.maximum(np.abs(points[..., 0] - track[:, None, 0]) / sx, np.abs(points[..., 2] - height) / sy)
    distance = float(max(min_distance, (need - (points[..., 1] - track[:, None, 1])).max()))
    locations = np.column_stack([track[:, 0], track[:, 1] - distance, np.full(len(track), height)])
    return CameraTrack(locations, distance, float(height))


def project(points, locations, tan_x, tan_y):
    """Normalised image coordinates (-1..1 inside the frame) of (N, P, 3) points seen by
    level +Y-looking cameras at `locations` (N, 3): returns (N, P, 2) as (right, up)."""
    rel = np.asarray(points, dtype=np.float64) - np.asarray(locations, dtype=np.float64)[:, None, :]
    depth = rel[..., 1]
    return np.stack([rel[..., 0] / (depth * tan_x), rel[..., 2] / (depth * tan_y)], axis=-1)
