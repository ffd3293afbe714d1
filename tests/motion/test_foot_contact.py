import numpy as np
import pytest
from support import STANDING

from core.metrics.feet import foot_skating_2d
from core.motion.foot_contact import (
    BLEND_FRAMES,
    LAND_FRAMES,
    RAMP_FRAMES,
    SHORT_PLANT_FRAMES,
    carry_knee,
    contact_frames,
    lock_feet,
)
from core.skeleton import JOINT_INDEX as J

FPS = 24.0
LEFT_FOOT = [J["LAnkle"], J["LHeel"], J["LBigToe"], J["LSmallToe"]]
RIGHT_FOOT = [J["RAnkle"], J["RHeel"], J["RBigToe"], J["RSmallToe"]]


def front_view(frames):
    """The standing skeleton seen from the front in body units (x right, y up, torso 1)."""
    pose = STANDING[:, [0, 2]] / 0.5
    pose = pose - pose[J["MidHip"]]
    return np.repeat(pose[None], frames, axis=0)


def sliding_left_foot(frames=96):
    """Both feet on the floor; the left foot slides slowly sideways (skates), the right one
    lifts off and comes back down in the middle; the hips sway."""
    poses = front_view(frames)
    t = np.arange(frames)
    poses[:, :, 0] += 0.05 * np.sin(2 * np.pi * t / 48)[:, None]  # body sway
    poses[:, LEFT_FOOT, 0] += (0.03 * t)[:, None] - 0.05 * np.sin(2 * np.pi * t / 48)[:, None]
    lift = np.clip(np.sin(np.pi * (t - 36) / 24), 0, None) * ((t >= 36) & (t < 60))
    poses[:, RIGHT_FOOT, 1] += 0.6 * lift[:, None]
    poses[:, J["RKnee"], 1] += 0.3 * lift
    return poses


def test_a_sliding_planted_foot_stays_put_and_the_knee_follows():
    poses = sliding_left_foot()
    before = foot_skating_2d(poses, FPS)["ratio"]
    out, contacts = lock_feet(poses, FPS)
    assert contacts["left"].mean() > 0.4  # cut into plants with steps between: it drifts 2.9 torso lengths
    inside = np.nonzero(contacts["left"])[0]
    steps = np.abs(np.diff(out[inside][:, LEFT_FOOT, 0], axis=0))
    contiguous = np.diff(inside) == 1
    assert steps[contiguous].max() < 1e-3  # held still in every contact frame (skating counts 0.025)
    after = foot_skating_2d(out, FPS)["ratio"]
    # the steps between the plants are taken in the air, not slid along the floor
    assert before > 0.5 and after < 0.1 * before, (before, after)
    length = lambda p, a, b: np.linalg.norm(p[:, J[a]] - p[:, J[b]], axis=-1)  # noqa: E731
    # the knee moves with the leg: thigh and shin change by one factor, the bend is kept
    scale = length(out, "LHip", "LKnee") / length(poses, "LHip", "LKnee")
    np.testing.assert_allclose(length(out, "LKnee", "LAnkle") / length(poses, "LKnee", "LAnkle"), scale, rtol=1e-4)
    assert 0.8 < scale.min() and scale.max() < 1.25

    def bend(p):
        thigh, shin = p[:, J["LKnee"]] - p[:, J["LHip"]], p[:, J["LAnkle"]] - p[:, J["LKnee"]]
        return np.arctan2(np.cross(thigh, shin), np.einsum("ti,ti->t", thigh, shin))
    np.testing.assert_allclose(bend(out), bend(poses), atol=1e-4)
    untouched = [j for j in range(25) if j not in LEFT_FOOT + RIGHT_FOOT + [J["LKnee"], J["RKnee"]]]
    assert np.array_equal(out[:, untouched], poses[:, untouched].astype(np.float32))


def test_a_foot_in_the_air_is_not_locked():
    poses = sliding_left_foot()
    contacts = contact_frames(poses, FPS)
    assert not contacts["right"][42:54].any()  # lifted 0.6 torso lengths: a step, not a plant
    out, locked = lock_feet(poses, FPS)
    # frames further from any plant than the ease (LAND_FRAMES + BLEND_FRAMES) and the ramp of
    # a lift out of it (a foot sliding low in the ease is lifted) are left alone
    plants = np.nonzero(locked["right"])[0]
    reach = LAND_FRAMES + BLEND_FRAMES + RAMP_FRAMES
    free = np.array([np.abs(plants - f).min() > reach for f in range(len(poses))])
    assert free[42:54].any()
    np.testing.assert_allclose(out[free][:, RIGHT_FOOT], poses[free][:, RIGHT_FOOT], atol=1e-6)


def test_fast_sweep_low_over_the_floor_is_not_a_plant():
    poses = front_view(48)
    poses[:, LEFT_FOOT, 0] += (0.2 * np.arange(48))[:, None]  # 0.2 torso lengths a frame
    assert not contact_frames(poses, FPS)["left"].any()


def test_a_foot_landing_while_it_travels_is_held_where_it_lands():
    """The left foot swings in the air, touches the floor for 6 frames while it travels
    half a torso length, and swings on: a landing. It is held where it touches down (held
    whole, though it slid further than a plant may drift: lifting it instead failed where
    landings are the lowest points around, as in ballet's leaps) and moves in the air."""
    poses = front_view(72)
    t = np.arange(72)
    poses[:, LEFT_FOOT, 0] += (0.5 * np.clip((t - 34) / 6.0, 0.0, 1.0))[:, None]
    down = (t >= 34) & (t <= 40)
    poses[:, LEFT_FOOT, 1] += np.where(down, 0.0, 0.3)[:, None]
    poses[:, J["LKnee"], 1] += np.where(down, 0.0, 0.15)
    before = foot_skating_2d(poses, FPS)
    out, contacts = lock_feet(poses, FPS)
    assert before["skating_frames"] >= 4 and foot_skating_2d(out, FPS)["skating_frames"] == 0
    held = np.nonzero(contacts["left"])[0]
    assert held.min() <= 35 and held.max() >= 38 and held.max() - held.min() <= SHORT_PLANT_FRAMES
    assert np.ptp(out[held][:, LEFT_FOOT, 0], axis=0).max() < 1e-6  # still while it is down
    reach = LAND_FRAMES + BLEND_FRAMES + RAMP_FRAMES
    far = (t < held.min() - reach) | (t > held.max() + reach)
    np.testing.assert_allclose(out[far][:, LEFT_FOOT], poses[far][:, LEFT_FOOT], atol=1e-6)  # in the air, left be
    np.testing.assert_allclose(out[:, RIGHT_FOOT, 0], poses[:, RIGHT_FOOT, 0], atol=1e-6)  # the still foot stays


def test_knee_turns_and_scales_with_the_hip_to_ankle_line():
    hip = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    knee = np.array([[0.3, -0.8], [0.3, -0.8], [1.2, 1.0]])
    before = np.array([[0.0, -1.6], [0.0, -1.6], [1.0, 1.0]])  # the last: ankle on the hip
    after = np.array([[0.0, -1.6], [0.0, -0.8], [1.0, 0.5]])
    out = carry_knee(hip, knee, before, after)
    np.testing.assert_allclose(out[0], knee[0])  # a foot that did not move leaves the knee
    np.testing.assert_allclose(out[1], [0.15, -0.4], atol=1e-9)  # half as far: half the leg, same bend
    np.testing.assert_allclose(out[2], knee[2])
    turned = carry_knee(hip[:1], knee[:1], before[:1], np.array([[1.6, 0.0]]))  # a quarter turn
    np.testing.assert_allclose(turned[0], [0.8, 0.3], atol=1e-9)


@pytest.mark.parametrize("frames", [1, 2, 5])
def test_short_sequences(frames):
    out, contacts = lock_feet(front_view(frames), FPS)
    assert out.shape == (frames, 25, 2) and np.isfinite(out).all()
    assert contacts["left"].shape == (frames,)
