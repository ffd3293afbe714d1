"""The motion-quality check's parts: the independent linear style classifier, the copy
check, and the per-style bounds, on constructed dances whose answers are known."""

import numpy as np
import pytest

from core.metrics.copying import copy_check, nearest_distances, replica_share
from core.metrics.feet import foot_skating_2d
from core.metrics.independent import (
    LinearStyleClassifier,
    mirror_windows,
    orientation_histograms,
    recall_per_style,
)
from core.metrics.quality import format_report, motion_quality, passes, style_row
from core.metrics.real_trials import (
    format_held_out_choices,
    format_real_trials,
    held_out_choices,
    pass_rates,
    score_real_trials,
)

FPS = 24.0
BASE = np.array([
    (0.0, 1.3), (0.0, 1.0), (-0.36, 0.94), (-0.4, 0.4), (-0.44, -0.1), (0.36, 0.94), (0.4, 0.4),
    (0.44, -0.1), (0.0, 0.0), (-0.2, 0.0), (-0.2, -0.9), (-0.2, -1.74), (0.2, 0.0), (0.2, -0.9),
    (0.2, -1.74), (-0.06, 1.38), (0.06, 1.38), (-0.14, 1.34), (0.14, 1.34), (0.24, -1.9),
    (0.32, -1.88), (0.2, -1.84), (-0.24, -1.9), (-0.32, -1.88), (-0.2, -1.84),
])
WRISTS, ELBOWS, KNEES_ANKLES = [4, 7], [3, 6], [10, 11, 13, 14]


def window(style, rng, speed=1.0):
    """style 0 raises the arms overhead and waves; 1 bends the knees in a bounce; 2 sways."""
    t = np.arange(64) / FPS
    phase, amp = rng.uniform(0, 2 * np.pi), rng.uniform(0.8, 1.2)
    w = np.repeat(BASE[None], 64, axis=0).copy()
    if style == 0:
        w[:, WRISTS, 1] += 1.6 + 0.3 * amp * np.sin(2 * np.pi * speed * t + phase)[:, None]
        w[:, ELBOWS, 1] += 0.8
    elif style == 1:
        w[:, KNEES_ANKLES, 0] += 0.3 * amp * np.abs(np.sin(2 * np.pi * speed * t + phase))[:, None]
    else:
        w[:, :, 0] += 0.4 * amp * np.sin(2 * np.pi * 0.5 * speed * t + phase)[:, None]
    return w + rng.normal(scale=0.002, size=w.shape)


def dataset(per_style, seed, speed=1.0):
    rng = np.random.default_rng(seed)
    styles = np.repeat(np.arange(3), per_style)
    return {"windows": np.stack([window(s, rng, speed) for s in styles]), "styles": styles}


def test_orientation_histograms_sum_to_one_per_bone_and_see_a_raised_arm():
    rng = np.random.default_rng(0)
    down, up = orientation_histograms(window(1, rng)), orientation_histograms(window(0, rng))
    assert np.allclose(down.reshape(-1, 8).sum(axis=1), 1.0)
    assert np.abs(down - up).sum() > 1.0


def test_linear_classifier_learns_real_styles_and_mirroring_keeps_the_style():
    train, test = dataset(20, 0), dataset(10, 1)
    model = LinearStyleClassifier(3, FPS).fit(train["windows"], train["styles"])
    recall = recall_per_style(model.predict(test["windows"]), test["styles"], ["a", "b", "c"])
    assert min(recall.values()) >= 0.9
    mirrored = recall_per_style(model.predict(mirror_windows(test["windows"])), test["styles"], ["a", "b", "c"])
    assert min(mirrored.values()) >= 0.9


def test_copy_check_catches_a_generator_that_replays_its_training_clips():
    train, held_out = dataset(20, 0)["windows"], dataset(10, 1)["windows"]
    fresh = dataset(10, 2)["windows"]
    copies = train[:30] + 1e-4
    assert nearest_distances(copies, train).max() < 1e-3
    assert not copy_check(copies, held_out, train)["passes"]
    unseen = copy_check(fresh, held_out, train)  # new dances of the same styles: as far as held-out real ones
    assert unseen["generated_median"] == pytest.approx(unseen["heldout_median"], rel=0.2)
    assert unseen["generated_median"] > 100 * copy_check(copies, held_out, train)["generated_median"]
    trials = np.arange(len(train)) // 6  # windows of a "trial" share a group
    assert replica_share(copies, train, trials)["share"] == 1.0
    assert replica_share(fresh, train, trials)["share"] < 0.2


def test_a_dance_at_half_speed_fails_speed_and_real_motion_passes_its_own_bounds():
    real, other = dataset(16, 0), dataset(16, 1)
    slow = dataset(16, 2, speed=0.5)
    row_real = style_row(other["windows"][:16], real["windows"][:16], dataset(16, 3)["windows"][:16], FPS)
    row_slow = style_row(other["windows"][:16], real["windows"][:16], slow["windows"][:16], FPS)
    assert 0.85 <= row_real["speed"] <= 1.15 and 0.6 <= row_real["jerk"] <= 1.3
    assert row_slow["speed"] < 0.85
    assert passes(row_real, {}, "a")["speed"] and not passes(row_slow, {}, "a")["speed"]


def test_motion_quality_report_without_stgcn():
    train, val, gen = dataset(12, 0), dataset(8, 1), dataset(8, 2)
    report = motion_quality(train, val, gen, ["a", "b", "c"], FPS, stgcn=False, progress=lambda text: None)
    assert set(report["styles"]) == {"a", "b", "c"}
    assert report["classifiers"]["linear"]["real"]["a"] >= 0.9
    assert all(row["passes"]["recognised_linear"] for row in report["styles"].values())
    assert report["styles"]["a"]["kinetic_fid_floor"] > 0


def test_the_skating_ratio_comes_with_its_contact_frame_count():
    train, val, gen = dataset(12, 0), dataset(8, 1), dataset(8, 2)
    report = motion_quality(train, val, gen, ["a", "b", "c"], FPS, stgcn=False, progress=lambda text: None)
    row = report["styles"]["a"]
    mine = gen["windows"][gen["styles"] == 0]
    assert row["contact_frames_generated"] == sum(foot_skating_2d(w, FPS)["contact_frames"] for w in mine)
    assert f"[{row['contact_frames_generated']} fr]" in format_report(report)


def test_the_body_figure_sees_a_smaller_dancer_that_moves_alike():
    real, other = dataset(16, 0)["windows"], dataset(16, 1)["windows"]
    same = style_row(other, real, dataset(16, 2)["windows"], FPS)
    small_dancer = dataset(16, 2)["windows"] * np.array([1.0, 0.6])  # 0.6 x as tall
    small = style_row(other, real, small_dancer, FPS)
    assert all(0.95 < r < 1.05 for r in same["body"].values())
    assert small["body"]["torso"] == pytest.approx(0.6, rel=0.02) and small["body"][small["body_furthest"]] < 0.62
    assert small["body"]["shoulders"] == pytest.approx(1.0, rel=0.05)  # level shoulders keep their width


def test_a_dance_with_long_forearms_or_feet_never_on_the_floor_does_not_pass():
    real, other = dataset(16, 0)["windows"], dataset(16, 1)["windows"]
    dance = dataset(16, 2)["windows"]
    row = style_row(other, real, dance, FPS)
    assert passes(row, {}, "a")["body"] and passes(row, {}, "a")["foot_skating"]
    long_arms = dance.copy()
    for elbow, wrist in ((3, 4), (6, 7)):
        long_arms[:, :, wrist] = long_arms[:, :, elbow] + 2.5 * (long_arms[:, :, wrist] - long_arms[:, :, elbow])
    broken = style_row(other, real, long_arms, FPS)
    assert broken["body"]["forearms"] > 2.0 and not passes(broken, {}, "a")["body"]
    floating = dict(row, contact_frames_generated=0, skating_generated=0.0, contact_frames_real=300,
                    windows_real=16, windows_generated=16)
    assert not passes(floating, {}, "a")["foot_skating"]  # real dancers stood on the floor, this one never did
    assert passes(dict(floating, contact_frames_generated=40), {}, "a")["foot_skating"]
    assert passes(dict(floating, contact_frames_real=100), {}, "a")["foot_skating"]  # too few to expect any


def test_kinetic_fid_over_its_floor_is_steady_across_subsample_draws():
    """Real dances posing as generated ones score about 1 x the floor, and the median over
    the draws barely moves with the draws' seed; one draw moves several times more."""
    ref, other, gen = dataset(8, 0)["windows"], dataset(48, 1)["windows"], dataset(48, 2)["windows"]
    many = [style_row(other, ref, gen, FPS, seed=s)["kinetic_fid_over_floor"] for s in range(8)]
    one = [style_row(other, ref, gen, FPS, seed=s, draws=1)["kinetic_fid_over_floor"] for s in range(8)]
    assert 0.9 < min(many) and max(many) < 1.1
    assert np.ptp(many) < 0.5 * np.ptp(one)


def test_real_trials_scored_as_generated_catch_a_copied_trial_and_a_slow_one():
    """Leave one trial out: a trial that repeats another trial's windows fails the copy check
    (so does the one it repeats), a trial danced at half speed fails speed; a style with one
    trial is skipped."""
    rng = np.random.default_rng(0)
    trial_a = np.stack([window(0, rng) for _ in range(6)])
    trial_b = np.stack([window(0, rng) for _ in range(6)])
    trial_slow = np.stack([window(0, rng, speed=0.5) for _ in range(6)])
    copied = trial_a + 1e-4
    lone = np.stack([window(1, rng) for _ in range(6)])
    train = {"windows": np.concatenate([trial_a, trial_b, trial_slow, copied, lone]),
             "styles": np.repeat([0, 0, 0, 0, 1], 6),
             "groups": np.repeat(["a", "b", "slow", "copy", "lone"], 6)}
    val = {"windows": np.stack([window(s, rng) for s in (0,) * 6 + (1,) * 6]), "styles": np.repeat([0, 1], 6)}
    scored = score_real_trials(train, val, ["wave", "bounce"], FPS)
    assert set(scored) == {"wave"}
    rows = {r["trial"]: r for r in scored["wave"]}
    assert set(rows) == {"a", "b", "slow", "copy"}
    assert not rows["copy"]["passes"]["copy_check"] and not rows["a"]["passes"]["copy_check"]
    assert rows["copy"]["copy_check"]["generated_median"] < 1e-3
    assert rows["b"]["copy_check"]["generated_median"] > 0.01  # its own windows are not its training set
    assert rows["slow"]["speed"] < 0.85 and not rows["slow"]["passes"]["speed"]
    assert rows["b"]["passes"]["speed"] and rows["b"]["passes"]["kinetic_fid"]
    rates = pass_rates(scored["wave"])
    assert rates["copy_check"] <= 0.5 and rates["speed"] == 0.75
    table = format_real_trials(scored)
    assert "| wave | copy (6) |" in table and "wave: real trials passing, of 4:" in table


def test_held_out_choices_show_a_split_that_holds_out_the_odd_trial_sets_the_copy_bar_high():
    """Four trials of one style, one of them another dance: holding that one out gives the
    farthest copy-check reference of the six choices of two, and the line says where it sits."""
    rng = np.random.default_rng(1)
    trials = {name: np.stack([window(0, rng) for _ in range(5)]) for name in ("a", "b", "c")}
    trials["odd"] = np.stack([window(2, rng) for _ in range(5)])
    windows = np.concatenate(list(trials.values()))
    groups = np.repeat(list(trials), 5)
    choices = held_out_choices(windows, groups, 2)
    assert len(choices) == 6 and all(c["windows"] == 10 for c in choices)
    assert [c["median"] for c in choices] == sorted(c["median"] for c in choices)
    assert all("odd" in c["trials"] for c in choices[-3:])  # the three choices with the odd trial are farthest
    line = format_held_out_choices("wave", choices, ["a", "odd"])
    assert "6 choices of 2 held-out trials" in line and "this split's (a, odd)" in line
    assert held_out_choices(windows, groups, 4) == []  # nothing left to compare with


@pytest.mark.parametrize("script", ["check_motion_quality.py", "check_real_trials.py"])
def test_the_checks_name_a_missing_motion_capture_folder_in_one_line(tmp_path, script):
    import os
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    r = subprocess.run([sys.executable, os.path.join(root, "scripts", script), "--data", str(tmp_path / "nowhere")],
                       cwd=tmp_path, capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert str(tmp_path / "nowhere") in r.stderr and "--data" in r.stderr
