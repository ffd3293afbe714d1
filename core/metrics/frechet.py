"""Frechet distance between Gaussians fitted to two feature sets:
FID = |mu_a - mu_b|^2 + Tr(S_a + S_b - 2 (S_a S_b)^(1/2)).

Tr((S_a S_b)^(1/2)) is computed as the sum of square roots of the eigenvalues of the
symmetric matrix S_a^(1/2) S_b S_a^(1/2), which has the same spectrum and stays real
and stable for the rank-deficient covariances small sets give."""

import numpy as np

from ..errors import DanceError


def _features(features, name):
    arr = np.asarray(features, dtype=np.float64)
    if arr.ndim != 2:
        raise DanceError(f"{name}: expected a (count, dims) feature array, got shape {arr.shape}")
    if arr.shape[0] < 2:
        raise DanceError(f"{name}: needs at least 2 samples to estimate a covariance, got {arr.shape[0]}")
    if not np.isfinite(arr).all():
        raise DanceError(f"{name}: features contain NaN or infinite values")
    return arr


def ledoit_wolf_shrinkage(features):
    """Ledoit-Wolf (2004) optimal weight of the scaled identity target."""
    x = features - features.mean(axis=0)
    n, d = x.shape
    cov = x.T @ x / n
    mu = np.trace(cov) / d
    delta = np.sum((cov - mu * np.eye(d)) ** 2) / d
    x2 = x ** 2
    beta = (np.sum(x2.T @ x2) / n - np.sum(cov ** 2)) / (d * n)
    if delta <= 0:
        return 0.0
    return float(np.clip(beta / delta, 0.0, 1.0))


def gaussian_stats(features, shrinkage=0.0, name="features"):
    """Mean and covariance of (count, dims) features. `shrinkage` is a weight in [0, 1]
    pulling the covariance towards (trace/dims) * I, or "auto" for Ledoit-Wolf."""
    x = _features(features, name)
    mu = x.mean(axis=0)
    cov = np.cov(x, rowvar=False).reshape(x.shape[1], x.shape[1])
    if shrinkage == "auto":
        shrinkage = ledoit_wolf_shrinkage(x)
    shrinkage = float(shrinkage)
    if not 0.0 <= shrinkage <= 1.0:
        raise DanceError(f"covariance shrinkage must be in [0, 1] or 'auto', got {shrinkage}")
    if shrinkage > 0:
        d = cov.shape[0]
        cov = (1.0 - shrinkage) * cov + shrinkage * (np.trace(cov) / d) * np.eye(d)
    return mu, cov


def _sqrt_psd(matrix):
    vals, vecs = np.linalg.eigh((matrix + matrix.T) / 2.0)
    return (vecs * np.sqrt(np.clip(vals, 0.0, None))) @ vecs.T


def frechet_distance(mu_a, cov_a, mu_b, cov_b):
    mu_a, mu_b = np.asarray(mu_a, np.float64), np.asarray(mu_b, np.float64)
    cov_a, cov_b = np.asarray(cov_a, np.float64), np.asarray(cov_b, np.float64)
    if mu_a.shape != mu_b.shape or cov_a.shape != cov_b.shape:
        raise DanceError(f"feature sets have different dimensions: {mu_a.shape} vs {mu_b.shape}")
    root_a = _sqrt_psd(cov_a)
    middle = root_a @ cov_b @ root_a
    eig = np.linalg.eigvalsh((middle + middle.T) / 2.0)
    tr_sqrt = np.sum(np.sqrt(np.clip(eig, 0.0, None)))
    diff = mu_a - mu_b
    value = diff @ diff + np.trace(cov_a) + np.trace(cov_b) - 2.0 * tr_sqrt
    return float(max(value, 0.0))


def fid(features_a, features_b, shrinkage=0.0):
    """Frechet distance between two (count, dims) feature sets. When shrinkage is
    "auto", each set gets its own Ledoit-Wolf weight."""
    mu_a, cov_a = gaussian_stats(features_a, shrinkage, "first feature set")
    mu_b, cov_b = gaussian_stats(features_b, shrinkage, "second feature set")
    return frechet_distance(mu_a, cov_a, mu_b, cov_b)
