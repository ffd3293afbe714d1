import json
import os
import subprocess
import sys

import numpy as np
import pytest
import soundfile as sf
from core.cli.main import main

from core.music import classifier_runtime as cr
from core.weights import save_weights

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    rng = np.random.default_rng(0)
    n = cr.n_stat_features()
    path = str(tmp_path_factory.mktemp("w") / "classifier.npz")
    save_weights(path, {"feat_mean": np.zeros(n), "feat_std": np.ones(n),
                        "out.weight": rng.normal(0, 0.3, (3, n)), "out.bias": np.zeros(3)},
                 {"kind": "classifier", "architecture_version": 1, "front_end": "mel", "head": "linear",
                  "style_names": ["ballet", "salsa", "pop"], "fallback_style": "ballet"})
    return path


def _music(path, seconds, rate=16000):
    t = np.arange(int(seconds * rate)) / rate
    x = 0.3 * np.sin(2 * np.pi * 196 * t) * ((t * 110 / 60) % 1 < 0.3) + 0.2 * np.sin(2 * np.pi * 55 * t)
    sf.write(str(path), x.astype(np.float32), rate)
    return str(path)


def test_json_contract(tmp_path, weights, capsys):
    audio = _music(tmp_path / "song.wav", 11.0, rate=44100)
    assert main(["classify", audio, "--json", "--weights", weights]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["duration"] == pytest.approx(11.0, abs=1e-3)
    segs = out["segments"]
    assert segs[0]["start"] == 0 and segs[-1]["end"] == pytest.approx(11.0, abs=1e-3)
    assert all(a["end"] == b["start"] for a, b in zip(segs, segs[1:]))
    for s in segs:
        assert set(s) == {"start", "end", "style", "confidence"}
        assert s["style"] in ("ballet", "salsa", "pop") and 0 <= s["confidence"] <= 1
    assert out["tempo"] == pytest.approx(110, rel=0.05)


def test_table_form(tmp_path, weights, capsys):
    audio = _music(tmp_path / "song.flac", 6.0)
    assert main(["classify", audio, "--weights", weights]) == 0
    text = capsys.readouterr().out
    assert "tempo" in text and "BPM" in text and "confidence" in text


def _bad_inputs(tmp_path):
    corrupt = tmp_path / "corrupt.wav"
    corrupt.write_bytes(b"RIFF\x00\x00garbage" + os.urandom(200))
    empty = tmp_path / "empty.wav"
    empty.write_bytes(b"")
    zero = tmp_path / "zero_samples.wav"
    sf.write(str(zero), np.zeros(0, np.float32), 16000)
    short = tmp_path / "short.wav"
    sf.write(str(short), np.full(3200, 0.1, np.float32), 16000)  # 0.2 s
    silent = tmp_path / "silent.wav"
    sf.write(str(silent), np.zeros(16000 * 5, np.float32), 16000)
    return {"missing": str(tmp_path / "nope.wav"), "corrupt": str(corrupt), "empty": str(empty),
            "zero": str(zero), "short": str(short), "silent": str(silent)}


@pytest.mark.parametrize("case,words", [("missing", "not found"), ("corrupt", "not a readable audio file"),
                                        ("empty", "empty"), ("zero", "0.00 s"), ("short", "0.20 s"),
                                        ("silent", "silent")])
def test_bad_input_gives_one_clear_line(tmp_path, weights, capsys, case, words):
    path = _bad_inputs(tmp_path)[case]
    assert main(["classify", path, "--weights", weights]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and words in lines[0]
    assert path in lines[0]
    assert captured.out == ""


def test_missing_weights_and_process_exit_code(tmp_path):
    audio = _music(tmp_path / "song.wav", 3.0)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-m", "core", "classify", audio, "--weights", str(tmp_path / "x.npz")],
                          cwd=ROOT, capture_output=True, text=True, env=env)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "train" in proc.stderr


def test_shipped_weights_load_with_the_generator_style_names(tmp_path, capsys):
    shipped = os.path.join(ROOT, "assets", "weights", "classifier.npz")
    if not os.path.isfile(shipped):
        pytest.skip("assets/weights/classifier.npz not built")
    rt = cr.ClassifierRuntime.load(shipped)
    assert rt.style_names == ["ballet", "salsa", "pop"]
    audio = _music(tmp_path / "song.wav", 9.0)
    assert main(["classify", audio, "--json"]) == 0  # default weights path
    out = json.loads(capsys.readouterr().out)
    assert out["segments"][-1]["end"] == pytest.approx(9.0, abs=1e-3)
