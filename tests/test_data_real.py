"""Checks on the real CMU trials when ../shared/data/cmu is present (skipped if not):
body size, frame rates (joint speeds) and that the glitch repair leaves real motion."""

import os

import numpy as np
import pytest

from core.data import cmu
from core.data.asf_amc import load_asf_amc
from core.data.body25 import to_body25
from core.data.repair import repair_glitches
from core.data.resample import resample
from core.data.stats import body_height, joint_speeds
from core.skeleton import JOINT_INDEX as J

CMU_DIR = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "data", "cmu")
if not os.path.isdir(CMU_DIR):
    CMU_DIR = "/work/shared/data/cmu"
pytestmark = pytest.mark.skipif(not os.path.isfile(os.path.join(CMU_DIR, "05.asf")),
                                reason="CMU motion data not present")


@pytest.mark.parametrize("trial", ["05_05", "60_10", "18_15"])
def test_cmu_trial_is_a_plausible_human_at_the_right_rate(trial):
    subject = trial.split("_")[0]
    fps = cmu.trial_fps(trial)
    motion = load_asf_amc(os.path.join(CMU_DIR, f"{subject}.asf"), os.path.join(CMU_DIR, f"{trial}.amc"), fps)
    body = to_body25(motion)
    assert 1.3 < body_height(body[:50]) < 1.9  # standing head-to-toe, metres
    torso = np.median(np.linalg.norm(body[:, J["Neck"]] - body[:, J["MidHip"]], axis=-1))
    assert 0.4 < torso < 0.65
    fixed, replaced, _ = repair_glitches(body, fps)
    assert replaced < 0.02 * body.shape[0] * body.shape[1]  # a repair of a few joint-frames, not a rewrite
    speeds = joint_speeds(resample(fixed, fps, 24), 24)
    assert speeds.max() < 10.0  # m/s, the limit the data README gives for real joints
    assert np.percentile(speeds, 50) > 0.05  # and it does move


def test_cmu_table_covers_the_folder():
    trials, unknown = cmu.find_trials(CMU_DIR)
    styles = {t[1] for t in trials}
    assert styles == {"ballet", "salsa", "pop"} and not unknown
    assert {cmu.split_group("60_03"), cmu.split_group("61_03")} == {"60+61_03"}
