"""The generator's output filter: a fixed (not learned) zero-phase low-pass along time,
one per style, designed from the velocity spectrum of that style's real motion.

Why: the generator's raw output shakes at 6-12 Hz, where real dance has almost no
velocity power, and jitter there was a cheap way to please the discriminator and the
style judge. The same filter is the generator's last layer during training
(core.motion.models.OutputFilter) and runs here, in numpy, at inference, so every
training loss scores the motion the user gets.

Design ("keep what real dance has, cut what it does not"): for each style, the cutoff is
the frequency below which `power_share` (default 99 %) of the style's real joint-velocity
power lies; a Hamming-windowed sinc of 2 * HALF_WIDTH + 1 taps puts its half-amplitude
point there. Symmetric taps are zero phase; they sum to 1, so a still pose and steady
travel pass unchanged. Sequence ends are extended by odd reflection (2 x[0] - x[k]), which
keeps position and velocity at the ends continuous."""

import numpy as np

HALF_WIDTH = 12  # taps each side: 25 taps, about 1 s at 24 fps
DEFAULT_POWER_SHARE = 0.99
MIN_CUTOFF_HZ = 1.0


def lowpass_taps(cutoff_hz, fps, half_width=HALF_WIDTH):
    """Hamming-windowed sinc, (2 half_width + 1,) float64, amplitude 0.5 at `cutoff_hz`
    (approximately), unit gain at 0 Hz."""
    n = np.arange(-half_width, half_width + 1)
    ratio = 2.0 * float(cutoff_hz) / float(fps)
    taps = ratio * np.sinc(ratio * n) * np.hamming(2 * half_width + 1)
    return taps / taps.sum()


def amplitude_response(taps, freqs_hz, fps):
    """|H(f)| of symmetric taps at the given frequencies."""
    half = len(taps) // 2
    n = np.arange(-half, half + 1)
    return np.abs(np.exp(-2j * np.pi * np.outer(np.asarray(freqs_hz, dtype=np.float64) / fps, n)) @ taps)


def velocity_spectrum(windows, fps):
    """(frequencies, mean power) of the joint velocities of (M, T, J, D) windows: Hann
    window, mean velocity (steady travel) removed, summed over joints and axes."""
    v = np.diff(np.asarray(windows, dtype=np.float64), axis=1)
    v = v - v.mean(axis=1, keepdims=True)
    hann = np.hanning(v.shape[1])[None, :, None, None]
    power = (np.abs(np.fft.rfft(v * hann, axis=1)) ** 2).sum(axis=(2, 3)).mean(axis=0)
    return np.fft.rfftfreq(v.shape[1], d=1.0 / fps), power


def cutoff_for_share(freqs, power, share):
    """The frequency below which `share` of the (DC-free) power lies, interpolated."""
    cumulative = np.cumsum(power[1:]) / max(power[1:].sum(), 1e-300)
    return float(np.interp(share, cumulative, freqs[1:]))


def design_style_filters(windows, styles, num_styles, fps, power_share=DEFAULT_POWER_SHARE,
                         half_width=HALF_WIDTH, chunk=2048):
    """Per-style taps (num_styles, 2 half_width + 1) float32 and cutoffs (Hz) from real
    windows (M, T, 25, 2) with style ids (M,). A style without windows gets the mean
    cutoff of the others."""
    styles = np.asarray(styles)
    cutoffs = []
    for s in range(num_styles):
        mine = np.nonzero(styles == s)[0]
        if not len(mine):
            cutoffs.append(None)
            continue
        total = None
        for start in range(0, len(mine), chunk):
            freqs, power = velocity_spectrum(windows[mine[start:start + chunk]], fps)
            weighted = power * len(mine[start:start + chunk])
            total = weighted if total is None else total + weighted
        nyquist_margin = 0.95 * fps / 2.0
        cutoffs.append(float(np.clip(cutoff_for_share(freqs, total, power_share), MIN_CUTOFF_HZ, nyquist_margin)))
    known = [c for c in cutoffs if c is not None]
    cutoffs = [c if c is not None else float(np.mean(known)) for c in cutoffs]
    taps = np.stack([lowpass_taps(c, fps, half_width) for c in cutoffs]).astype(np.float32)
    return taps, cutoffs


def reflection_plan(frames, half_width):
    """Index arrays for the odd-reflected extension of a `frames`-long sequence by
    `half_width` on each side: padded[i] = anchor_gain[i] * x[anchor[i]] + sign[i] * x[source[i]]."""
    i = np.arange(-half_width, frames + half_width)
    last = frames - 1
    source = np.where(i < 0, -i, np.where(i > last, 2 * last - i, i))
    source = np.clip(source, 0, last)  # sequences shorter than the filter: reflect what there is
    anchor = np.where(i < 0, 0, last)
    outside = (i < 0) | (i > last)
    return anchor, source, np.where(outside, 2.0, 0.0), np.where(outside, -1.0, 1.0)


def apply_output_filter(poses, frame_styles, taps):
    """Filter (T, J, D) poses along time with the taps of each frame's style (T,) ints;
    taps (S, K). Returns float32 (T, J, D)."""
    poses = np.asarray(poses, dtype=np.float64)
    taps = np.asarray(taps, dtype=np.float64)
    frames = len(poses)
    half = taps.shape[1] // 2
    anchor, source, gain, sign = reflection_plan(frames, half)
    padded = gain[:, None, None] * poses[anchor] + sign[:, None, None] * poses[source]
    frame_styles = np.asarray(frame_styles, dtype=np.int64)
    out = np.empty_like(poses)
    for s in np.unique(frame_styles):
        rows = np.nonzero(frame_styles == s)[0]
        acc = np.zeros((len(rows),) + poses.shape[1:])
        for k, tap in enumerate(taps[s]):
            acc += tap * padded[rows + k]
        out[rows] = acc
    return out.astype(np.float32)
