"""Gaussian-process latent noise (paper sec. 3.2) with a fixed time axis.

Training draws 4 latent steps at 4 evenly spaced times on [0, 1000], so neighbouring
steps are STEP_SPACING apart. The original stretched the same [0, 1000] over a whole
song at inference, making neighbours far more correlated than in training. Here a
step is always STEP_SPACING long, for a clip or a 10-minute song alike, and the noise
is one stationary process over the whole song (no independent pieces, no seams).

Sampling is linear in length: the first ORDER steps come from the exact joint
Gaussian, every later step from the exact conditional given the ORDER steps before it.
Every run of ORDER+1 = 4 consecutive steps therefore has exactly the training
distribution; lags past 3 are below 4e-6 correlation even at the longest length scale.
"""

import numpy as np

TRAIN_STEPS = 4
TRAIN_SPAN = 1000.0
STEP_SPACING = TRAIN_SPAN / (TRAIN_STEPS - 1)
SIGMA = 200.0
ORDER = TRAIN_STEPS - 1
_JITTER = 1e-9


def length_scales(channels, sigma=SIGMA):
    """Channel i has length scale (i + 1) * sigma / channels (paper: sigma * c_i / C)."""
    return (np.arange(channels, dtype=np.float64) + 1.0) * sigma / channels


def rbf_correlation(lag_steps, scales):
    """Kernel value between steps `lag_steps` apart, for each channel: (C, len(lags))."""
    lag = np.asarray(lag_steps, dtype=np.float64)[None, :] * STEP_SPACING
    return np.exp(-(lag ** 2) / (2.0 * scales[:, None] ** 2))


def _ar_coefficients(scales):
    """Per channel: coefficients on the previous ORDER steps and the innovation std."""
    lags = np.arange(ORDER + 1)
    corr = rbf_correlation(lags, scales)  # (C, ORDER+1)
    idx = np.abs(lags[:ORDER, None] - lags[None, :ORDER])
    past = corr[:, idx] + _JITTER * np.eye(ORDER)  # (C, ORDER, ORDER), oldest first
    cross = corr[:, ORDER - np.arange(ORDER)]  # corr between each past step and the new one
    coef = np.linalg.solve(past, cross[..., None])[..., 0]
    var = 1.0 - np.einsum("ck,ck->c", coef, cross)
    return coef, np.sqrt(np.clip(var, 0.0, None)), past


def sample_gp_noise(num_steps, channels=512, rng=None, batch=None):
    """Noise of shape (channels, num_steps), or (batch, channels, num_steps) if `batch`.

    `rng` is a numpy Generator or an int seed; the same seed gives the same noise."""
    if num_steps < 1:
        raise ValueError("need at least one latent step")
    if not isinstance(rng, np.random.Generator):
        rng = np.random.default_rng(rng)
    shape_batch = 1 if batch is None else int(batch)
    scales = length_scales(channels)
    coef, innovation_std, past = _ar_coefficients(scales)
    eps = rng.standard_normal((shape_batch, channels, num_steps))
    out = np.empty_like(eps)
    head = min(ORDER, num_steps)
    chol = np.linalg.cholesky(past[:, :head, :head])  # (C, head, head)
    out[:, :, :head] = np.einsum("cij,bcj->bci", chol, eps[:, :, :head])
    for t in range(ORDER, num_steps):
        mean = np.einsum("ck,bck->bc", coef, out[:, :, t - ORDER:t])
        out[:, :, t] = mean + innovation_std * eps[:, :, t]
    out = out.astype(np.float32)
    return out[0] if batch is None else out
