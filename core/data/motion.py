"""The common result of every 3D importer: named points over time plus the world
rotation of each joint's frame relative to the rest pose."""

from dataclasses import dataclass, field

import numpy as np


@dataclass
class JointMotion:
    """`positions` (T, J, 3) metres in the source's world axes; `rotations` (T, J, 3, 3)
    map a direction of the rest pose to the same body-fixed direction at frame t;
    `rest` (J, 3) the rest-pose positions. `up` is the source's up axis ('y' or 'z',
    optionally signed like '-z'). `names[j]` is the point's name in the source file."""

    names: tuple
    parents: tuple
    positions: np.ndarray
    rotations: np.ndarray
    rest: np.ndarray
    fps: float
    up: str = "y"
    source: str = ""
    kind: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def frames(self):
        return int(self.positions.shape[0])

    def index(self, name):
        return self.names.index(name)


def axis_rotation(axis, angles):
    """Rotation matrices (..., 3, 3) about 'x', 'y' or 'z' by `angles` radians."""
    angles = np.asarray(angles, dtype=np.float64)
    c, s = np.cos(angles), np.sin(angles)
    one, zero = np.ones_like(c), np.zeros_like(c)
    if axis == "x":
        rows = ((one, zero, zero), (zero, c, -s), (zero, s, c))
    elif axis == "y":
        rows = ((c, zero, s), (zero, one, zero), (-s, zero, c))
    elif axis == "z":
        rows = ((c, -s, zero), (s, c, zero), (zero, zero, one))
    else:
        raise ValueError(f"unknown rotation axis {axis!r}")
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def euler_matrix(order, angles):
    """Rotation for Euler angles applied in `order` (e.g. 'xyz': x first, then y, then z,
    all about the parent's fixed axes), i.e. R = R_last ... R_first. `angles` (..., 3) in
    radians, column k belonging to order[k]."""
    angles = np.asarray(angles, dtype=np.float64)
    result = None
    for k, axis in enumerate(order.lower()):
        r = axis_rotation(axis, angles[..., k])
        result = r if result is None else r @ result
    return result
