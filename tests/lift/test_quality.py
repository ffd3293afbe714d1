import numpy as np

from core.lift import quality
from core.lift.lifting import DEFAULT_REST_JOINTS
from core.skeleton import JOINT_INDEX as J


def _toes_turned(joints, side, degrees):
    """The foot's toes turned about the ankle's left-right (X) axis, toes down for degrees > 0."""
    out = joints.copy()
    a = np.radians(degrees)
    turn = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(a), -np.sin(a)], [0.0, np.sin(a), np.cos(a)]])
    ankle = out[J[side + "Ankle"]]
    for name in ("BigToe", "SmallToe"):
        out[J[side + name]] = ankle + turn @ (out[J[side + name]] - ankle)
    return out


def test_foot_pitch_reads_how_far_each_foot_points_down_and_which_foot():
    rest = DEFAULT_REST_JOINTS
    toes = 0.5 * (rest[J["LBigToe"]] + rest[J["LSmallToe"]]) - rest[J["LAnkle"]]
    assert toes[1] < 0  # the rest pose's toes point at the camera (-Y), so turning about X pitches them
    level = quality.foot_pitch(rest[None])[0]
    down = quality.foot_pitch(_toes_turned(rest, "L", 25.0)[None])[0]
    up = quality.foot_pitch(_toes_turned(rest, "R", -30.0)[None])[0]
    assert np.allclose(down - level, [25.0, 0.0], atol=0.2)  # the left foot alone, by the turn (its toes lie a little outside the ankle)
    assert np.allclose(up - level, [0.0, -30.0], atol=0.2)  # toes up read negative
    assert quality.foot_pitch(np.repeat(rest[None], 5, axis=0)).shape == (5, 2)


def _standing_still(frames=48):
    joints = np.repeat(DEFAULT_REST_JOINTS[None], frames, axis=0).copy()
    joints[..., 2] -= joints[:, [J["LHeel"], J["RHeel"], J["LBigToe"], J["RBigToe"]], 2].min()
    return joints


def test_the_hip_jerk_reads_a_bob_and_not_a_steady_rise():
    fps = 24.0
    still = _standing_still()
    t = np.arange(len(still)) / fps
    rising, bobbing = still.copy(), still.copy()
    rising[..., 2] += 0.2 * t[:, None]  # straight up at 0.2 m/s: no jerk
    bobbing[..., 2] += 0.02 * np.sin(2 * np.pi * 4.0 * t)[:, None]  # 2 cm at 4 Hz
    assert quality.hip_height_jerk(still, fps) == 0.0
    assert quality.hip_height_jerk(rising, fps) < 1e-6
    torso = np.linalg.norm(still[0, J["Neck"]] - still[0, J["MidHip"]])
    # the sine's third derivative averages 2/pi of its peak, (2 pi 4)^3 * 0.02 m, in torso lengths (sampled at 24 fps)
    expected = 2 / np.pi * (2 * np.pi * 4.0) ** 3 * 0.02 / torso
    assert 0.7 * expected < quality.hip_height_jerk(bobbing, fps) < 1.05 * expected
    assert quality.height_jerk(bobbing[:, J["MidHip"], 2] / torso, fps) == quality.hip_height_jerk(bobbing, fps)


def test_off_floor_counts_the_frames_where_no_foot_is_near_the_floor():
    joints = _standing_still(100)
    joints[10:30, :, 2] += 0.03  # a 3 cm hop over 20 frames
    joints[50:55, :, 2] += 0.005  # half a centimetre: still on the floor
    share, p99 = quality.off_floor(joints)
    assert share == 0.2
    assert abs(p99 - 0.03) < 1e-9
    assert np.allclose(quality.lowest_foot_height(joints)[[0, 10, 50]], [0.0, 0.03, 0.005])
