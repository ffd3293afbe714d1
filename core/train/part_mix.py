"""Body-part mixing of real training windows (`train gan --part-mix SHARE`).

A style with few trials (pop: five party dances) gives the generator few kinds of dance to
learn from, and a generator that matches them closely copies them. Mixing makes new real-
looking combinations of the same style: the upper body of one window over the hips, legs
and feet of a window of another trial. The hips carry the path: the donor of the upper body
is moved with the other window's mid-hip, frame by frame, so each part keeps its own motion
relative to the pelvis, every per-joint motion statistic stays the style's, and the whole
window is a dance neither trial contains.

Partners face alike: of a few random windows of other trials, the one whose hip line (right
hip minus left hip, the mean over the window) is closest to the window's own, so a frontal
torso does not land on side-on legs."""

import numpy as np

from ..skeleton import MID_HIP

# BODY_25: mid-hip, hips, knees, ankles (8-14) and the feet (19-24).
LOWER_BODY = np.array([8, 9, 10, 11, 12, 13, 14, 19, 20, 21, 22, 23, 24])
UPPER_BODY = np.setdiff1d(np.arange(25), LOWER_BODY)
RIGHT_HIP, LEFT_HIP = 9, 12
PARTNER_CANDIDATES = 8


def combine(upper, lower):
    """(T, 25, 2) windows -> the upper body of `upper` over the lower body of `lower`."""
    out = np.array(lower, copy=True)
    shift = lower[:, MID_HIP:MID_HIP + 1] - upper[:, MID_HIP:MID_HIP + 1]
    out[:, UPPER_BODY] = upper[:, UPPER_BODY] + shift
    return out


class PartMixer:
    """Draws mixed windows of the given styles from (M, T, 25, 2) windows with their style
    ids and trials (groups). Styles with a single trial are never mixed."""

    def __init__(self, windows, styles, groups, mixed_styles):
        self.windows = windows
        self.styles = np.asarray(styles)
        self.groups = np.asarray(groups).astype(str)
        self.hip_lines = (windows[:, :, RIGHT_HIP] - windows[:, :, LEFT_HIP]).mean(axis=1)  # (M, 2)
        self.mixed_styles = {int(s) for s in mixed_styles
                             if len(np.unique(self.groups[self.styles == s])) > 1}
        # partner pools, per (style, trial): the style's windows of the other trials
        self.partners = {(s, g): np.flatnonzero((self.styles == s) & (self.groups != g))
                         for s in self.mixed_styles for g in np.unique(self.groups[self.styles == s])}

    def mix(self, batch, share, rng):
        """Real windows for the indices `batch`: each of a mixed style becomes, with
        probability `share`, its upper body over the lower body of a partner."""
        out = self.windows[batch].copy()
        for row, i in enumerate(batch):
            if int(self.styles[i]) not in self.mixed_styles or rng.random() >= share:
                continue
            others = self.partners[(int(self.styles[i]), self.groups[i])]
            picks = rng.choice(others, size=min(PARTNER_CANDIDATES, len(others)), replace=False)
            gaps = np.linalg.norm(self.hip_lines[picks] - self.hip_lines[i], axis=1)
            out[row] = combine(self.windows[i], self.windows[picks[np.argmin(gaps)]])
        return out
