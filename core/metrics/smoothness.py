"""Smoothness: mean jerk, share of spectral power above a cutoff, and (after lifting)
the coefficient of variation of bone lengths."""

import numpy as np

from ..skeleton import EDGES
from ._checks import positive, sequence


def mean_jerk(poses, fps):
    """Mean |p(t+3) - 3p(t+2) + 3p(t+1) - p(t)| * fps^3 over joints and frames."""
    arr = sequence(poses, None, min_frames=4)
    fps = positive(fps, "fps")
    jerk = np.diff(arr, n=3, axis=0) * fps ** 3
    return float(np.mean(np.linalg.norm(jerk, axis=-1)))


def high_frequency_ratio(poses, fps, cutoff=8.0):
    """Power above `cutoff` Hz / total power (DC removed), over all joint coordinates.
    NaN when the frame rate cannot represent the cutoff (fps <= 2 * cutoff)."""
    arr = sequence(poses, None, min_frames=4)
    fps = positive(fps, "fps")
    if fps <= 2.0 * cutoff:
        return float("nan")
    x = arr.reshape(len(arr), -1)
    x = x - x.mean(axis=0)
    # a linear trend (travel across the floor) would leak into every bin: remove it
    t = np.arange(len(x), dtype=np.float64)
    t -= t.mean()
    x = x - np.outer(t, (t @ x) / (t @ t))
    power = np.abs(np.fft.rfft(x * np.hanning(len(x))[:, None], axis=0)) ** 2
    freqs = np.fft.rfftfreq(len(x), d=1.0 / fps)
    total = power[1:].sum()
    if total <= 0:
        return 0.0
    return float(power[freqs > cutoff].sum() / total)


def bone_lengths(joints):
    arr = sequence(joints, None, name="joints")
    return np.stack([np.linalg.norm(arr[:, c] - arr[:, p], axis=-1) for p, c in EDGES], axis=1)


def bone_length_cv(joints):
    """Mean over bones of std / mean of the bone's length over time (0 for a rigid
    skeleton)."""
    lengths = bone_lengths(joints)
    mean = lengths.mean(axis=0)
    keep = mean > 1e-9
    return float(np.mean(lengths.std(axis=0)[keep] / mean[keep]))
