"""Keep the lifted pelvis within a human twist of the shoulders (numpy only).

Why: in real motion capture the hip line stays within about 40 degrees of the shoulder
line about the vertical (CMU trials of all three styles: median 5-8 degrees, 99th
percentile 35-40), while lifted generated dances turned it past 60 degrees in 6-8 % of
frames and past 90 in up to 4.5 % (`~/runs/exp25/twist3d.py`): a spine wrung like a
cloth. In 2D the hips are the body's narrowest line, and the generator's hip order
disagreed with the shoulders' in 9-13 % of its frames (real: 0.2-2.5 %); no depth can
make such a pose a human one.

How: per frame, the signed angle about Z from the shoulder line to the hip line (both
right minus left, -180 to 180 degrees) goes through a soft limit: unchanged up to
KNEE_DEG, then easing towards LIMIT_DEG (a tanh), so it stays continuous and smooth where
it is limited. (Unwrapping the angle along time instead put whole stretches on the wrong
turn after one reversed frame: salsa's median twist went from 8 to 22 degrees.) A pelvis
reversed against the shoulders (180 degrees: either way round is as far) turns the short
way, so where the raw angle crosses 180 the limited one goes from one side to the other.
The limited twist is then smoothed over SMOOTHING_S. Both hip bones' directions turn about
Z by the difference; the legs hang from the hips as before (the planted-foot lock after
the lift puts planted feet back). The shoulders, spine and arms are not touched: the 2D
shoulders are the wider, better-seen line."""

import numpy as np

KNEE_DEG = 35.0
LIMIT_DEG = 50.0
SMOOTHING_S = 0.08  # Gaussian sigma on the limited twist


def soft_limit(angle, knee, limit):
    """|angle| unchanged up to `knee`, then eased towards `limit` (radians or degrees)."""
    angle = np.asarray(angle, dtype=np.float64)
    size = np.abs(angle)
    room = limit - knee
    eased = knee + room * np.tanh((size - knee) / room)
    return np.sign(angle) * np.where(size > knee, eased, size)


def twist_angles(u, hips, shoulders):
    """(N,) signed angle (radians, -pi to pi) about Z from the shoulder line to the hip
    line, from unit bone directions u (N, bones, 3); `hips` and `shoulders`: the (right,
    left) bone indices from the line's centre."""
    h = u[:, hips[0], :2] - u[:, hips[1], :2]
    s = u[:, shoulders[0], :2] - u[:, shoulders[1], :2]
    return np.arctan2(s[:, 0] * h[:, 1] - s[:, 1] * h[:, 0], (s * h).sum(axis=-1))


def limit_pelvis_twist(u, hips, shoulders, knee_deg=KNEE_DEG, limit_deg=LIMIT_DEG, smoothing_frames=0.0):
    """Unit bone directions (N, bones, 3) -> the same with the two hip bones turned about
    Z so the pelvis is within the soft twist limit of the shoulders (the limited twist
    then smoothed over `smoothing_frames`, a Gaussian sigma); and the (N,) turn (radians)
    each frame got."""
    if not 0.0 < knee_deg < limit_deg < 180.0:
        raise ValueError(f"the twist limit needs 0 < knee < limit < 180 degrees; got {knee_deg}, {limit_deg}")
    from .lifting import gaussian_smooth  # here: lifting imports this module

    angle = twist_angles(u, hips, shoulders)
    target = gaussian_smooth(soft_limit(angle, np.radians(knee_deg), np.radians(limit_deg)), smoothing_frames)
    turn = target - angle
    out = np.array(u, dtype=np.float64, copy=True)
    c, s = np.cos(turn), np.sin(turn)
    for bone in hips:
        x, y = out[:, bone, 0].copy(), out[:, bone, 1].copy()
        out[:, bone, 0] = c * x - s * y
        out[:, bone, 1] = s * x + c * y
    return out, turn
