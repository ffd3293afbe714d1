"""`python -m core bench` times the real stages on a short synthesised song."""

import pytest
from core.cli.main import main


def test_bench_prints_a_table_of_stages(capsys):
    pytest.importorskip("torch")  # an untrained generator is exported when none is shipped
    assert main(["bench", "--seconds", "8"]) == 0
    out = capsys.readouterr().out
    assert "CPU cores" in out
    for stage in ("decode", "beats", "generate", "plant feet + beat sync", "lift", "total"):
        row = next(line for line in out.splitlines() if line.startswith(f"| {stage} |"))
        seconds = float(row.split("|")[2])
        # the feet and sync row is the difference of two fastest-of-3 timings: on a loaded machine
        # the 8 s song's 15 ms of extra work can vanish in the noise, never go below zero
        assert seconds >= 0 if stage == "plant feet + beat sync" else seconds > 0, row


def test_bench_rejects_a_silly_length(capsys):
    assert main(["bench", "--seconds", "1"]) == 2
    assert "--seconds" in capsys.readouterr().err


def test_bench_times_keying_and_rendering_when_bpy_is_installed(capsys):
    pytest.importorskip("torch")
    import importlib.util

    if importlib.util.find_spec("bpy") is None:
        pytest.skip("bpy is not installed")
    assert main(["bench", "--seconds", "6"]) == 0
    out = capsys.readouterr().out
    key = next(line for line in out.splitlines() if line.startswith("| key (in Blender) |"))
    assert float(key.split("|")[2]) > 0
    render = next(line for line in out.splitlines() if line.startswith("| render (Workbench"))
    assert "frames/s" in render
