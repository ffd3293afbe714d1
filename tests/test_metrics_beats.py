"""Beat alignment on motions built so their speed minima sit where we want them."""

import numpy as np
import pytest

from core.errors import DanceError
from core.metrics.beats import (
    beat_alignment,
    beat_alignment_report,
    chance_alignment,
    half_beat_shifted,
    kinematic_beats,
    motion_beat_frames,
    motion_beats,
    music_beats_from_audio,
    on_beat_share,
)

FPS = 60.0
PERIOD = 0.5  # 120 BPM
FIRST_BEAT = 0.25
DURATION = 12.0


def pulsing(offset=0.0, frames=int(DURATION * FPS)):
    """Every joint travels with speed (1 - cos(2 pi (t - b0) / P)): zero, i.e. a speed
    minimum, exactly at each beat b0 + k P (shifted by `offset` seconds)."""
    t = np.arange(frames) / FPS
    phase = 2 * np.pi * (t - FIRST_BEAT - offset) / PERIOD
    x = (t - FIRST_BEAT - offset) - PERIOD * np.sin(phase) / (2 * np.pi)
    poses = np.zeros((frames, 25, 2))
    poses[:, :, 0] = x[:, None]
    poses[:, :, 1] = np.linspace(0, 1, 25)[None, :]
    return poses


MUSIC = np.arange(FIRST_BEAT, DURATION, PERIOD)


def test_kinematic_beats_are_the_speed_minima():
    beats = kinematic_beats(pulsing(), FPS)
    assert len(beats) >= len(MUSIC) - 2
    assert np.max(np.abs(beats - np.round((beats - FIRST_BEAT) / PERIOD) * PERIOD - FIRST_BEAT)) < 1.5 / FPS


def test_on_beat_motion_scores_near_one_and_shifted_lower():
    on = beat_alignment(MUSIC, kinematic_beats(pulsing(), FPS))
    off = beat_alignment(MUSIC, kinematic_beats(pulsing(offset=PERIOD / 4), FPS))
    assert on["music"] > 0.99 and on["motion"] > 0.99
    assert off["music"] < 0.2 and off["motion"] < 0.2
    slightly = beat_alignment(MUSIC, kinematic_beats(pulsing(offset=0.04), FPS))
    assert off["music"] < slightly["music"] < on["music"]


def test_chance_level_is_below_an_on_beat_dance_and_seeded():
    motion = kinematic_beats(pulsing(), FPS)
    a = chance_alignment(MUSIC, motion, DURATION, seed=7)
    b = chance_alignment(MUSIC, motion, DURATION, seed=7)
    assert a == b
    assert a["music"] < 0.6


def test_report_has_both_averages_and_chance():
    report = beat_alignment_report(MUSIC, pulsing(), FPS, seed=0)
    for key in ("music_average", "motion_average", "chance_music_average", "chance_motion_average"):
        assert 0.0 <= report[key] <= 1.0
    assert report["music_average"] > report["chance_music_average"]
    with pytest.raises(DanceError, match="no music beats"):
        beat_alignment_report([100.0], pulsing(), FPS, seed=0)


def test_beats_from_audio_of_a_click_track():
    pytest.importorskip("core.music.tempo")
    rate = 16000
    samples = np.zeros(rate * 10, dtype=np.float32)
    click = (np.hanning(160) * np.sin(np.arange(160) * 0.9)).astype(np.float32)
    for t in np.arange(0.5, 9.5, 0.5):
        i = int(t * rate)
        samples[i:i + 160] += click
    beats = music_beats_from_audio(samples, rate)
    assert len(beats) >= 10
    assert np.median(np.diff(beats)) == pytest.approx(0.5, abs=0.05)


def dipping(dips, depths, frames=480, fps=24.0, width=0.07):
    """Speed 1 - depth_k at each dip time d_k (Gaussian dips), steady in between."""
    t = np.arange(frames) / fps
    speed = 1.0 - sum(a * np.exp(-0.5 * ((t - d) / width) ** 2) for d, a in zip(dips, depths))
    x = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) / fps)])
    poses = np.zeros((frames, 25, 2))
    poses[:, :, 0] = x[:, None]
    poses[:, :, 1] = np.linspace(0, 1, 25)[None, :]
    return poses


def test_motion_beats_are_the_deep_dips_only():
    dips = [2.0, 5.0, 9.0, 13.5]
    poses = dipping(dips, [0.8, 0.1, 0.6, 0.05])  # two clear accents, two wobbles
    beats = motion_beats(poses, 24.0)
    np.testing.assert_allclose(beats, [2.0, 9.0], atol=1.01 / 24)
    frames, depth = motion_beat_frames(poses, 24.0)
    assert np.array_equal(frames, np.round(beats * 24).astype(int))
    assert np.all(depth > 0.2) and depth[0] > depth[1]
    assert len(motion_beats(np.zeros((100, 25, 2)), 24.0)) == 0  # standing still: no accents


def test_on_beat_share_counts_within_one_frame():
    fps = 24.0
    music = np.arange(0.5, 10.0, 0.5)
    motion = np.array([0.5, 1.0 + 1 / fps, 1.5 + 1.5 / fps, 2.25, 3.0 - 0.9 / fps])
    assert on_beat_share(motion, music, fps) == pytest.approx(3 / 5)
    assert on_beat_share([], music, fps) == 0.0 and on_beat_share(motion, [], fps) == 0.0
    half = half_beat_shifted(music)
    np.testing.assert_allclose(half[:3], [0.75, 1.25, 1.75])
    assert len(half) == len(music)
    assert on_beat_share([2.25], half, fps) == 1.0
