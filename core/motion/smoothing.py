"""Post-processing of generated poses: drop outlier frames, then fit a cubic smoothing
spline per joint coordinate over overlapping windows (method_facts.md).

Two interchangeable solvers: a numpy Reinsch solver (the default: it fits all joint
coordinates of a window in one solve and runs in Blender, which has numpy only) and
scipy's make_smoothing_spline (the reference, ~90x slower here: one fit per coordinate).
Both minimise sum (y - f)^2 + lam * int f''^2 and agree to well under 1e-3.
"""

import numpy as np

WINDOW = 60
OVERLAP = 20
OUTLIER_Z = 2.0
OUTLIER_MIN_JOINTS = 8
OUTLIER_MIN_RESIDUAL = 0.05  # body units (torso lengths): ignore tiny "outliers" in still poses
CUTOFF_HZ = 6.0


def lam_for_cutoff(cutoff_hz, fps):
    """Smoothing weight (time in seconds) whose half-power frequency is `cutoff_hz`.
    The fit minimises sum_i (y_i - f(t_i))^2 + lam * int f''^2 dt; with samples every
    h = 1/fps seconds the sum is ~ (1/h) int (y - f)^2 dt, so the amplitude response is
    about 1 / (1 + lam h (2 pi f)^4), and half power (amplitude 1/sqrt 2) at the cutoff
    needs lam h (2 pi cutoff)^4 = sqrt 2 - 1. (Leaving out h, as this did until
    2026-12, put the half-power point at ~13 Hz for 24 fps: hardly any smoothing.)"""
    return (np.sqrt(2.0) - 1.0) * float(fps) * (2.0 * np.pi * cutoff_hz) ** -4


def outlier_frames(poses):
    """Frames where at least OUTLIER_MIN_JOINTS joints jump away from the midpoint of
    their neighbours by more than OUTLIER_Z robust standard deviations. poses (T, J, D)."""
    n = len(poses)
    flags = np.zeros(n, dtype=bool)
    if n < 5:
        return flags
    residual = np.linalg.norm(poses[1:-1] - 0.5 * (poses[:-2] + poses[2:]), axis=-1)  # (T-2, J)
    median = np.median(residual, axis=0)
    mad = 1.4826 * np.median(np.abs(residual - median), axis=0)
    z = (residual - median) / np.maximum(mad, 1e-9)
    jumps = (z > OUTLIER_Z) & (residual > OUTLIER_MIN_RESIDUAL)
    flags[1:-1] = jumps.sum(axis=1) >= OUTLIER_MIN_JOINTS
    return flags


def _reinsch(x, y, lam):
    """Natural cubic smoothing spline at knots x for the columns of y (n, m): returns
    fitted values g (n, m) and second derivatives gamma (n, m) (zero at both ends)."""
    n = len(x)
    h = np.diff(x)
    q = np.zeros((n, n - 2))
    r = np.zeros((n - 2, n - 2))
    for j in range(1, n - 1):
        q[j - 1, j - 1] = 1.0 / h[j - 1]
        q[j, j - 1] = -1.0 / h[j - 1] - 1.0 / h[j]
        q[j + 1, j - 1] = 1.0 / h[j]
        r[j - 1, j - 1] = (h[j - 1] + h[j]) / 3.0
        if j < n - 2:
            r[j - 1, j] = r[j, j - 1] = h[j] / 6.0
    gamma_inner = np.linalg.solve(r + lam * q.T @ q, q.T @ y)
    g = y - lam * q @ gamma_inner
    gamma = np.zeros_like(g)
    gamma[1:-1] = gamma_inner
    return g, gamma


def _evaluate(x, g, gamma, t):
    """Evaluate the natural cubic spline (values g, second derivatives gamma at knots x)
    at times t; linear outside the knots."""
    i = np.clip(np.searchsorted(x, t, side="right") - 1, 0, len(x) - 2)
    x0, x1 = x[i], x[i + 1]
    h = (x1 - x0)[:, None]
    a = (t - x0)[:, None]
    b = (x1 - t)[:, None]
    value = (a * g[i + 1] + b * g[i]) / h
    inside = ((t >= x[0]) & (t <= x[-1]))[:, None]
    curve = a * b * ((1.0 + a / h) * gamma[i + 1] + (1.0 + b / h) * gamma[i]) / 6.0
    return value - np.where(inside, curve, 0.0)


def _fit_numpy(x, y, lam, t):
    g, gamma = _reinsch(x, y, lam)
    return _evaluate(x, g, gamma, t)


def _fit_scipy(x, y, lam, t):
    from scipy.interpolate import make_smoothing_spline

    return np.stack([make_smoothing_spline(x, y[:, k], lam=lam)(t) for k in range(y.shape[1])], axis=1)


def smooth_window(poses, fps, cutoff_hz=CUTOFF_HZ, backend="numpy"):
    """Smooth one window (T, J, D): outlier frames are left out of the fit and filled in
    by the spline."""
    t_count = len(poses)
    flat = poses.reshape(t_count, -1).astype(np.float64)
    keep = ~outlier_frames(poses)
    if keep.sum() < 4:
        return poses.copy()
    times = np.arange(t_count) / float(fps)
    fit = _fit_scipy if backend == "scipy" else _fit_numpy
    smoothed = fit(times[keep], flat[keep], lam_for_cutoff(cutoff_hz, fps), times)
    return smoothed.reshape(poses.shape).astype(poses.dtype)


def _window_starts(n, window, overlap):
    if n <= window:
        return [0]
    step = window - overlap
    starts = list(range(0, n - window, step))
    starts.append(n - window)
    return starts


def smooth_poses(poses, fps, cutoff_hz=CUTOFF_HZ, backend="numpy", window=WINDOW, overlap=OVERLAP):
    """Smooth a whole sequence (T, J, D) window by window, cross-fading the overlaps."""
    poses = np.asarray(poses)
    n = len(poses)
    out = np.zeros(poses.shape, dtype=np.float64)
    weight = np.zeros(n, dtype=np.float64)
    for start in _window_starts(n, window, overlap):
        end = min(n, start + window)
        piece = smooth_window(poses[start:end], fps, cutoff_hz, backend)
        length = end - start
        ramp = np.ones(length)
        fade = min(overlap, length // 2)
        if fade and start > 0:
            ramp[:fade] = np.linspace(0.0, 1.0, fade + 2)[1:-1]
        if fade and end < n:
            ramp[-fade:] = np.linspace(1.0, 0.0, fade + 2)[1:-1]
        out[start:end] += piece * ramp[:, None, None]
        weight[start:end] += ramp
    return (out / weight[:, None, None]).astype(poses.dtype)
