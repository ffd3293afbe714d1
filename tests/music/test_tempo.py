import numpy as np
import pytest

from core.music import tempo

RATE = 16000


def click_track(bpm, seconds, meter=4, first=0.5, rate=RATE, noise=0.003, seed=0):
    """Clicks at a known tempo, the bar's first beat louder and higher."""
    x = np.random.default_rng(seed).normal(0, noise, int(seconds * rate)).astype(np.float32)
    t = np.arange(int(0.02 * rate)) / rate
    times = np.arange(first, seconds - 0.1, 60.0 / bpm)
    for k, b in enumerate(times):
        i = int(b * rate)
        down = k % meter == 0
        seg = (1.0 if down else 0.4) * np.sin(2 * np.pi * (1500 if down else 800) * t) * np.exp(-t * 200)
        x[i:i + len(seg)] += seg[:len(x) - i].astype(np.float32)
    return x, times


@pytest.mark.parametrize("bpm", [60, 92, 104, 124, 150])
def test_tempo_and_beats_of_click_track(bpm):
    x, truth = click_track(bpm, 20)
    info = tempo.estimate_beats(x, RATE)
    assert abs(info.tempo_bpm - bpm) / bpm < 0.02
    assert len(info.beat_times) == len(truth)
    err = np.abs(info.beat_times[:, None] - truth[None]).min(axis=1)
    assert err.max() < 0.03  # seconds
    assert info.pulse_clarity > 0.5


@pytest.mark.parametrize("bpm,meter", [(90, 3), (150, 3), (104, 4), (124, 4)])
def test_meter_three_vs_four(bpm, meter):
    x, _ = click_track(bpm, 24, meter=meter)
    assert tempo.estimate_beats(x, RATE).meter == meter


def test_other_sample_rate():
    x, truth = click_track(110, 15, rate=44100)
    info = tempo.estimate_beats(x, 44100)
    assert abs(info.tempo_bpm - 110) < 2
    assert np.abs(info.beat_times[:, None] - truth[None]).min(axis=1).max() < 0.03


def test_silence_has_no_beats():
    info = tempo.estimate_beats(np.zeros(RATE * 5, np.float32), RATE)
    assert len(info.beat_times) == 0
    assert info.pulse_clarity == 0.0
    assert np.array_equal(info.beats, info.beat_times)


def test_rhythm_features_fixed_length_and_tempo_sensitive():
    slow, _ = click_track(80, 9)
    fast, _ = click_track(140, 9)
    fs = [tempo.rhythm_features(tempo.onset_envelope(x, RATE)[0]) for x in (slow, fast)]
    assert fs[0].shape == fs[1].shape == (tempo.RHYTHM_FEATURES,)
    assert fs[1][0] > fs[0][0]  # log2 tempo feature


def test_beat_profile_finds_the_offbeat():
    on, _ = click_track(100, 15, noise=0.001)
    off, _ = click_track(100, 15, first=0.5 + 0.3, noise=0.0, seed=1)  # clicks half a beat later
    x = on + 0.6 * off
    env, fps = tempo.onset_envelope(x, RATE)
    info = tempo.estimate_beats(x, RATE)
    prof = tempo.beat_profile(env, np.round(info.beat_times * fps).astype(int))
    assert prof.shape == (tempo.BEAT_PROFILE_POSITIONS,) and abs(prof.sum() - 1) < 1e-5
    assert set(np.argsort(prof)[-2:]) == {0, 4}
    plain = tempo.beat_profile(*tempo.onset_envelope(on, RATE)[:1], np.round(tempo.estimate_beats(on, RATE).beat_times * fps).astype(int))
    assert prof[4] > 3 * plain[4]
