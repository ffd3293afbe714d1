"""scripts/eval_lifting.py --floor-styles: how lifted generated feet meet the floor, on the
shipped generator and lifter (short dances, so it is quick)."""

import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(ROOT, "scripts", "eval_lifting.py")


def _floor(tmp_path, name, *options):
    out = tmp_path / f"{name}.json"
    r = subprocess.run([sys.executable, SCRIPT, "--no-mocap", "--methods", "learned", "--floor-styles", "salsa,pop",
                        "--floor-seeds", "2", "--floor-seconds", "4", "--json", str(out), *options],
                       capture_output=True, text=True, cwd=ROOT, env={**os.environ, "OMP_NUM_THREADS": "1"})
    assert r.returncode == 0, r.stderr
    assert "Generated dances on the floor" in r.stdout
    return json.loads(out.read_text())["generated_floor"]


def test_the_floor_figures_tell_the_old_lift_from_todays(tmp_path):
    now = _floor(tmp_path, "now")
    old = _floor(tmp_path, "old", "--option", "step_feet=0", "--option", "floor_smoothing_s=0", "--option",
                 "support_speed=0")  # the 23rd session's lift
    for style in ("salsa", "pop"):
        a, b = now[style]["learned"], old[style]["learned"]
        assert now[style]["frames"] == 2 * 96 and now[style]["seeds"] == 2
        # the old floor put a foot on it (within millimetres: the lock and the knees come after) in every frame; the smoothed one lets the body float a little
        assert b["off_floor"] == 0.0 and b["off_floor_p99_cm"] < 0.5
        assert 0.0 <= a["off_floor"] < 0.5 and a["off_floor_p99_cm"] < 5.0
        # ...and bobs the hip less, over the same 2D (the 2D mid-hip's jerk is the lift's input, unchanged)
        assert a["hip_height_jerk"] < b["hip_height_jerk"]
        assert now[style]["root_2d_jerk"] == old[style]["root_2d_jerk"] > 0
        for r in (a, b):
            assert 0.0 <= r["foot_sliding"] <= 1.0 and r["foot_sliding_contacts"] > 0
            assert r["foot_sliding_wide_contacts"] >= r["foot_sliding_contacts"]
