"""The generator's camera looks down at the dancer (core.lift.perspective): its downward look is
taken out of the lifted bones, so a flat foot seen from the GAN rig's camera lifts flat."""

import numpy as np
import pytest

from core.data.camera import Camera
from core.errors import DanceError
from core.lift import lifting, perspective, views
from core.lift.lifting import DEFAULT_REST_JOINTS, J, LiftOptions, bone_lengths, lift

FPS = 24.0


def _standing_with_arm_swings(n=96):
    """The rest skeleton, feet flat on the floor, arms swinging up and down (metres)."""
    t = np.arange(n) / FPS
    truth = np.repeat(DEFAULT_REST_JOINTS[None], n, axis=0).copy()
    for side, sign in (("L", 1.0), ("R", -1.0)):
        shoulder = truth[0, J[side + "Shoulder"]]
        angle = 0.6 + 0.5 * np.sin(2 * np.pi * 0.5 * t + sign)
        for joint, reach in (("Elbow", 0.29), ("Wrist", 0.55)):
            truth[:, J[side + joint]] = shoulder + reach * np.stack(
                [sign * np.sin(angle), -0.1 * np.sin(angle), -np.cos(angle)], axis=-1)
    return truth


def _heel_rise(joints):
    """Mean height of the heels above the big toes, torso lengths."""
    torso = np.median(lifting.torso_length(joints))
    return float(np.mean([joints[:, J[s + "Heel"], 2] - joints[:, J[s + "BigToe"], 2] for s in "LR"]) / torso)


def test_untilt_recovers_a_bone_seen_from_above():
    camera = perspective.ViewCamera(height=3.4, distance=10.7)
    rng = np.random.default_rng(0)
    true = rng.normal(size=(50, 24, 3))
    true /= np.linalg.norm(true, axis=-1, keepdims=True)
    heights = rng.uniform(0.0, 3.5, size=(50, 24))
    theta = camera.ray_angles(heights)
    seen = true.copy()
    seen[..., 2] = true[..., 2] * np.cos(theta) + true[..., 1] * np.sin(theta)  # farther shows higher
    seen /= np.linalg.norm(seen, axis=-1, keepdims=True)
    assert np.allclose(perspective.untilt(seen, heights, camera), true, atol=1e-9)
    assert camera.ray_angles(0.0) > camera.ray_angles(3.0) > 0.0  # steepest at the feet


def test_the_rig_camera_looks_down_at_the_feet_by_about_18_degrees():
    camera = perspective.rig_camera()
    assert np.degrees(camera.ray_angles(0.0)) == pytest.approx(17.6, abs=0.5)
    assert perspective.camera_named("generator") == camera and perspective.camera_named("level") is None


@pytest.mark.parametrize("yaw", [0.0, 30.0, -40.0])
def test_a_flat_foot_seen_by_the_generators_camera_lifts_flat(yaw):
    truth = _standing_with_arm_swings()
    camera = Camera(yaw=np.radians(yaw), elevation=np.radians(5.0), distance=5.25, target=(0.0, 0.0, 1.2))
    image, avatar = views.render(truth, views.View(kind="gan", camera=camera, mirror=False))
    poses = views.body_units(image)
    lengths = np.median(bone_lengths(avatar), axis=0)
    level = lift(poses, lengths, FPS, LiftOptions(camera="level")).joints
    default = lift(poses, lengths, FPS).joints
    error = {name: np.linalg.norm((j - j[:, 8:9]) - (avatar - avatar[:, 8:9]), axis=-1).mean()
             for name, j in (("level", level), ("default", default))}
    assert _heel_rise(level) > 0.07  # taken as drawn, the view's look down raises the heels
    assert abs(_heel_rise(default)) < 0.5 * _heel_rise(level)
    assert error["default"] < error["level"]


def test_unknown_camera_is_a_clear_error():
    poses = views.body_units(_standing_with_arm_swings(24)[..., [0, 2]])
    with pytest.raises(DanceError, match="lifting camera 'drone'.*generator, level"):
        lift(poses, bone_lengths(DEFAULT_REST_JOINTS), FPS, LiftOptions(camera="drone"))


def test_the_evaluation_lifts_its_level_real_windows_as_drawn():
    from core.metrics.suite import lift_windows

    truth = _standing_with_arm_swings()
    window = views.body_units(truth[..., [0, 2]])[None]  # a level orthographic front view, as real_data's
    level = lift_windows(window, FPS, camera="level")[0]
    generator = lift_windows(window, FPS)[0]
    assert abs(_heel_rise(level)) < 0.03
    assert _heel_rise(generator) < _heel_rise(level) - 0.05  # the generator's camera would tip the toes up
