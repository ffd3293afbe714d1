"""Training-pair views and damage (core.lift.views), the lifted-motion measures
(core.lift.quality) and the held-out split settings of core.lift.mocap."""

import inspect

import numpy as np
import pytest
from lift.dances import FPS, synthetic_dance

from core.data import dataset
from core.data.body25 import facing_yaw
from core.data.camera import Camera
from core.lift import mocap, quality, views
from core.lift.lifting import project
from core.skeleton import MIRROR


def _turned(joints, degrees):
    a = np.radians(degrees)
    rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    centre = joints[:, 8:9].mean(axis=0)
    return (joints - centre) @ rot.T + centre


def test_cameras_stay_within_the_yaw_range_and_are_seeded():
    joints = _turned(synthetic_dance(n=48, seed=1, yaw_amp=0.0), 70.0)
    facing = views.dancer_facing(joints)
    assert np.degrees(facing) == pytest.approx(70.0, abs=5.0)
    a = [views.sample_view(joints, np.random.default_rng(s), max_yaw=60.0) for s in range(40)]
    b = [views.sample_view(joints, np.random.default_rng(s), max_yaw=60.0) for s in range(40)]
    assert a == b
    offsets = np.array([quality.wrap_degrees(np.degrees(v.camera.yaw - facing)) for v in a])
    assert np.abs(offsets).max() <= 60.0 and np.ptp(offsets) > 60.0
    assert {v.kind for v in a} == set(views.VIEW_KINDS) and {v.mirror for v in a} == {False, True}


def test_rendered_truth_is_upright_whatever_the_elevation():
    joints = synthetic_dance(n=30, seed=2)
    centre = tuple(joints[:, 8].mean(axis=0)[:2]) + (1.2,)
    low = views.View("gan", Camera(yaw=0.4, elevation=0.0, distance=5.0, target=centre), False)
    high = views.View("wide", Camera(yaw=0.4, elevation=np.radians(20.0), distance=3.0, target=centre), False)
    _, a = views.render(joints, low)
    image, b = views.render(joints, high)
    assert np.allclose(a, b)  # the 3D truth depends on the camera's yaw only
    assert np.allclose(b[..., 2], joints[..., 2] - 1.2)
    # seen from above, the feet look closer to the hips than they are
    assert np.ptp(image[..., 1]) < np.ptp(b[..., 2])


def test_body_units_are_the_generators_and_damage_is_seeded():
    poses = views.body_units(project(synthetic_dance(n=60, seed=3)) * 3.0 + 7.0)
    assert np.allclose(poses[0, 8], 0.0)
    assert np.median(np.linalg.norm(poses[:, 1] - poses[:, 8], axis=-1)) == pytest.approx(1.0)
    assert np.array_equal(views.corrupt(poses, np.random.default_rng(0), 0.0), poses)
    a = views.corrupt(poses, np.random.default_rng(5))
    b = views.corrupt(poses, np.random.default_rng(5))
    assert np.array_equal(a, b) and not np.allclose(a, poses)
    assert np.abs(a - poses).mean() < 0.2  # damaged, still the same dance (torso lengths)


def test_torso_yaw_and_facing_agree_with_the_2d():
    joints = synthetic_dance(n=60, seed=4, yaw_amp=0.0)
    assert np.abs(quality.torso_yaw(joints)).max() < 15.0
    back = _turned(joints, 180.0)
    assert np.abs(np.abs(quality.torso_yaw(back)) - 180.0).max() < 15.0
    poses = project(joints)
    assert (quality.facing_in_2d(poses) == 1).all()
    assert (quality.facing_in_2d(project(back)) == -1).all()
    assert quality.facing_agreement(poses, joints) == 1.0
    assert quality.facing_agreement(poses, back) == 0.0
    assert quality.yaw_error(back, joints) == pytest.approx(180.0, abs=1.0)
    assert quality.yaw_jitter(joints) < 1.0
    assert np.allclose(quality.torso_yaw(joints), np.degrees(facing_yaw(joints)))


def test_depth_flips_count_sign_changes_of_clearly_deep_limbs():
    joints = synthetic_dance(n=60, seed=5)
    assert quality.depth_flips_per_second(joints, FPS) == 0.0
    flipped = joints.copy()
    elbow, wrist = 6, 7  # left forearm: point it straight at the camera, then away, frame by frame
    for t in range(60):
        flipped[t, wrist] = flipped[t, elbow] + np.array([0.0, 0.25 if t % 2 else -0.25, 0.0])
    assert quality.depth_flips_per_second(flipped, FPS) == pytest.approx(59 / 8 / 2.0)
    assert MIRROR[elbow] == 3  # the right elbow: the limb table is symmetric


def test_held_out_trials_are_split_with_the_gans_settings():
    defaults = inspect.signature(dataset.build_motion_windows).parameters
    assert defaults["val_fraction"].default == mocap.GAN_VAL_FRACTION
    assert defaults["window"].default == mocap.GAN_WINDOW
    assert defaults["seed"].default == mocap.GAN_SPLIT_SEED
    assert mocap.LIFTER_FPS == defaults["fps"].default == 24.0
