"""Capture-glitch repair and the root-motion statistics."""

import numpy as np

from core.data.normalise import normalise
from core.data.repair import repair_glitches
from core.data.stats import foot_skating, root_motion
from core.skeleton import JOINT_INDEX as J


def test_a_flipped_limb_between_two_jumps_is_interpolated():
    fps = 120
    t = np.arange(240) / fps
    pos = np.zeros((240, 2, 3))
    pos[:, 0, 0] = np.sin(2 * np.pi * t)  # smooth: 6.3 m/s peak, left alone
    pos[:, 1, 0] = 0.5 * t
    truth = pos.copy()
    pos[100:110, 1, 2] += 0.4  # flipped for 10 frames: 48 m/s jumps in and out
    fixed, replaced, unpaired = repair_glitches(pos, fps)
    assert replaced == 10 and unpaired == 0
    np.testing.assert_allclose(fixed, truth, atol=1e-9)
    # a single fast event with no return jump is left as it is, and counted
    step = truth.copy()
    step[150:, 1, 2] += 0.4
    fixed, replaced, unpaired = repair_glitches(step, fps)
    assert replaced == 0 and unpaired == 1
    np.testing.assert_allclose(fixed, step)


def _walker(frames=64, speed=0.05):
    pose = np.zeros((25, 2))
    pose[J["Neck"]] = (0, 1.0)
    for side, s in (("L", 1), ("R", -1)):
        pose[J[side + "Hip"]] = (0.2 * s, 0)
        pose[J[side + "Ankle"]] = (0.2 * s, -0.9)
        pose[J[side + "Heel"]] = (0.2 * s, -1.0)
        pose[J[side + "BigToe"]] = (0.3 * s, -1.0)
    seq = np.repeat(pose[None], frames, axis=0)
    seq[:, :, 0] += speed * np.arange(frames)[:, None]  # slides: feet on the ground moving
    return seq


def test_root_motion_and_skating_tell_the_normalisations_apart():
    windows = np.stack([_walker(), _walker(speed=0.04)])
    rw, _ = normalise(windows, "root_window")
    bb, _ = normalise(windows, "bbox")
    real = root_motion(rw, "root_window")
    boxed = root_motion(bb, "bbox")
    assert real["travel"]["mean"] > 1.0 and boxed["travel"]["mean"] < 0.01
    skate = foot_skating(rw, 24, "root_window")
    assert skate["ratio"] > 0.9 and skate["contact_frames"] > 0
    assert foot_skating(bb, 24, "bbox")["ratio"] == 0.0  # sliding erased along with the travel
