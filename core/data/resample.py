"""Resample a (T, ...) sequence in time from fps_in to fps_out.

Frame i sits at time i / fps. The output keeps the frames whose times fall within the
input's span: count = floor((T - 1) * fps_out / fps_in) + 1. With scipy, a rational rate
change (e.g. 120 -> 24, 60 -> 24, 15 -> 24) uses a polyphase anti-aliasing filter
(`resample_poly`, edges extended linearly so travelling roots do not droop); otherwise
(no scipy, or an irrational ratio) a Gaussian low-pass at the new Nyquist rate, then
cubic (Catmull-Rom) interpolation at the new frame times."""

from fractions import Fraction

import numpy as np

from ..errors import DanceError

MAX_FACTOR = 64  # largest up/down factor handed to the polyphase path


def output_length(frames, fps_in, fps_out):
    return int(np.floor((frames - 1) * fps_out / fps_in + 1e-9)) + 1


def resample(sequence, fps_in, fps_out, use_scipy=True):
    x = np.asarray(sequence, dtype=np.float64)
    if not (fps_in > 0 and fps_out > 0):
        raise DanceError(f"frame rates must be positive, got {fps_in} -> {fps_out}")
    if x.shape[0] < 2 or abs(fps_in - fps_out) < 1e-9:
        return x.copy()
    count = output_length(x.shape[0], fps_in, fps_out)
    ratio = Fraction(fps_out / fps_in).limit_denominator(MAX_FACTOR)
    exact = abs(float(ratio) - fps_out / fps_in) < 1e-9 and ratio.numerator <= MAX_FACTOR
    if use_scipy and exact:
        try:
            from scipy.signal import resample_poly
        except ImportError:
            pass
        else:
            out = resample_poly(x, ratio.numerator, ratio.denominator, axis=0, padtype="line")
            return out[:count]
    return _resample_numpy(x, fps_in, fps_out, count)


def _lowpass(x, sigma):
    radius = int(np.ceil(3.0 * sigma))
    k = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (k / sigma) ** 2)
    kernel /= kernel.sum()
    # odd reflection about the end frames keeps linear trends (root travel) at the edges
    head = 2 * x[:1] - x[1:radius + 1][::-1]
    tail = 2 * x[-1:] - x[-radius - 1:-1][::-1]
    if len(head) < radius or len(tail) < radius:
        return x
    padded = np.concatenate([head, x, tail], axis=0)
    flat = padded.reshape(len(padded), -1)
    out = np.stack([np.convolve(flat[:, c], kernel, mode="valid") for c in range(flat.shape[1])], axis=1)
    return out.reshape(x.shape)


def _resample_numpy(x, fps_in, fps_out, count):
    if fps_out < fps_in:
        # Gaussian whose response is ~-3 dB at 0.8 x the new Nyquist frequency
        sigma = 0.1325 * fps_in / (0.8 * 0.5 * fps_out)
        x = _lowpass(x, sigma)
    pos = np.arange(count) * (fps_in / fps_out)
    i1 = np.clip(np.floor(pos).astype(np.int64), 0, len(x) - 1)
    t = (pos - i1).reshape((-1,) + (1,) * (x.ndim - 1))
    i0, i2, i3 = np.clip(i1 - 1, 0, len(x) - 1), np.clip(i1 + 1, 0, len(x) - 1), np.clip(i1 + 2, 0, len(x) - 1)
    p0, p1, p2, p3 = x[i0], x[i1], x[i2], x[i3]
    return 0.5 * ((2 * p1) + (-p0 + p2) * t + (2 * p0 - 5 * p1 + 4 * p2 - p3) * t ** 2
                  + (-p0 + 3 * p1 - 3 * p2 + p3) * t ** 3)
