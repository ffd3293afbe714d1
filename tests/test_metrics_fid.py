"""FID, shrinkage, kinetic features and diversity on constructed feature sets."""

import numpy as np
import pytest

from core.errors import DanceError
from core.metrics.diversity import diversity, multimodality
from core.metrics.frechet import fid, frechet_distance, gaussian_stats, ledoit_wolf_shrinkage
from core.metrics.kinetic import kinetic_features, kinetic_fid


def test_identical_sets_give_zero():
    x = np.random.default_rng(0).normal(size=(300, 16))
    assert fid(x, x) == pytest.approx(0.0, abs=1e-8)
    assert fid(x, x, shrinkage="auto") == pytest.approx(0.0, abs=1e-8)


def test_known_gaussians():
    # diagonal covariances: FID = |dmu|^2 + sum (sqrt(a) - sqrt(b))^2
    mu_a, mu_b = np.zeros(3), np.array([1.0, 2.0, 0.0])
    a, b = np.array([1.0, 4.0, 9.0]), np.array([4.0, 4.0, 1.0])
    expected = 5.0 + (1 - 2) ** 2 + 0 + (3 - 1) ** 2
    assert frechet_distance(mu_a, np.diag(a), mu_b, np.diag(b)) == pytest.approx(expected, rel=1e-9)


def test_grows_with_the_shift_between_sets():
    rng = np.random.default_rng(1)
    real = rng.normal(size=(400, 8))
    near = rng.normal(size=(400, 8)) + 0.2
    far = rng.normal(size=(400, 8)) + 1.0
    assert fid(real, near) < fid(real, far)
    assert fid(real, far) == pytest.approx(8.0, rel=0.15)  # |dmu|^2 = 8, covariances equal


def test_shrinkage_helps_small_sets():
    # fewer samples than dimensions: the sample covariance is rank deficient and FID
    # between two draws of the same distribution is inflated; shrinkage reduces it
    rng = np.random.default_rng(2)
    a, b = rng.normal(size=(30, 64)), rng.normal(size=(30, 64))
    assert 0.0 < ledoit_wolf_shrinkage(a) <= 1.0
    assert fid(a, b, shrinkage="auto") < fid(a, b)
    _, cov = gaussian_stats(a, shrinkage=1.0)
    assert np.allclose(cov, np.eye(64) * np.trace(np.cov(a, rowvar=False)) / 64)


def test_bad_features_are_reported():
    with pytest.raises(DanceError, match="at least 2"):
        fid(np.zeros((1, 4)), np.zeros((5, 4)))
    with pytest.raises(DanceError, match="dimensions"):
        fid(np.ones((5, 4)) * np.arange(4), np.ones((5, 3)))
    with pytest.raises(DanceError, match="shrinkage"):
        fid(np.eye(4), np.eye(4), shrinkage=2.0)


def _moving(speed, frames=60, fps=30.0):
    t = np.arange(frames) / fps
    poses = np.zeros((frames, 25, 2))
    poses[:, :, 0] = speed * t[:, None]
    return poses


def test_kinetic_features_of_constant_motion():
    f = kinetic_features(_moving(2.0), 30.0)
    assert f.shape == (75,)
    assert np.allclose(f[:25], 0.5 * 2.0 ** 2)  # horizontal kinetic energy
    assert np.allclose(f[25:50], 0.0)  # no vertical motion
    assert np.allclose(f[50:], 0.0, atol=1e-9)  # no acceleration


def test_kinetic_fid_separates_fast_from_similar_motion():
    rng = np.random.default_rng(3)

    def clips(scale, n):
        out = []
        for _ in range(n):
            poses = np.cumsum(rng.normal(scale=scale, size=(64, 25, 2)), axis=0)
            out.append(kinetic_features(poses, 30.0))
        return np.array(out)

    real, similar, fast = clips(0.02, 40), clips(0.02, 40), clips(0.06, 40)
    assert kinetic_fid(real, real) == pytest.approx(0.0, abs=1e-8)
    assert kinetic_fid(real, similar) < kinetic_fid(real, fast)


def test_diversity_and_multimodality_known_distances():
    assert diversity(np.array([[0.0, 0.0], [3.0, 4.0]])) == pytest.approx(5.0)
    square = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    assert diversity(square) == pytest.approx((4 * 1.0 + 2 * np.sqrt(2)) / 6)
    groups = [np.array([[0.0], [2.0]]), np.array([[5.0], [5.0], [5.0]]), np.array([[9.0]])]
    assert multimodality(groups) == pytest.approx((2.0 + 0.0) / 2)
    with pytest.raises(DanceError, match="seed"):
        multimodality([np.zeros((1, 3))])
