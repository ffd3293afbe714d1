"""The only support does not glide: where one foot is near the ground and the other is
clearly raised, the low foot carries the body's weight, so it cannot travel along the
floor with the body. Where that foot and the mid-hip move sideways the same way, the part
they share is taken off the whole body (every joint's x), so the dancer stays where the
foot stands; what the foot or the body does beyond it (a lean over the foot, a foot
turning) stays.

Why the shared part only: taking off all of the support foot's motion (the body pushed
against a foot sweeping under it) held the foot still but made the body move where the
generator had it still, and the 2D check read it (ballet kinetic FID 0.71 -> 1.11, salsa
1.26 -> 1.56; `assets/models/generator.md`). The shared part is the generator's glide, a
whole body carried along: taking it off moved pop's kinetic FID 1.41 -> 1.31.

Weights: a foot is low with weight 1 up to LOW torso lengths above the ground line
(core.motion.foot_contact's), easing to 0 at LOW + LOW_FADE; the other foot is raised
with weight 0 up to RAISED_FROM, 1 from RAISED_FULL; a frame step counts the smaller of
its two frames' weights. The shift accumulates (it is the glide taken off), and over a
song the glides taken off do not cancel (the generator's own path wanders about the
origin; without them a 3-minute salsa ended 4.6 torso lengths to one side), so the shift's
slow part, a Gaussian of RECENTRE_SECONDS, is left in: the glide goes, the dancer stays
about where the generator keeps it. numpy only (runs in Blender)."""

import numpy as np

from ..lift.lifting import gaussian_smooth
from ..skeleton import MID_HIP
from .foot_contact import SOLES, _smoothstep, ground_line

LOW = 0.10  # torso lengths above the ground line: the contact test's own height
LOW_FADE = 0.05
RAISED_FROM = 0.10
RAISED_FULL = 0.20
RECENTRE_SECONDS = 8.0  # sigma of the shift's slow part, which stays


def support_weights(poses, fps):
    """{'left', 'right': (T,)} how much each foot is the only support: low itself while the
    other is raised."""
    ground, scale = ground_line(poses, fps)
    height = {side: (poses[:, joints, 1].min(axis=1) - ground) / scale for side, joints in SOLES.items()}
    out = {}
    for side, other in (("left", "right"), ("right", "left")):
        low = 1.0 - _smoothstep((height[side] - LOW) / LOW_FADE)
        raised = _smoothstep((height[other] - RAISED_FROM) / (RAISED_FULL - RAISED_FROM))
        out[side] = low * raised
    return out


def support_glide(poses, fps):
    """(T - 1,) per frame step, the signed sideways step the only support shares with the
    mid-hip, weighted by how much that foot is the only support (the glide taken off)."""
    poses = np.asarray(poses, dtype=np.float64)
    glide = np.zeros(max(len(poses) - 1, 0))
    if len(poses) < 2:
        return glide
    weights = support_weights(poses, fps)
    hip_step = np.diff(poses[:, MID_HIP, 0])
    for side, joints in SOLES.items():
        foot_step = np.diff(poses[:, joints, 0].mean(axis=1))
        together = np.sign(foot_step) == np.sign(hip_step)
        shared = np.where(together, np.sign(foot_step) * np.minimum(np.abs(foot_step), np.abs(hip_step)), 0.0)
        glide += np.minimum(weights[side][1:], weights[side][:-1]) * shared
    return glide


def glide_offset(poses, fps):
    """(T,) the sideways shift that takes the only support's glide with the body off."""
    offset = np.zeros(len(poses))
    offset[1:] = -np.cumsum(support_glide(poses, fps))
    return offset - gaussian_smooth(offset, RECENTRE_SECONDS * fps)


def hold_support(poses, fps, also=None):
    """(T, 25, 2) poses with the only support's glide taken off (float64), and `also` (poses of
    the same dance, e.g. the contact source) shifted the same way (None when not given)."""
    poses = np.asarray(poses, dtype=np.float64)
    offset = glide_offset(poses, fps)
    held = poses.copy()
    held[..., 0] += offset[:, None]
    if also is None:
        return held, None
    other = np.asarray(also, dtype=np.float64).copy()
    other[..., 0] += offset[:, None]
    return held, other
