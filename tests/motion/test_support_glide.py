import numpy as np
import pytest
from support import STANDING

from core.cli.generate import DEFAULT_GENERATOR

from core.motion.generate import generate_dance
from core.motion.runtime import GeneratorRuntime
from core.motion.support_glide import glide_offset, hold_support, support_glide, support_weights
from core.music.timeline import single_style
from core.skeleton import JOINT_INDEX as J

FPS = 24.0
LEFT_FOOT = [J["LAnkle"], J["LHeel"], J["LBigToe"], J["LSmallToe"]]
RIGHT_FOOT = [J["RAnkle"], J["RHeel"], J["RBigToe"], J["RSmallToe"]]
LEFT_SOLE = [J["LHeel"], J["LBigToe"]]


def front_view(frames):
    """The standing skeleton seen from the front in body units (x right, y up, torso 1)."""
    pose = STANDING[:, [0, 2]] / 0.5
    pose = pose - pose[J["MidHip"]]
    return np.repeat(pose[None], frames, axis=0)


def raise_right_foot(poses, start, end, height=0.6):
    t = np.arange(len(poses))
    up = np.clip(np.sin(np.pi * (t - start) / (end - start)), 0, None) * ((t >= start) & (t < end))
    poses[:, RIGHT_FOOT, 1] += height * up[:, None]
    poses[:, J["RKnee"], 1] += 0.5 * height * up
    return up


def gliding_on_one_foot(frames=96, speed=0.04, start=24, end=72):
    """The right foot raised over frames start..end while the whole body, the left (standing)
    foot with it, travels right at `speed` torso lengths a frame: a glide on one foot."""
    poses = front_view(frames)
    raise_right_foot(poses, start, end)
    travel = speed * np.clip(np.arange(frames) - start, 0, end - start)
    poses[:, :, 0] += travel[:, None]
    return poses


def test_the_raised_foot_makes_the_low_one_the_only_support():
    poses = front_view(96)
    up = raise_right_foot(poses, 24, 72)
    weights = support_weights(poses, FPS)
    assert np.all(weights["right"] == 0)
    assert weights["left"][48] == 1.0  # right foot 0.6 torso lengths up
    np.testing.assert_array_equal(weights["left"][up == 0], 0.0)  # both feet down: no only support


def test_a_foot_that_is_the_only_support_no_longer_glides_with_the_body():
    poses = gliding_on_one_foot(frames=240, start=96, end=144)  # 10 s, the glide in the middle
    held, _ = hold_support(poses, FPS)
    travel = lambda p, a, b: abs(p[b, LEFT_SOLE, 0].mean() - p[a, LEFT_SOLE, 0].mean())  # noqa: E731
    assert travel(poses, 108, 132) > 0.9  # 24 frames at 0.04
    assert travel(held, 108, 132) < 0.1 * travel(poses, 108, 132)  # the slow recentring is all that is left
    # the pose is kept: every joint moves by the same shift
    np.testing.assert_allclose(held - held[:, J["MidHip"]][:, None], poses - poses[:, J["MidHip"]][:, None],
                               atol=1e-12)
    np.testing.assert_array_equal(held[..., 1], poses[..., 1])


def test_a_lean_over_the_standing_foot_and_a_step_on_both_feet_are_left_alone():
    lean = front_view(96)
    raise_right_foot(lean, 24, 72)
    sway = 0.3 * np.sin(np.pi * np.arange(96) / 48)
    moving = [j for j in range(25) if j not in LEFT_FOOT]
    lean[:, moving, 0] += sway[:, None]  # the body moves over a foot that stays
    np.testing.assert_array_equal(glide_offset(lean, FPS), 0.0)
    shuffle = front_view(96)  # both feet down, the body and feet travelling: not one foot's glide
    shuffle[:, :, 0] += 0.02 * np.arange(96)[:, None]
    np.testing.assert_array_equal(glide_offset(shuffle, FPS), 0.0)


def test_glides_one_way_all_song_long_do_not_walk_the_dancer_away():
    frames = int(120 * FPS)
    poses = front_view(frames)
    t = np.arange(frames)
    phase = t % 48  # every 2 s: 1 s gliding right on the left foot, 1 s back on both feet
    for start in range(0, frames, 48):
        raise_right_foot(poses, start, min(start + 24, frames))
    step = np.where(phase < 24, 0.02, -0.02)
    poses[:, :, 0] += np.cumsum(step)[:, None]
    offset = glide_offset(poses, FPS)
    # without the recentring the glides taken off (0.46 torso lengths every 2 s) would add up to 28
    assert np.abs(offset).max() < 1.0
    assert np.abs(offset[-int(10 * FPS):]).mean() < 0.5


@pytest.fixture(scope="module")
def shipped():
    return GeneratorRuntime.load(DEFAULT_GENERATOR)


def test_generated_dances_keep_their_only_support_from_gliding(shipped):
    """The shipped generator's ballet: while one foot is raised, the other and the hip travel
    sideways together far less with the step than without (foot_lock off skips it)."""
    def shared_glide(poses):
        return np.abs(support_glide(poses, FPS)).sum()

    kept, held = [], []
    for seed in range(2):
        timeline = single_style(12.0, "ballet")
        on = generate_dance(shipped, 12.0, seed, timeline, fps=FPS)
        raw = generate_dance(shipped, 12.0, seed, timeline, fps=FPS, foot_lock=False)
        kept.append(shared_glide(raw.poses))
        held.append(shared_glide(on.poses))
    assert sum(kept) > 0.5  # torso lengths of glide in 24 s of ballet without it
    assert sum(held) < 0.5 * sum(kept), (kept, held)
