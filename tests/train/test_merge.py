import os
import subprocess
import sys

import numpy as np
import pytest
import torch
from support import tiny_data

from core.errors import DanceError
from core.motion.runtime import KIND, SUPPORTED_VERSIONS, GeneratorRuntime
from core.train.average import recalibrate_generator
from core.train.export import export_generator
from core.train.gan import GanTrainer
from core.train.merge import merge_style_tunes, recalibrate_exported
from core.weights import load_weights, save_weights

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
STYLES = ["a", "b", "c"]
CONFIG = {"seed": 3, "batch_size": 4, "windows_per_epoch": 8, "width": 0.25, "style_norms": True}


def _export(trainer, path, tuned_style=None):
    extra = {"epochs": trainer.epoch, "training": {"tuned_style": tuned_style} if tuned_style else {}}
    return export_generator(trainer.G.eval(), str(path), STYLES, extra=extra)


@pytest.fixture(scope="module")
def family(tmp_path_factory):
    """A parent trained one epoch, exported; tunes of styles a and c from it, one epoch
    each; and the parent trained one more epoch as a whole (not a tune)."""
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("merge")
    windows, styles = tiny_data(4)
    parent = GanTrainer(windows, styles, STYLES, CONFIG)
    parent.train_epoch()
    files = {"parent": _export(parent, root / "parent.npz")}
    for style in ("a", "c"):
        tune = GanTrainer(windows, styles, STYLES, dict(CONFIG, tune_style=style))
        tune.load_state(parent.state(), generator_optimiser=False)
        tune.train_epoch()
        files[style] = _export(tune, root / f"tune_{style}.npz", tuned_style=style)
        if style == "a":  # the tuned network with batch-norm statistics measured afresh on it
            recalibrate_generator(tune.G, seed=0)
            files["a_recalibrated"] = _export(tune, root / "tune_a_recalibrated.npz")
    parent.train_epoch()
    files["whole"] = _export(parent, root / "whole.npz")
    files["root"] = root
    return files


def _dance(path, style, seed=7, steps=6):
    runtime = GeneratorRuntime.load(path)
    noise = np.random.default_rng(seed).standard_normal((runtime.noise_channels, steps)).astype(np.float32)
    return runtime.forward(noise, np.full(steps, STYLES.index(style)))


def test_a_merge_of_two_tunes_dances_each_tuned_style_as_its_tune_and_the_other_as_the_parent(family, tmp_path):
    out = str(tmp_path / "merged.npz")
    merged = merge_style_tunes(family["parent"], [family["a"], family["c"]], out)
    assert sorted(merged) == ["a", "c"] and merged["c"]["epochs"] == 2
    for style, source in (("a", family["a"]), ("b", family["parent"]), ("c", family["c"])):
        dance = _dance(out, style)
        assert np.abs(dance - _dance(source, style)).max() < 1e-6, style
    # the tunes did move their styles, so the comparison above could fail
    for style in ("a", "c"):
        assert np.abs(_dance(out, style) - _dance(family["parent"], style)).max() > 1e-4
    meta = GeneratorRuntime.load(out).meta
    assert set(meta["merged_tunes"]) == {"a", "c"} and "tuned_style" not in meta["training"]


def test_recalibrating_a_merge_measures_batch_norm_on_the_merged_network(family, tmp_path):
    out = str(tmp_path / "merged.npz")
    merge_style_tunes(family["parent"], [family["a"]], out)
    recalibrate_exported(out, seed=0)
    merged, want = np.load(out, allow_pickle=False), np.load(family["a_recalibrated"], allow_pickle=False)
    parent = np.load(family["parent"], allow_pickle=False)
    stats = [k for k in want.files if k.endswith("running_mean")]
    assert stats and all(np.array_equal(merged[k], want[k]) for k in want.files if k != "__meta__")
    assert any(not np.array_equal(merged[k], parent[k]) for k in stats)
    assert GeneratorRuntime.load(out).meta["batch_norm"] == "recalibrated (dropout off)"
    assert set(GeneratorRuntime.load(out).meta["merged_tunes"]) == {"a"}


def test_merge_refuses_what_is_not_a_tune_of_the_parent(family, tmp_path):
    out = str(tmp_path / "m.npz")
    with pytest.raises(DanceError, match="not a style tune"):
        merge_style_tunes(family["parent"], [family["whole"]], out)
    with pytest.raises(DanceError, match="both tune 'a'"):
        merge_style_tunes(family["parent"], [family["a"], family["a"]], out)
    # an anchored tune (train gan --anchor-weight) trained every weight: a network of its own
    arrays, meta = load_weights(family["whole"], KIND, SUPPORTED_VERSIONS)
    anchored = str(tmp_path / "anchored.npz")
    save_weights(anchored, arrays, dict(meta, training={"anchored_tune": {"style": "a", "anchor_weight": 100.0}}))
    with pytest.raises(DanceError, match="anchored.npz comes from an --anchor-weight run"):
        merge_style_tunes(family["parent"], [anchored], out)
    # a tune of another parent: its shared weights are not this parent's
    with pytest.raises(DanceError, match="was not tuned from .*whole.npz"):
        merge_style_tunes(family["whole"], [family["a"]], out)
    assert not os.path.exists(out)


def test_merge_command_writes_a_file_and_never_replaces_one_without_force(family, tmp_path):
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=ROOT)

    def merge(*args):
        return subprocess.run([sys.executable, "-m", "core", "merge", *args], cwd=ROOT, env=env,
                              capture_output=True, text=True, timeout=120, check=False)

    out = str(tmp_path / "merged.npz")
    r = merge(family["parent"], family["a"], family["c"], "--out", out, "--recalibrate")
    assert r.returncode == 0, r.stderr
    assert "a: from" in r.stdout and "train equaliser" in r.stdout
    assert GeneratorRuntime.load(out).meta["batch_norm"] == "recalibrated (dropout off)"
    first = os.path.getmtime(out)
    r = merge(family["parent"], family["c"], "--out", out)
    assert r.returncode == 2 and "--force" in r.stderr and "Traceback" not in r.stderr
    assert os.path.getmtime(out) == first
    r = merge(family["parent"], family["whole"], "--out", str(tmp_path / "x.npz"))
    assert r.returncode == 2 and "whole.npz is not a style tune" in r.stderr and "Traceback" not in r.stderr


def test_recalibrating_drops_an_equaliser_fitted_to_the_old_statistics(family, tmp_path):
    from core.motion.runtime import KIND, SUPPORTED_VERSIONS
    from core.weights import load_weights, save_weights

    arrays, meta = load_weights(family["parent"], KIND, SUPPORTED_VERSIONS)
    arrays["equaliser.taps"] = np.ones((3, 5), dtype=np.float32)
    path = str(tmp_path / "equalised.npz")
    save_weights(path, arrays, dict(meta, equaliser={"taps": 5, "parts": ["driven"]}))
    assert GeneratorRuntime.load(path).equaliser_taps is not None
    recalibrate_exported(path)
    runtime = GeneratorRuntime.load(path)
    assert runtime.equaliser_taps is None and "equaliser" not in runtime.meta
