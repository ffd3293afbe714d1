"""`python -m core evaluate` end to end on a small constructed data set: real windows
with 3D truth, generated dances in SONG__STYLE_seedN.npz files, and a click-track song."""

import json
import os

import numpy as np
import pytest
import soundfile
from support import STANDING

from core.cli.main import main
from core.metrics.lifting_error import project_to_body_units

FPS = 24.0
NAMES = ["wave", "sway"]


def motion(style, frames, rng):
    """3D: arms waving forward and up at 1 Hz, or the whole body swaying sideways."""
    t = np.arange(frames) / FPS
    phase = rng.uniform(0, 2 * np.pi)
    j = np.repeat(STANDING[None], frames, axis=0).copy()
    if style == 0:
        for hand in ((3, 4), (6, 7)):
            j[:, hand, 1] -= 0.3 * (1 + np.sin(2 * np.pi * t + phase))[:, None]
            j[:, hand, 2] += 0.25 * (1 + np.sin(2 * np.pi * t + phase))[:, None]
    else:
        j[:, :19, 0] += 0.15 * np.sin(np.pi * t + phase)[:, None]
    return j + rng.normal(scale=0.004, size=j.shape)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("evaluate")
    rng = np.random.default_rng(0)
    w2, w3, styles, groups = [], [], [], []
    for clip in range(16):
        style = clip % 2
        j = motion(style, 128, rng)
        for start in (0, 32, 64):
            w3.append(j[start:start + 64])
            w2.append(project_to_body_units(j[start:start + 64]))
            styles.append(style)
            groups.append(clip)
    real = root / "real.npz"
    np.savez(real, windows=np.array(w2), joints3d=np.array(w3), styles=np.array(styles),
             style_names=np.array(NAMES), fps=np.float64(FPS), groups=np.array(groups))
    gen = root / "generated"
    gen.mkdir()
    for style, name in enumerate(NAMES):
        for seed in range(2):
            poses = project_to_body_units(motion(style, int(12 * FPS), np.random.default_rng(10 + seed)))
            np.savez(gen / f"song__{name}_seed{seed}.npz", poses=poses.astype(np.float32), fps=np.float64(FPS),
                     styles=np.full(len(poses), style), style_names=np.array(NAMES), seed=np.int64(seed),
                     duration=np.float64(12.0))
    music = root / "music"
    music.mkdir()
    rate = 16000
    song = np.zeros(rate * 12, dtype=np.float32)
    click = (np.hanning(200) * np.sin(np.arange(200) * 0.8)).astype(np.float32)
    for t in np.arange(0.25, 11.8, 0.5):
        song[int(t * rate):int(t * rate) + 200] += click
    soundfile.write(music / "song.wav", song, rate)
    return root


def test_evaluate_writes_report_json_and_plots(setup, capsys):
    out = setup / "report"
    code = main(["evaluate", "--real", str(setup / "real.npz"), "--generated", str(setup / "generated"),
                 "--music", str(setup / "music"), "--out", str(out), "--repeats", "2", "--epochs", "3"])
    assert code == 0, capsys.readouterr().err
    with open(out / "metrics.json") as f:
        metrics = json.load(f)
    learned = metrics["learned"]["average"]
    assert learned["fid"]["n"] == 2 and learned["fid"]["mean"] >= 0
    assert 0.0 <= learned["gan_test"]["mean"] <= 1.0
    assert set(metrics["kinetic_fid"]) == {"all", "wave", "sway"}
    assert metrics["multimodality"]["kinetic"]["groups"] > 0
    assert metrics["lifting_error"]["all"]["mpjpe_m"] > 0
    assert 0.0 <= metrics["motion"]["generated"]["foot_skating_2d"]["ratio"] <= 1.0
    sliding = metrics["motion"]["generated"]["foot_sliding_3d"]
    assert sliding["contact_frames"] >= metrics["motion"]["generated"]["foot_skating_3d"]["contact_frames"]
    beats = metrics["beat_alignment"]
    assert beats["dances"] == 4, beats
    assert 0.0 <= beats["chance_music_average"] <= 1.0
    report = (out / "report.md").read_text()
    assert "| average |" in report and "Kinetic FID" in report and "foot sliding 3D, heel or toe down" in report
    for png in ("speed_histograms.png", "pose_histograms.png", "contact_sheet.png"):
        with open(out / png, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
        assert f"]({png})" in report


def test_evaluate_reports_bad_inputs(setup, capsys):
    empty = setup / "empty"
    empty.mkdir(exist_ok=True)
    code = main(["evaluate", "--real", str(setup / "real.npz"), "--generated", str(empty), "--no-learned",
                 "--out", str(setup / "r2")])
    assert code == 2
    assert "holds no .npz dances" in capsys.readouterr().err
    code = main(["evaluate", "--real", str(setup / "real.npz"), "--generated", str(setup / "generated"),
                 "--fps", "30", "--out", str(setup / "r3")])
    assert code == 2
    assert "--fps 24" in capsys.readouterr().err


def test_quality_check_against_held_out_trials_with_the_others_beside(setup):
    from core.metrics.dances import load_dance_folder
    from core.metrics.real_data import load_windows_npz, select_groups
    from core.metrics.report import markdown
    from core.metrics.suite import evaluate

    real = load_windows_npz(str(setup / "real.npz"))
    held_out = {str(g) for g in range(12, 16)}
    real["groups"] = real["groups"].astype(str)
    val, train = select_groups(real, held_out, keep=True), select_groups(real, held_out, keep=False)
    assert len(val["windows"]) == 12 and len(train["windows"]) == 36
    results, _ = evaluate(val, load_dance_folder(str(setup / "generated")), learned=False, seed=0,
                          progress=lambda text: None, training_trials=train)
    quality = results["quality"]
    assert set(quality) == {"held_out", "training_trials"}
    rows = quality["held_out"]["styles"]
    assert set(rows) == set(NAMES)
    # the generated dances are the same constructed motions: recognised, at the real speed
    assert all(row["passes"]["recognised_linear"] for row in rows.values())
    assert all(0.8 < row["speed"] < 1.25 for row in rows.values())
    assert "Motion-quality check per style" in markdown(results) and "| wave |" in quality["held_out"]["table"]


def test_reference_val_needs_the_cmu_folder(setup, capsys):
    code = main(["evaluate", "--real", str(setup / "real.npz"), "--generated", str(setup / "generated"),
                 "--no-learned", "--reference", "val", "--out", str(setup / "r4")])
    assert code == 2
    assert "--reference all" in capsys.readouterr().err


def test_held_out_trials_are_those_of_the_split_the_generator_was_trained_on(tmp_path):
    from argparse import Namespace

    from core.cli.evaluate import split_rule_of
    from core.motion.runtime import KIND, SUPPORTED_VERSIONS
    from core.paths import DEFAULT_GENERATOR
    from core.weights import load_weights, save_weights

    arrays, meta = load_weights(DEFAULT_GENERATOR, KIND, SUPPORTED_VERSIONS)
    matched = tmp_path / "matched.npz"
    save_weights(str(matched), arrays, dict(meta, training=dict(meta.get("training", {}), split="matched")))
    older = tmp_path / "older.npz"
    save_weights(str(older), arrays, dict(meta, training={"seed": 0}))
    assert split_rule_of(Namespace(split="auto", weights=str(matched))) == "matched"
    assert split_rule_of(Namespace(split="auto", weights=str(older))) == "random"  # before the rule was recorded
    assert split_rule_of(Namespace(split="random", weights=str(matched))) == "random"  # asked for
    assert split_rule_of(Namespace(split="auto", weights=None)) == "matched"  # --generated: the trainer's default


def test_lifting_error_compares_in_the_frontal_cameras_frame():
    """The real windows are seen from each dancer's front (real_data.frontal_windows), so the
    lifted joints are compared with the truth turned the same way: a dancer facing 70 degrees
    off the world's axes scores as the same dancer facing the camera does."""
    from core.data.body25 import facing_front, front_view
    from core.metrics.real_data import frontal_windows
    from core.metrics.suite import lifting_error

    rng = np.random.default_rng(0)
    facing = np.stack([motion(0, 64, rng) for _ in range(3)])
    a = np.radians(70.0)
    turn = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    turned = facing @ turn.T
    assert np.allclose(facing_front(turned[0])[..., [0, 2]], front_view(turned[0]))
    assert np.allclose(frontal_windows(turned), frontal_windows(facing))
    scores = [lifting_error(frontal_windows(w), w, np.zeros(3, int), ["wave"], FPS)["all"] for w in (facing, turned)]
    for key in ("mpjpe_m", "pa_mpjpe_m", "depth_flip_rate"):
        assert scores[1][key] == pytest.approx(scores[0][key], abs=1e-6)


def test_compare_finds_swapped_styles_further_from_real_and_a_file_no_further_than_itself(setup, capsys):
    """Two evaluations of the same real data, compared repeat by repeat: a candidate whose
    'wave' dances are really sway motion is measurably further from real on wave's GAN-test
    (a classifier of real motion calls them sway); the baseline against itself differs by
    exactly nothing."""
    swapped = setup / "generated_swapped"
    swapped.mkdir(exist_ok=True)
    for path in sorted((setup / "generated").glob("*.npz")):
        with np.load(path) as f:
            data = {k: f[k] for k in f.files}
        if "__wave_" in path.name:
            with np.load(str(path).replace("__wave_", "__sway_")) as f:
                data["poses"] = f["poses"]
        np.savez(swapped / path.name, **data)
    folders = {}
    for name, generated in (("base", "generated"), ("swapped", "generated_swapped")):
        folders[name] = setup / f"report_{name}"
        code = main(["evaluate", "--real", str(setup / "real.npz"), "--generated", str(setup / generated),
                     "--out", str(folders[name]), "--repeats", "3", "--epochs", "3"])
        assert code == 0, capsys.readouterr().err
    capsys.readouterr()
    assert main(["compare", str(folders["swapped"]), str(folders["base"]), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    wave = result["learned"]["wave"]["gan_test"]
    assert wave["n"] == 3 and wave["verdict"] == "further from real", wave
    assert wave["candidate"] < 0.5 < wave["baseline"], wave
    assert main(["compare", str(folders["base"]), str(folders["base"]), "--styles", "sway"]) == 0
    table = capsys.readouterr().out
    assert "| sway | fid |" in table and "+0.000 +- 0.000 | no measurable difference |" in table
    assert "| wave |" not in table


def test_compare_refuses_what_it_cannot_pair(setup, tmp_path, capsys):
    assert main(["compare", str(tmp_path / "missing"), str(setup / "report_base")]) == 2
    assert "missing not found: give an evaluate folder" in capsys.readouterr().err
    with open(setup / "report_base" / "metrics.json") as f:
        metrics = json.load(f)
    metrics["settings"]["seed"] = 7
    other = tmp_path / "other.json"
    other.write_text(json.dumps(metrics))
    assert main(["compare", str(other), str(setup / "report_base")]) == 2
    assert "differ in seed (7 against 0)" in capsys.readouterr().err
    metrics["settings"]["seed"] = 0
    metrics["learned"]["per_repeat"][0]["per_style"]["wave"]["fid_real"] += 1.0
    other.write_text(json.dumps(metrics))
    assert main(["compare", str(other), str(setup / "report_base")]) == 2
    assert "repeat 1: the real fid_real differs" in capsys.readouterr().err
    assert main(["compare", str(setup / "report_base"), str(setup / "report_base"), "--styles", "tango"]) == 2
    assert "style tango is not in both evaluations" in capsys.readouterr().err
    metrics["learned"]["per_repeat"] = metrics["learned"]["per_repeat"][:1]
    other.write_text(json.dumps(metrics))
    assert main(["compare", str(other), str(setup / "report_base")]) == 2
    assert "1 paired repeat(s): a standard error needs at least 2" in capsys.readouterr().err
