"""scripts/keyed_feet.py: how the keyed avatar's feet meet the floor, on a real scene set up by
render_headless.py (the add-on's operators, the real bpy module)."""

import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "scripts"))
import keyed_feet  # noqa: E402


def test_it_counts_a_foot_that_slides_on_the_floor_and_not_one_that_stands_or_swings():
    frames = 11
    points = np.zeros((frames, 2, 2, 3))
    points[:, :, 1, 1] = -0.07  # the toe tip ahead of the ball
    points[:, 0, :, 0] += 0.02 * np.arange(frames)[:, None]  # the left foot slides 2 cm a frame along the floor
    points[:, 1, :, 2] = 0.10  # the right foot is 10 cm up (a swing): never down
    points[:, 1, :, 0] += 0.05 * np.arange(frames)[:, None]
    r = keyed_feet.measure(points)
    assert r["down"] == frames - 1 and r["sliding"] == frames - 1
    assert abs(r["travel_down_m"] - 0.2) < 1e-9
    assert r["off_floor"] == 0.0 and r["lowest_p99_cm"] == 0.0
    points[:, 0, :, 0] = 0.0  # now it stands
    r = keyed_feet.measure(points)
    assert r["down"] == frames - 1 and r["sliding"] == 0 and r["travel_down_m"] == 0.0


def test_it_measures_a_keyed_scene(tmp_path):
    out = subprocess.run([sys.executable, os.path.join(ROOT, "scripts", "keyed_feet.py"), "--seconds", "2",
                          "--styles", "salsa", "--out-dir", str(tmp_path)],
                         capture_output=True, text=True, cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert out.returncode == 0, out.stderr[-2000:]
    row = [line for line in out.stdout.splitlines() if line.startswith("| salsa (")]
    assert len(row) == 1 and "48 frames at 24 fps" in row[0]
    down = int(row[0].split("|")[2])
    assert down > 0  # the avatar stands on the floor
    assert (tmp_path / "salsa_seed0.blend").exists()
