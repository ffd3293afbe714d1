"""The learned lifter (the default of lift()): the shipped weights on synthetic dances with
known 3D truth, the numpy runtime's frame handling, and clear errors for bad weights."""

import numpy as np
import pytest
from lift.dances import FPS, synthetic_dance

from core.errors import DanceError
from core.lift import learned, lifting, quality
from core.lift.lifting import DEFAULT_REST_JOINTS, LiftOptions, bone_lengths, lift, project
from core.paths import DEFAULT_LIFTER
from core.weights import save_weights

LENGTHS = bone_lengths(DEFAULT_REST_JOINTS)


def _root_relative(joints):
    return joints - joints[:, 8:9]


@pytest.fixture(scope="module")
def dance():
    truth = synthetic_dance(n=450, seed=3)
    poses = project(truth)
    return truth, poses, lift(poses, LENGTHS, FPS, LiftOptions(lock_feet=False))


def test_shipped_lifter_is_the_default_and_small():
    lifter = learned.load_lifter(DEFAULT_LIFTER)
    assert lifter.meta["kind"] == "lifter" and lifter.fps == 24.0
    assert 27 <= lifter.receptive_field <= 243
    params = sum(w.size for w in lifter.w.values())
    assert params < 4_000_000  # 13 MB as float32 in the extension; its speed is benchmarked (eval_lifting --bench)
    poses = project(synthetic_dance(n=60, seed=4))
    default = lift(poses, LENGTHS, FPS).joints
    explicit = lift(poses, LENGTHS, FPS, LiftOptions(method="learned", weights=DEFAULT_LIFTER)).joints
    heuristic = lift(poses, LENGTHS, FPS, LiftOptions(method="heuristic")).joints
    assert np.array_equal(default, explicit)
    assert not np.allclose(default, heuristic)


def test_learned_depth_beats_flat_and_gets_limb_order_right(dance):
    # This synthetic dance is the heuristic's home ground (its own rest skeleton, an
    # orthographic view, smooth sine motion): there the heuristic is at 20-23 mm and the
    # learned lifter at ~80 mm; on held-out motion capture it is the other way round
    # (assets/models/lifter.md). Here: depth clearly better than none, limbs mostly right.
    truth, poses, lifted = dance
    flat = np.zeros_like(truth)
    flat[..., [0, 2]] = poses * lifting.torso_length(DEFAULT_REST_JOINTS)
    err = np.linalg.norm(_root_relative(lifted.joints) - _root_relative(truth), axis=-1).mean()
    err_flat = np.linalg.norm(_root_relative(flat) - _root_relative(truth), axis=-1).mean()
    assert err < 0.65 * err_flat, (err, err_flat)
    dz_true, length = quality.limb_depths(truth)
    dz_pred, _ = quality.limb_depths(lifted.joints)
    clear = np.abs(dz_true) > 0.3 * length
    assert ((np.sign(dz_true) != np.sign(dz_pred)) & clear).sum() / clear.sum() < 0.15


def test_learned_keeps_target_lengths_faces_the_camera_and_never_flips(dance):
    truth, poses, lifted = dance
    assert np.isfinite(lifted.joints).all()
    assert np.allclose(bone_lengths(lifted.joints), LENGTHS[None], atol=1e-9)
    assert quality.facing_agreement(poses, lifted.joints) > 0.95
    assert quality.yaw_error(lifted.joints, truth) < 20.0
    assert quality.depth_flips_per_second(lifted.joints, FPS) == 0.0
    # the synthetic dancer's left is +X and its face and toes point to -Y
    j = lifted.joints
    assert (j[:, lifting.J["LShoulder"], 0] > j[:, lifting.J["RShoulder"], 0]).mean() > 0.95
    assert (j[:, lifting.J["Nose"], 1] < j[:, lifting.J["Neck"], 1]).mean() > 0.95


def test_learned_output_stands_on_the_floor_with_locked_feet():
    truth = synthetic_dance(n=240, seed=5)
    lifted = lift(project(truth), LENGTHS, FPS)
    torso = float(lifting.torso_length(lifting.DEFAULT_REST_JOINTS[None])[0])
    # on the floor, or a little above it where the smoothed floor or a step leaves it
    assert lifted.foot_height.min() > -1e-6
    assert lifted.foot_height.max() <= (lifting.MAX_FLOOR_FLOAT + lifting.SUPPORT_HEIGHTS[1]) * torso
    assert np.median(lifted.foot_height) < 1e-6
    assert lifted.contacts.any()
    assert np.allclose(bone_lengths(lifted.joints), LENGTHS[None], atol=1e-6)


def test_other_frame_rates_and_short_clips():
    truth = synthetic_dance(n=240, seed=6)  # 30 fps
    at30 = lift(project(truth), LENGTHS, 30.0, LiftOptions(lock_feet=False)).joints
    at15 = lift(project(truth[::2]), LENGTHS, 15.0, LiftOptions(lock_feet=False)).joints
    assert at30.shape == (240, 25, 3) and at15.shape == (120, 25, 3)
    # the same motion at half the frame rate lifts to nearly the same poses
    gap = np.linalg.norm(_root_relative(at30[::2]) - _root_relative(at15), axis=-1).mean()
    assert gap < 0.05, gap
    for n in (1, 2, 5):
        short = lift(project(truth[:n]), LENGTHS, 30.0).joints
        assert short.shape == (n, 25, 3) and np.isfinite(short).all()


def test_learned_lifting_is_deterministic():
    poses = project(synthetic_dance(n=90, seed=2))
    a, b = lift(poses, LENGTHS, FPS), lift(poses, LENGTHS, FPS)
    assert np.array_equal(a.joints, b.joints)


def test_runtime_pads_the_edges_so_every_frame_has_a_prediction():
    lifter = learned.load_lifter(DEFAULT_LIFTER)
    poses = project(synthetic_dance(n=50, seed=8))
    out = lifter.predict(poses, 24.0)
    assert out.shape == (50, 25, 3)
    assert np.allclose(out[:, 8], 0.0)
    assert np.isfinite(out).all()


def test_bad_weights_files_give_clear_errors(tmp_path):
    poses = project(synthetic_dance(n=20))
    with pytest.raises(DanceError, match="lifter weights not found.*heuristic"):
        lift(poses, LENGTHS, FPS, LiftOptions(weights=str(tmp_path / "missing.npz")))
    shapes = learned.layer_shapes(8, (3, 3))
    arrays = {name: np.zeros(shape, np.float32) for name, shape in shapes.items()}
    arrays["block0.dilated.w"] = np.zeros((8, 8, 5), np.float32)
    path = str(tmp_path / "bad.npz")
    save_weights(path, arrays, {"kind": "lifter", "architecture_version": 1, "channels": 8,
                                "filter_widths": [3, 3], "fps": 24.0})
    with pytest.raises(DanceError, match=r"block0.dilated.w' has shape \(8, 8, 5\), expected \(8, 8, 3\)"):
        learned.load_lifter(path)
    other = str(tmp_path / "generator.npz")
    save_weights(other, {"x": np.zeros(3)}, {"kind": "generator", "architecture_version": 1})
    with pytest.raises(DanceError, match="expected 'lifter' weights"):
        learned.load_lifter(other)
    still = np.zeros((20, 25, 2))
    with pytest.raises(DanceError, match="neck and mid-hip coincide"):
        lift(still, LENGTHS, FPS)
