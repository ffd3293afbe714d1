"""`python -m core train equaliser` (core/train/equaliser.py): it writes a copy of the
generator that carries fitted joint-angle band gains, generation applies them (same seed,
same dance), and bad settings get one clear error."""

import os
import subprocess
import sys

import numpy as np
import pytest
from support import paper_layout_dataset

from core.errors import DanceError
from core.motion.generate import generate_dance
from core.motion.runtime import KIND, SUPPORTED_VERSIONS, GeneratorRuntime
from core.music.timeline import single_style
from core.train.export import random_generator_weights
from core.weights import load_weights, save_weights

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
STYLES = ("ballet", "salsa", "pop")


def _run(args):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, "-m", "core", "train", "equaliser"] + args, cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    root = tmp_path_factory.mktemp("eq")
    paper_layout_dataset(root / "data", clips_per_style=4, styles=STYLES)
    plain = str(random_generator_weights(root / "g.npz", style_names=STYLES, width=0.25, seed=2))
    out = str(root / "g_eq.npz")
    r = _run(["--weights", plain, "--data", str(root / "data"), "--out", out, "--seeds", "2", "--seconds", "6",
              "--iterations", "1"])
    assert r.returncode == 0, r.stderr
    return plain, out, r.stdout


def test_the_calibrated_copy_carries_gains_and_changes_the_dance(calibrated):
    plain, out, stdout = calibrated
    runtime, before = GeneratorRuntime.load(out), GeneratorRuntime.load(plain)
    assert runtime.equaliser_taps.shape == (3, 97) and before.equaliser_taps is None
    assert runtime.equaliser_rest_taps.shape == (3, 97) and runtime.equaliser_root_taps.shape == (3, 97)
    assert runtime.meta["equaliser"]["parts"] == ["driven", "rest", "root"]
    assert set(runtime.meta["equaliser"]["root_gains"]) == set(STYLES)
    assert all(max(g) <= 1.0 for g in runtime.meta["equaliser"]["rest_gains"].values())  # the rest curve only cuts
    gains = runtime.meta["equaliser"]["gains"]
    assert set(gains) == set(STYLES) and all(len(g) == len(runtime.meta["equaliser"]["freqs"]) for g in gains.values())
    assert "iteration 1: salsa" in stdout
    segments = single_style(6.0, "salsa")
    dance = generate_dance(runtime, 6.0, 1, segments).poses
    assert np.array_equal(dance, generate_dance(runtime, 6.0, 1, segments).poses)  # same seed, same dance
    assert not np.allclose(dance, generate_dance(before, 6.0, 1, segments).poses, atol=1e-3)
    # the network is untouched: without its equaliser the copy dances like the original
    np.testing.assert_array_equal(generate_dance(runtime, 6.0, 1, segments, equalise=False).poses,
                                  generate_dance(before, 6.0, 1, segments).poses)


@pytest.mark.parametrize("duration,fps", [(0.5, 24), (1.7, 30)])
def test_dances_shorter_than_the_taps_still_come_out_whole(calibrated, duration, fps):
    runtime = GeneratorRuntime.load(calibrated[1])
    poses = generate_dance(runtime, duration, 2, single_style(duration, "pop"), fps=fps).poses
    assert poses.shape == (round(duration * fps), 25, 2) and np.isfinite(poses).all()


def test_bad_settings_are_one_clear_error(calibrated, tmp_path):
    plain, out, _ = calibrated
    r = _run(["--weights", plain, "--data", str(tmp_path), "--out", plain])
    assert r.returncode != 0 and "--out" in r.stderr and "Traceback" not in r.stderr
    r = _run(["--weights", plain, "--data", str(tmp_path / "nowhere"), "--out", str(tmp_path / "x.npz")])
    assert r.returncode != 0 and "nowhere" in r.stderr and "Traceback" not in r.stderr


@pytest.mark.parametrize("name", ["equaliser.taps", "equaliser.rest_taps", "equaliser.root_taps"])
def test_taps_of_the_wrong_shape_are_refused_by_name(calibrated, tmp_path, name):
    _, out, _ = calibrated
    arrays, meta = load_weights(out, KIND, SUPPORTED_VERSIONS)
    arrays[name] = arrays[name][:, :50]
    save_weights(tmp_path / "bad.npz", arrays, meta)
    with pytest.raises(DanceError, match=name.replace(".", r"\.")):
        GeneratorRuntime.load(tmp_path / "bad.npz")


def test_weights_fitted_before_the_rest_curve_still_load_and_dance(calibrated, tmp_path):
    _, out, _ = calibrated
    arrays, meta = load_weights(out, KIND, SUPPORTED_VERSIONS)
    del arrays["equaliser.rest_taps"], arrays["equaliser.root_taps"]
    meta["equaliser"] = {k: v for k, v in meta["equaliser"].items() if k not in ("parts", "rest_gains", "root_gains")}
    save_weights(tmp_path / "old.npz", arrays, meta)
    old, new = GeneratorRuntime.load(tmp_path / "old.npz"), GeneratorRuntime.load(out)
    assert old.equaliser_rest_taps is None and old.equaliser_root_taps is None and old.equaliser_taps.shape == (3, 97)
    segments = single_style(6.0, "ballet")
    a, b = generate_dance(old, 6.0, 3, segments).poses, generate_dance(new, 6.0, 3, segments).poses
    assert np.isfinite(a).all() and not np.allclose(a, b, atol=1e-4)  # the rest curve is what differs
