"""Repair motion-capture glitches: a solver flip moves a limb tens of centimetres in one
frame (CMU subject 05's femurs, for example, turn ~170 degrees between two 120 fps
frames and back a fraction of a second later). A joint that jumps faster than
`max_speed` and jumps again within `max_gap` seconds is replaced between the two jumps
by linear interpolation from the good frames around it."""

import numpy as np

MAX_SPEED = 12.0  # m/s; human joints stay well below this (the data README says ~10)
MAX_GAP = 0.5  # seconds


def repair_glitches(positions, fps, max_speed=MAX_SPEED, max_gap=MAX_GAP):
    """(T, J, 3) metres -> (repaired copy, number of joint-frames replaced, number of
    jumps left alone because no second jump followed soon enough)."""
    pos = np.array(positions, dtype=np.float64)
    frames = len(pos)
    if frames < 3:
        return pos, 0, 0
    step = np.linalg.norm(np.diff(pos, axis=0), axis=-1) * fps  # (T-1, J)
    gap = max(1, int(round(max_gap * fps)))
    replaced = unpaired = 0
    for j in range(pos.shape[1]):
        jumps = np.nonzero(step[:, j] > max_speed)[0]  # jump between frame k and k+1
        k = 0
        while k < len(jumps):
            first = jumps[k]
            if k + 1 < len(jumps) and jumps[k + 1] - first <= gap:
                last = jumps[k + 1]
                a, b = first, last + 1  # good frames on either side
                t = (np.arange(a + 1, b) - a) / (b - a)
                pos[a + 1:b, j] = pos[a, j] + t[:, None] * (pos[b, j] - pos[a, j])
                replaced += b - a - 1
                k += 2
            else:
                unpaired += 1
                k += 1
    return pos, int(replaced), int(unpaired)
