import numpy as np
import pytest

from core import skeleton
from core.errors import DanceError
from core.motion.generate import generate_dance
from core.motion.midpoints import centre_limbs, midpoint_error
from core.motion.runtime import GeneratorRuntime
from core.music.timeline import single_style
from core.train.export import random_generator_weights

J = skeleton.JOINT_INDEX
TORSO_AND_HEAD = [J[n] for n in ("Nose", "Neck", "MidHip", "REye", "LEye", "REar", "LEar")]
LIMB_BONES = [(p, c) for c, p in enumerate(skeleton.PARENTS) if p not in (-1, J["Neck"], J["MidHip"], J["Nose"])
              and c not in TORSO_AND_HEAD]


def skewed_poses(seed=0, frames=40):
    """Poses whose neck and mid-hip sit off their pairs' midpoints, as the generator's did."""
    rng = np.random.default_rng(seed)
    poses = rng.normal(size=(frames, 25, 2))
    poses[:, J["MidHip"]] += [0.05, -0.03]
    poses[:, J["Neck"]] += [-0.04, 0.02]
    return poses


def test_neck_and_mid_hip_end_on_their_pairs_midpoints():
    poses = skewed_poses()
    assert midpoint_error(poses).min() > 0.01
    fixed = centre_limbs(poses)
    assert midpoint_error(fixed).max() < 1e-12


def test_torso_stays_and_limbs_move_rigidly():
    poses = skewed_poses(1)
    fixed = centre_limbs(poses)
    np.testing.assert_array_equal(fixed[:, TORSO_AND_HEAD], poses[:, TORSO_AND_HEAD])
    for parent, child in LIMB_BONES:  # every bone inside an arm or a leg keeps its vector
        np.testing.assert_allclose(fixed[:, child] - fixed[:, parent], poses[:, child] - poses[:, parent], atol=1e-12)
    for right, left in (("RHip", "LHip"), ("RShoulder", "LShoulder")):  # the hip and shoulder lines too
        np.testing.assert_allclose(fixed[:, J[right]] - fixed[:, J[left]], poses[:, J[right]] - poses[:, J[left]],
                                   atol=1e-12)
    assert np.abs(fixed[:, J["LAnkle"]] - poses[:, J["LAnkle"]]).max() > 0.01  # the feet came with the hips


def test_poses_that_hold_the_definition_are_unchanged_and_the_step_is_idempotent():
    once = centre_limbs(skewed_poses(2))
    np.testing.assert_allclose(centre_limbs(once), once, atol=1e-12)


def test_every_generated_frame_holds_the_definition(tmp_path):
    runtime = GeneratorRuntime.load(random_generator_weights(tmp_path / "g.npz", seed=4))
    for style in runtime.style_names:
        dance = generate_dance(runtime, 6.0, 3, single_style(6.0, style), fps=30.0, beats=np.arange(0.25, 6.0, 0.5))
        assert midpoint_error(dance.poses).max() < 1e-5, style  # through equaliser, beat sync and planted feet


def test_a_pose_array_without_25_joints_is_refused():
    with pytest.raises(DanceError, match="25 joints"):
        centre_limbs(np.zeros((10, 18, 2)))
