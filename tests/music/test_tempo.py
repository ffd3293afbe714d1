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


def classifier_beats(env, fps):
    """Beat frames as the style classifier finds them (fixed tempo, tempo_from_envelope)."""
    return tempo.track_beats(env, fps, tempo.tempo_from_envelope(env, fps)[0])


def test_beat_profile_finds_the_offbeat():
    on, _ = click_track(100, 15, noise=0.001)
    off, _ = click_track(100, 15, first=0.5 + 0.3, noise=0.0, seed=1)  # clicks half a beat later
    x = on + 0.6 * off
    env, fps = tempo.onset_envelope(x, RATE)
    prof = tempo.beat_profile(env, classifier_beats(env, fps))
    assert prof.shape == (tempo.BEAT_PROFILE_POSITIONS,) and abs(prof.sum() - 1) < 1e-5
    assert set(np.argsort(prof)[-2:]) == {0, 4}
    plain_env = tempo.onset_envelope(on, RATE)[0]
    plain = tempo.beat_profile(plain_env, classifier_beats(plain_env, fps))
    assert prof[4] > 3 * plain[4]


def tempo_change_clicks(bpm1, bpm2, seconds, change, rate=RATE, seed=0):
    """Clicks at bpm1 until `change` s, then at bpm2; returns (samples, click times)."""
    x = np.random.default_rng(seed).normal(0, 0.003, int(seconds * rate)).astype(np.float32)
    t = np.arange(int(0.02 * rate)) / rate
    times, b = [], 0.5
    while b < seconds - 0.1:
        times.append(b)
        b += 60.0 / (bpm1 if b < change else bpm2)
    for b in times:
        i = int(b * rate)
        seg = 0.6 * np.sin(2 * np.pi * 1000 * t) * np.exp(-t * 200)
        x[i:i + len(seg)] += seg[:len(x) - i].astype(np.float32)
    return x, np.array(times)


@pytest.mark.parametrize("bpm", [180, 190, 210])
def test_fast_click_is_not_read_at_half_tempo(bpm):
    """The octave error: a 190 BPM click used to read 95 (the prior prefers ~120)."""
    x, truth = click_track(bpm, 20)
    info = tempo.estimate_beats(x, RATE)
    assert abs(info.tempo_bpm - bpm) / bpm < 0.02
    assert len(info.beat_times) == len(truth)
    assert np.abs(info.beat_times[:, None] - truth[None]).min(axis=1).max() < 0.03


def test_tempo_change_mid_song_is_followed():
    x, truth = tempo_change_clicks(100, 130, 24, change=12)
    info = tempo.estimate_beats(x, RATE)
    err = np.abs(truth[:, None] - info.beat_times[None]).min(axis=1)
    assert (err < 0.03).mean() > 0.95  # nearly every click has a beat, in both halves
    assert len(info.beat_times) <= len(truth) + 1
    curve = info.extra["tempo_curve"]
    early, late = curve[curve[:, 0] < 8, 1], curve[curve[:, 0] > 16, 1]
    assert np.all(np.abs(early - 100) < 4) and np.all(np.abs(late - 130) < 5)


@pytest.mark.parametrize("bpm,meter", [(96, 3), (120, 4)])
def test_downbeats_are_the_accented_clicks(bpm, meter):
    x, truth = click_track(bpm, 24, meter=meter)
    info = tempo.estimate_beats(x, RATE)
    down = info.extra["downbeats"]
    assert len(down) >= len(truth) // meter - 1
    assert np.abs(down[:, None] - truth[0::meter][None]).min(axis=1).max() < 0.03


def test_half_second_song_and_silence():
    x, _ = click_track(120, 0.5)
    info = tempo.estimate_beats(x, RATE)  # too short for a tempo: no error, at most a beat or two
    assert len(info.beat_times) <= 2
    silent = tempo.estimate_beats(np.zeros(RATE * 3, np.float32), RATE)
    assert len(silent.beat_times) == 0 and len(silent.extra["downbeats"]) == 0
