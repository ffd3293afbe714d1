"""scripts/screen_run.py: which epochs it screens, and a real screen of one kept epoch (the
shipped generator as a run's checkpoint) on the CMU check when ../shared/data/cmu is present."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import screen_run  # noqa: E402

CMU_DIR = os.path.join(ROOT, "..", "shared", "data", "cmu")
if not os.path.isdir(CMU_DIR):
    CMU_DIR = "/work/shared/data/cmu"


def test_it_screens_each_whole_epoch_on_the_grid_once(tmp_path):
    run, screens = tmp_path / "run", tmp_path / "screens"
    (run / "epochs").mkdir(parents=True)
    screens.mkdir()
    for e in range(1, 8):
        (run / "epochs" / f"ep{e}.pt").write_bytes(b"")
    (screens / "ep3.json").write_text("{}")  # screened before
    now = os.path.getmtime(run / "epochs" / "ep7.pt")
    # every 2nd from 1; 3 is done; 7, the newest, may still be being copied
    assert screen_run.pending_epochs(str(run), str(screens), 2, 1, now=now) == [1, 5]
    assert screen_run.pending_epochs(str(run), str(screens), 2, 1, now=now + 60) == [1, 5, 7]
    assert screen_run.pending_epochs(str(run), str(screens), 3, 4, now=now + 60) == [4, 7]


@pytest.mark.parametrize("watch", [(), ("--watch", "--idle-minutes", "0.02")])  # watching waits for it first
def test_a_folder_that_is_not_a_run_is_one_line(tmp_path, watch):
    r = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "screen_run.py"), str(tmp_path), "--out",
                        str(tmp_path / "s"), *watch], capture_output=True, text=True, timeout=120, check=False)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "config.json" in r.stderr


@pytest.mark.skipif(not os.path.isfile(os.path.join(CMU_DIR, "05.asf")), reason="CMU motion data not present")
def test_a_kept_epoch_is_exported_equalised_and_checked_and_a_rerun_keeps_it(tmp_path):
    import torch

    from core.train.export import read_exported_generator
    from core.train.gan import GanTrainer, save_checkpoint

    torch.set_num_threads(1)
    shipped = os.path.join(ROOT, "assets", "weights", "generator.npz")
    tensors, meta = read_exported_generator(shipped)
    rng = np.random.default_rng(0)
    windows = rng.normal(0, 0.3, (12, 64, 25, 2)).astype(np.float32)  # only for the trainer's set-up
    config = {"seed": 0, "batch_size": 4, "windows_per_epoch": 8, "width": meta["width"], "fps": 24.0,
              "normalisation": "root_window", "stride": 16, "split": "matched", "style_norms": True,
              "output_filter_share": 0.98, "data": CMU_DIR}
    trainer = GanTrainer(windows, np.arange(12) % 3, meta["style_names"], config)
    trainer.load_exported(tensors, meta, shipped)
    run = tmp_path / "run"
    (run / "epochs").mkdir(parents=True)
    kept = run / "epochs" / f"ep{trainer.epoch}.pt"
    os.replace(save_checkpoint(trainer, str(run)), kept)
    os.utime(kept, (os.path.getmtime(kept) - 60,) * 2)  # written a minute ago: whole
    (run / "config.json").write_text(json.dumps(config))
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "screen_run.py"), str(run), "--out", str(tmp_path / "s"),
           "--from", str(trainer.epoch), "--seeds", "1", "--equaliser-seeds", "1"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False, env=env)
    assert r.returncode == 0, r.stderr
    table = (tmp_path / "s" / "screens.md").read_text().splitlines()
    rows = [line.split(" | ") for line in table[2:]]
    assert [row[1] for row in rows] == ["ballet", "pop", "salsa"] and all(row[0] == f"| {trainer.epoch}" for row in rows)
    assert all(float(row[2]) > 0 for row in rows) and r.stdout.splitlines() == table[2:]
    assert (tmp_path / "s" / f"ep{trainer.epoch}.npz").is_file() and not (tmp_path / "s" / f"ep{trainer.epoch}.raw.npz").exists()
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False, env=env)
    assert again.returncode == 0 and again.stdout == ""
    assert (tmp_path / "s" / "screens.md").read_text().splitlines() == table
