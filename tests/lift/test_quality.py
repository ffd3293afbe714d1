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
