import numpy as np
import pytest

from core.smoothing import outlier_frames, smooth_poses


def smooth_motion(frames=180, fps=24.0):
    t = np.arange(frames) / fps
    joints = [np.sin(2 * np.pi * (0.4 + 0.02 * j) * t + j) * (0.3 + 0.02 * j) for j in range(50)]
    return np.stack(joints, axis=1).reshape(frames, 25, 2).astype(np.float32)


def test_smooth_signal_is_left_alone():
    poses = smooth_motion()
    out = smooth_poses(poses, 24.0)
    assert out.shape == poses.shape and out.dtype == poses.dtype
    assert np.abs(out - poses).max() < 0.005


def test_injected_spikes_are_removed():
    clean = smooth_motion()
    noisy = clean.copy()
    noisy[50] += 1.0  # whole-frame glitch
    noisy[121, :10] -= 0.8  # ten joints jump
    assert set(np.nonzero(outlier_frames(noisy[40:100]))[0] + 40) >= {50}
    out = smooth_poses(noisy, 24.0)
    assert np.abs(out - clean).max() < 0.05  # spikes of 0.8-1.0 shrink below 0.05
    assert np.abs(out[50] - clean[50]).max() < 0.05


def test_numpy_path_matches_scipy_path():
    rng = np.random.default_rng(0)
    poses = smooth_motion(150) + rng.normal(0, 0.03, (150, 25, 2)).astype(np.float32)
    poses[70] += 0.7
    a = smooth_poses(poses, 24.0, backend="scipy")
    b = smooth_poses(poses, 24.0, backend="numpy")
    assert np.abs(a - b).max() < 1e-3


@pytest.mark.parametrize("frames", [3, 12, 60, 61, 101])
def test_any_length(frames):
    out = smooth_poses(smooth_motion(frames), 24.0)
    assert out.shape == (frames, 25, 2) and np.isfinite(out).all()
