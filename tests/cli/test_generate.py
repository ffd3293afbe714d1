import os
import subprocess
import sys

import numpy as np
import pytest
from support import write_tone

from core.train.export import random_generator_weights

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def run_cli(*args):
    env = dict(os.environ, OMP_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "core", *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    return {
        "dir": d,
        "weights": random_generator_weights(d / "g.npz", seed=0, width=0.5),
        "song": write_tone(d / "song.flac", 3.1, fmt="FLAC"),
    }


def test_generate_writes_the_documented_file(files):
    out = files["dir"] / "dance.npz"
    r = run_cli("generate", files["song"], "--out", out, "--weights", files["weights"], "--style", "salsa",
                "--seed", 7, "--fps", 30)
    assert r.returncode == 0, r.stderr
    with np.load(out, allow_pickle=False) as d:
        assert d["poses"].shape == (93, 25, 2) and d["poses"].dtype == np.float32
        assert d["styles"].shape == (93,) and (d["styles"] == 1).all()
        assert list(d["style_names"]) == ["ballet", "salsa", "pop"]
        assert int(d["seed"]) == 7 and float(d["fps"]) == 30.0
        assert abs(float(d["duration"]) - 3.1) < 1e-3
        first = d["poses"].copy()
    again = files["dir"] / "again.npz"
    assert run_cli("generate", files["song"], "--out", again, "--weights", files["weights"],
                   "--style", "salsa", "--seed", 7, "--fps", 30).returncode == 0
    with np.load(again) as d:
        assert np.array_equal(d["poses"], first)  # same seed, same output, bit for bit


@pytest.mark.parametrize("case,expect", [
    ("missing", "not found"),
    ("corrupt", "not a readable audio file"),
    ("text", "not a readable audio file"),
    ("seed_negative", "seed -1 is out of range"),
    ("seed_huge", "seed 99999999999999999999999 is out of range"),
    ("fps_zero", "fps 0 is out of range"),
    ("empty", "empty"),
    ("short", "at least 0.5 s"),
    ("style", "unknown style 'tango'"),
    ("weights", "not a readable"),
    ("outdir", "output folder does not exist"),
])
def test_bad_input_is_one_clear_line(files, case, expect):
    d = files["dir"]
    song, weights, style, out = files["song"], files["weights"], "pop", d / f"{case}.npz"
    if case == "missing":
        song = d / "nope.wav"
    elif case == "corrupt":
        song = d / "corrupt.ogg"
        song.write_bytes(b"OggS" + b"\x00" * 500)
    elif case == "text":
        song = d / "notes.mp3"
        song.write_text("not music, a text file named .mp3\n" * 20)
    elif case == "empty":
        song = d / "empty.wav"
        song.write_bytes(b"")
    elif case == "short":
        song = write_tone(d / "short.wav", 0.2)
    elif case == "style":
        style = "tango"
    elif case == "weights":
        weights = d / "bad.npz"
        weights.write_bytes(b"junk")
    elif case == "outdir":
        out = d / "no" / "such" / "dir.npz"
    extra = {"seed_negative": ["--seed", -1], "seed_huge": ["--seed", "99999999999999999999999"],
             "fps_zero": ["--fps", 0]}.get(case, [])
    r = run_cli("generate", song, "--out", out, "--weights", weights, "--style", style, *extra)
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert not os.path.exists(out)
    assert not [f for f in os.listdir(d) if f.startswith("tmp") and f.endswith(".npz")]  # no partial file
