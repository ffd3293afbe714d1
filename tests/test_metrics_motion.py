"""Foot skating, smoothness, bone lengths, lifting error and normalisation on
constructed skeletons with known answers."""

import numpy as np
import pytest

from core.errors import DanceError
from core.metrics.feet import foot_skating_2d, foot_skating_3d, foot_sliding_3d, physical_foot_contact
from core.metrics.lifting_error import depth_flip_rate, mpjpe, pa_mpjpe, project_to_body_units
from core.metrics.normalise import normalise_2d, resample, torso_length, windows
from core.metrics.smoothness import bone_length_cv, high_frequency_ratio, mean_jerk
from support import STANDING

LEFT_FOOT = [14, 19, 20, 21]
FPS = 30.0


def still(frames=90):
    return np.repeat(STANDING[None], frames, axis=0)


def test_still_planted_feet_are_contacts_not_skating():
    poses2d = project_to_body_units(still())
    for result in (foot_skating_2d(poses2d, FPS), foot_skating_3d(still(), FPS)):
        assert result["contact_frames"] > 100
        assert result["skating_frames"] == 0
        assert result["ratio"] == 0.0


def test_a_planted_foot_that_slides_is_counted():
    joints = still()
    joints[:, LEFT_FOOT, 0] += 0.03 * np.arange(len(joints))[:, None]  # 3 cm per frame along the floor
    for result in (foot_skating_2d(project_to_body_units(joints), FPS), foot_skating_3d(joints, FPS)):
        left = result["per_foot"]["left"]
        assert left["skating_frames"] == left["contact_frames"] > 0
        assert result["per_foot"]["right"]["skating_frames"] == 0
        assert result["ratio"] == pytest.approx(0.5, abs=0.02)
    # how far the down feet moved, in torso lengths: the sliding foot's 3 cm a frame, the standing one's nothing
    travel = foot_skating_3d(joints, FPS)["travel"]
    assert travel == pytest.approx(0.03 * (len(joints) - 1) / torso_length(joints), rel=1e-9)
    assert foot_skating_3d(still(), FPS)["travel"] == 0.0


def test_3d_ground_can_be_found_from_the_feet():
    joints = still()
    joints[..., 2] += 0.04  # soles 4 cm above z = 0, as motion-capture markers leave them
    assert foot_skating_3d(joints, FPS)["contact_frames"] == 0
    assert foot_skating_3d(joints, FPS, ground="auto")["contact_frames"] > 100


def test_a_swinging_foot_in_the_air_is_not_a_contact():
    joints = still()
    joints[:, LEFT_FOOT, 2] += 0.3  # lifted 30 cm
    joints[:, LEFT_FOOT, 0] += 0.03 * np.arange(len(joints))[:, None]
    result = foot_skating_3d(joints, FPS)
    assert result["per_foot"]["left"]["contact_frames"] == 0
    assert result["skating_frames"] == 0


def test_a_pointed_foot_dragged_on_its_toes_slides_though_it_never_skates():
    """The skating test wants heel and toe both down; a pointed foot dragged along the floor
    on its toe (heel 8 cm up) is invisible to it and counted by the sliding test."""
    joints = still()
    joints[:, 21, 2] += 0.08  # left heel up: the foot points
    joints[:, LEFT_FOOT, 0] += 0.03 * np.arange(len(joints))[:, None]  # dragged 3 cm per frame
    skating, sliding = foot_skating_3d(joints, FPS), foot_sliding_3d(joints, FPS)
    assert skating["per_foot"]["left"]["contact_frames"] == 0
    left = sliding["per_foot"]["left"]
    assert left["skating_frames"] == left["contact_frames"] == len(joints) - 1
    assert sliding["per_foot"]["right"]["skating_frames"] == 0  # the standing foot is still
    raised = still()
    raised[:, LEFT_FOOT, 2] += 0.3  # the same drag in the air is a swing, not a slide
    raised[:, LEFT_FOOT, 0] += 0.03 * np.arange(len(raised))[:, None]
    assert foot_sliding_3d(raised, FPS)["per_foot"]["left"]["contact_frames"] == 0


def test_physical_foot_contact():
    assert physical_foot_contact(still(), FPS) == 0.0
    joints = still(60)
    t = np.arange(60) / FPS
    joints[:, :, 0] += (0.5 * np.sin(2 * np.pi * t))[:, None]  # whole body (feet too) sways
    assert physical_foot_contact(joints, FPS) > 0.0


def test_jerk_of_known_curves():
    t = np.arange(40) / FPS
    poses = np.zeros((40, 25, 2))
    poses[:, :, 0] = 3.0 * t[:, None]  # constant velocity: no jerk
    assert mean_jerk(poses, FPS) == pytest.approx(0.0, abs=1e-6)
    poses[:, :, 0] = (t ** 3)[:, None]  # x = t^3 has jerk 6
    assert mean_jerk(poses, FPS) == pytest.approx(6.0, rel=1e-6)


def test_high_frequency_ratio():
    t = np.arange(240) / 60.0
    poses = np.zeros((240, 25, 2))
    poses[:, :, 0] = np.sin(2 * np.pi * 2.0 * t)[:, None] + 0.5 * t[:, None]  # 2 Hz plus travel
    assert high_frequency_ratio(poses, 60.0) < 0.01
    poses[:, :, 1] = np.sin(2 * np.pi * 12.0 * t)[:, None]  # add 12 Hz jitter of equal power
    assert high_frequency_ratio(poses, 60.0) == pytest.approx(0.5, abs=0.05)
    assert np.isnan(high_frequency_ratio(poses[::4], 15.0))  # 15 fps cannot show 8 Hz


def test_bone_length_cv():
    assert bone_length_cv(still()) == pytest.approx(0.0, abs=1e-12)
    joints = still(10)
    scale = np.where(np.arange(10) % 2 == 0, 0.9, 1.1)
    joints = joints * scale[:, None, None]  # every bone 0.9 or 1.1 times as long
    assert bone_length_cv(joints) == pytest.approx(0.1, rel=1e-9)


def test_lifting_errors():
    truth = still(5) + np.random.default_rng(0).normal(scale=0.05, size=(5, 25, 3))
    assert mpjpe(truth * 2.0 + 1.0, truth) == pytest.approx(0.0, abs=1e-9)  # root and scale aligned
    angle = 0.5
    rot = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    rotated = truth @ rot.T * 0.7
    assert mpjpe(rotated, truth) > 0.02
    assert pa_mpjpe(rotated, truth) == pytest.approx(0.0, abs=1e-9)
    assert depth_flip_rate(truth, truth) == 0.0
    mirrored = truth.copy()
    mirrored[..., 1] = -mirrored[..., 1]  # every limb's front/back order reversed
    assert depth_flip_rate(mirrored, truth) == 1.0
    with pytest.raises(DanceError, match="differ in shape"):
        mpjpe(truth[:3], truth)


def test_normalisation_to_body_units():
    poses2d = project_to_body_units(still(3))
    assert poses2d[0, 8] == pytest.approx([0.0, 0.0])
    assert torso_length(poses2d) == pytest.approx(1.0)
    assert poses2d[0, 0, 1] > poses2d[0, 1, 1] > 0  # nose above neck above hip: y up
    assert poses2d[0, 5, 0] > 0  # dancer's left shoulder on the viewer's right
    pixels = np.stack([400 + 200 * STANDING[:, 0], 900 - 200 * STANDING[:, 2]], axis=-1)[None].repeat(4, 0)
    assert np.allclose(normalise_2d(pixels, y_down=True), poses2d[:1].repeat(4, 0))
    ramp = np.arange(7, dtype=float)[:, None, None] * np.ones((7, 25, 2))
    assert np.allclose(resample(ramp, 60, 30)[:, 0, 0], [0, 2, 4, 6])
    assert windows(np.zeros((100, 25, 2)), 64, 32).shape == (2, 64, 25, 2)
    with pytest.raises(DanceError, match="BODY_25"):
        normalise_2d(np.zeros((10, 18, 2)))
