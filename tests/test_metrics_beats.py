"""Beat alignment on motions built so their speed minima sit where we want them."""

import numpy as np
import pytest

from core.errors import DanceError
from core.metrics.beats import (
    beat_alignment,
    beat_alignment_report,
    chance_alignment,
    kinematic_beats,
    music_beats_from_audio,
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
