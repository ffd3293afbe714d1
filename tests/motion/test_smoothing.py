import numpy as np
import pytest

from core.motion.smoothing import outlier_frames, smooth_poses


def smooth_motion(frames=180, fps=24.0):
    t = np.arange(frames) / fps
    joints = [np.sin(2 * np.pi * (0.4 + 0.02 * j) * t + j) * (0.3 + 0.02 * j) for j in range(50)]
    return np.stack(joints, axis=1).reshape(frames, 25, 2).astype(np.float32)


def test_smooth_signal_is_left_alone():
    poses = smooth_motion()
    out = smooth_poses(poses, 24.0)
    assert out.shape == poses.shape and out.dtype == poses.dtype
    assert np.abs(out[5:-5] - poses[5:-5]).max() < 0.005
    assert np.abs(out - poses).max() < 0.02  # the natural spline's free ends bend a little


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


def _gain(freq_hz, fps=24.0, frames=240):
    t = np.arange(frames) / fps
    poses = np.zeros((frames, 25, 2), dtype=np.float32)
    poses[:, 4, 1] = 0.2 * np.sin(2 * np.pi * freq_hz * t + 0.3)
    out = smooth_poses(poses, fps)
    middle = slice(40, frames - 40)
    return float(np.std(out[middle, 4, 1]) / np.std(poses[middle, 4, 1]))


def test_the_cutoff_is_where_it_says_dance_tempo_passes_and_jitter_does_not():
    assert abs(_gain(6.0) - 2 ** -0.5) < 0.05  # half power at CUTOFF_HZ
    assert _gain(2.0) > 0.98  # a step every half second is untouched
    assert _gain(8.0) < 0.5 and _gain(11.0) < 0.3  # jitter towards Nyquist is mostly removed
