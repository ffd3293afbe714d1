"""Beat sync: the time warp that moves a dance's motion beats onto the music's beats."""

import os
import subprocess
import sys

import numpy as np
import pytest
import soundfile

from core.metrics.beats import half_beat_shifted, motion_beats, on_beat_share
from core.motion import beat_sync as bs
from core.motion.generate import generate_dance
from core.motion.runtime import GeneratorRuntime
from core.music.beats import track
from core.music.timeline import Segment, single_style
from core.paths import DEFAULT_GENERATOR

RATE = 16000
FPS = 24.0
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def clicks(bpm_parts, seconds, first=0.5):
    """Click track for [(bpm, until_s), ...]; returns (samples, click times)."""
    x = np.random.default_rng(0).normal(0, 0.003, int(seconds * RATE)).astype(np.float32)
    t = np.arange(int(0.02 * RATE)) / RATE
    times, b = [], first
    for bpm, until in bpm_parts:
        while b < min(until, seconds - 0.1):
            times.append(b)
            b += 60.0 / bpm
    for b in times:
        i = int(b * RATE)
        seg = 0.6 * np.sin(2 * np.pi * 1000 * t) * np.exp(-t * 200)
        x[i:i + len(seg)] += seg[:len(x) - i].astype(np.float32)
    return x, np.array(times)


def dipping_motion(dips, seconds, fps=FPS, width=0.07):
    """Poses whose every joint travels at speed 1 - 0.9 sum_k exp(-(t - d_k)^2 / 2 w^2):
    a motion beat at each d_k (seconds), steady motion in between."""
    t = np.arange(int(round(seconds * fps)) + 1) / fps
    speed = 1.0 - 0.9 * sum(np.exp(-0.5 * ((t - d) / width) ** 2) for d in dips)
    x = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) / fps)])
    poses = np.zeros((len(t), 25, 2))
    poses[:, :, 0] = x[:, None]
    poses[:, :, 1] = np.linspace(0.0, 1.0, 25)[None, :]
    return poses


def irregular_dips(seconds, seed, mean_gap=0.9):
    rng = np.random.default_rng(seed)
    gaps = rng.uniform(0.6 * mean_gap, 1.4 * mean_gap, int(seconds / mean_gap) + 2)
    dips = 0.4 + np.cumsum(gaps)
    return dips[dips < seconds - 0.4]


@pytest.fixture(scope="module")
def shipped():
    return GeneratorRuntime.load(DEFAULT_GENERATOR)


def test_motion_beats_land_on_a_click_track(shipped):
    """The user's view: a 120 BPM click, the shipped generator, sync on: most motion beats
    sit within a frame of a click (chance about a quarter), and far more than without. Over
    three dances: one dance's share swings with its seed (pop, seeds 0-9: 0.47-0.71)."""
    x, truth = clicks([(120, 99)], 16.0)
    beats = track(x, RATE)
    seg = single_style(16.0, "pop")
    shares = {"on": [], "off": [], "half a beat off": []}
    for seed in (1, 2, 3):
        on = generate_dance(shipped, 16.0, seed, seg, fps=FPS, beats=beats)
        off = generate_dance(shipped, 16.0, seed, seg, fps=FPS, beats=beats, beat_sync=False)
        shares["on"].append(on_beat_share(motion_beats(on.poses, FPS), truth, FPS))
        shares["off"].append(on_beat_share(motion_beats(off.poses, FPS), truth, FPS))
        shares["half a beat off"].append(on_beat_share(motion_beats(on.poses, FPS), half_beat_shifted(truth), FPS))
        np.testing.assert_allclose(on.beats, beats.beat_times)
    share = {k: float(np.mean(v)) for k, v in shares.items()}
    assert share["on"] >= 0.5 and share["on"] > share["off"] + 0.2
    assert share["half a beat off"] < 0.3


def test_tempo_change_mid_song():
    x, truth = clicks([(100, 8.0), (132, 99)], 16.0)
    beats = track(x, RATE)
    assert np.abs(beats.beat_times[:, None] - truth[None]).min(axis=1).max() < 0.03
    poses = dipping_motion(irregular_dips(16.0, seed=1), 16.0)
    out, report = bs.sync_poses(poses, FPS, 384, FPS, 16.0, beats.beat_times)
    assert report.applied
    moved = motion_beats(out, FPS)
    before, after = moved[moved < 7.5], moved[moved > 8.5]
    assert on_beat_share(before, truth, FPS) >= 0.55 and on_beat_share(after, truth, FPS) >= 0.55
    assert on_beat_share(motion_beats(poses, FPS), truth, FPS) < 0.3


def test_silence_leaves_the_dance_as_generated_with_a_warning(shipped):
    beats = track(np.zeros(RATE * 6, np.float32), RATE)
    assert len(beats.beat_times) == 0
    seg = single_style(6.0, "ballet")
    synced = generate_dance(shipped, 6.0, 0, seg, beats=beats)
    plain = generate_dance(shipped, 6.0, 0, seg)
    assert np.array_equal(synced.poses, plain.poses)
    assert not synced.sync.applied and "no music beats" in synced.sync.warnings[0]


@pytest.mark.parametrize("beats", [[], [0.1], [0.1, 0.35], [0.05, 0.25, 0.45]])
def test_half_second_song(shipped, beats):
    dance = generate_dance(shipped, 0.5, 2, single_style(0.5, "salsa"), fps=FPS, beats=np.array(beats))
    assert dance.poses.shape == (12, 25, 2) and np.isfinite(dance.poses).all()


@pytest.mark.parametrize("seed,bpm", [(0, 120), (1, 90), (2, 180), (3, 150), (4, 70)])
def test_rate_bounds_never_exceeded_and_no_frame_dropped_or_repeated(seed, bpm):
    seconds = 20.0
    beats = np.arange(0.3, seconds, 60.0 / bpm)
    poses = dipping_motion(irregular_dips(seconds, seed, mean_gap=0.5 + 0.2 * seed), seconds)
    warp, report = bs.plan_warp(poses, FPS, seconds, beats, FPS, boundaries=[7.0, 13.0])
    assert report.applied and report.assigned > 0
    fine = np.linspace(0.0, seconds, 40001)
    rate = warp.rate(fine)
    lo, hi = bs.RATE_BOUNDS
    assert rate.min() >= lo - 1e-9 and rate.max() <= hi + 1e-9
    window = int(40000 / seconds * 60.0 / bpm)
    view = np.lib.stride_tricks.sliding_window_view(rate, window)
    assert (view.max(axis=1) - view.min(axis=1)).max() <= bs.MAX_RATE_STEP + 1e-6  # no visible speed jump
    src = warp.source_time(np.arange(int(seconds * FPS)) / FPS)
    steps = np.diff(src) * FPS
    assert steps.min() >= lo - 1e-9 and steps.max() <= hi + 1e-9  # every frame its own, later source time


def test_exact_length_and_style_boundaries_kept(shipped):
    segs = [Segment(0.0, 6.0, "ballet"), Segment(6.0, 14.3, "salsa")]
    beats = np.arange(0.41, 14.3, 0.5)
    plain = generate_dance(shipped, 14.3, 1, segs, fps=30)
    dance = generate_dance(shipped, 14.3, 1, segs, fps=30, beats=beats)
    assert dance.poses.shape == plain.poses.shape == (429, 25, 2)
    assert np.array_equal(dance.styles, plain.styles)
    assert dance.sync.applied
    src = generate_dance(shipped, 14.3, 1, segs, fps=24.0, beats=beats, beat_sync=False).poses
    warp, _ = bs.plan_warp(src, 24.0, 14.3, beats, 30.0, boundaries=[6.0])
    np.testing.assert_allclose(warp.source_time([0.0, 6.0, 14.3]), [0.0, 6.0, 14.3], atol=1e-12)
    # frames at the fixed points are the unsynchronised ones (before the feet are planted:
    # that runs on the frames that ship, whose pace the warp changed around them)
    loose, loose_plain = (generate_dance(shipped, 14.3, 1, segs, fps=30, beats=b, foot_lock=False) for b in (beats, None))
    np.testing.assert_allclose(loose.poses[[0, 180]], loose_plain.poses[[0, 180]], atol=1e-5)


def test_same_seed_same_dance(shipped):
    beats = np.arange(0.5, 10.0, 0.5)
    seg = single_style(10.0, "pop")
    a = generate_dance(shipped, 10.0, 4, seg, beats=beats)
    b = generate_dance(shipped, 10.0, 4, seg, beats=beats)
    c = generate_dance(shipped, 10.0, 5, seg, beats=beats)
    assert np.array_equal(a.poses, b.poses)
    assert np.abs(a.poses - c.poses).mean() > 1e-3


def test_warp_goes_through_its_knots_and_sampling_is_exact_on_frames():
    t = np.array([0.0, 1.0, 2.1, 3.0, 4.0])
    s = np.array([0.0, 1.1, 2.0, 3.05, 4.0])
    warp = bs.Warp(t, s, bs.pchip_slopes(t, s))
    np.testing.assert_allclose(warp.source_time(t), s, atol=1e-12)
    fine = np.linspace(0, 4, 4001)
    assert np.all(np.diff(warp.source_time(fine)) > 0)
    # the rate is continuous and flat at the knots (a motion beat on a knot keeps its shape)
    eps = 1e-6
    np.testing.assert_allclose(warp.rate(t[1:-1] - eps), warp.rate(t[1:-1] + eps), atol=1e-4)
    np.testing.assert_allclose(warp.rate(t[1:-1] - eps), warp.rate(t[1:-1] - 2 * eps), atol=1e-4)
    poses = np.random.default_rng(0).normal(size=(10, 25, 2))
    np.testing.assert_array_equal(bs.sample_poses(poses, 24.0, np.arange(10) / 24.0), poses)


def test_cli_beat_sync_on_off_and_beats_in_the_file(tmp_path):
    x, truth = clicks([(120, 99)], 4.0)
    song = tmp_path / "clicks.wav"
    soundfile.write(song, x, RATE)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    outs = {}
    for mode in ("on", "off"):
        out = tmp_path / f"{mode}.npz"
        r = subprocess.run([sys.executable, "-m", "core", "generate", str(song), "--out", str(out), "--style", "pop",
                            "--beat-sync", mode], cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        assert ("beat sync off" in r.stdout) == (mode == "off")
        with np.load(out) as d:
            outs[mode] = (d["poses"].copy(), d["beats"].copy())
    assert outs["on"][0].shape == outs["off"][0].shape == (96, 25, 2)
    assert np.abs(outs["on"][0] - outs["off"][0]).max() > 1e-3
    assert np.abs(outs["on"][1][:, None] - truth[None]).min(axis=1).max() < 0.03


def test_planted_feet_stay_planted_in_the_synced_frames_that_ship(shipped):
    """The user's view: the shipped generator on a 120 BPM song, synced to its beats (the
    warp plays stretches up to 1.25 x as fast): feet on the floor do not slide. Planting
    the feet before the warp left ballet's sliding on 1.7 % of its floor frames."""
    from core.cli.bench import synth_song
    from core.metrics.feet import foot_skating_2d

    beats = track(synth_song(20.0, RATE, seed=0), RATE)
    for style in ("ballet", "salsa"):
        feet = [foot_skating_2d(generate_dance(shipped, 20.0, seed, single_style(20.0, style), fps=FPS, beats=beats).poses,
                                FPS) for seed in range(8)]
        floor = sum(f["contact_frames"] for f in feet)
        assert floor > 200, style
        assert sum(f["skating_frames"] for f in feet) <= 0.01 * floor, style
