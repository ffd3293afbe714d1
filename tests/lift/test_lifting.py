"""Lifting 2D body-unit poses to 3D on synthetic skeletons with known 3D truth."""

import numpy as np
import pytest

from core.errors import DanceError
from core.lift import lifting
from core.lift.lifting import DEFAULT_REST_JOINTS, ORDER, J, LiftOptions, bone_lengths, lift, project

FPS = 30.0


def _rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    out = np.repeat(np.eye(3)[None], len(angle), axis=0)
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    sign = -1.0 if axis == 1 else 1.0  # R_y has the sine signs swapped
    out[:, i, i], out[:, i, j], out[:, j, i], out[:, j, j] = c, -s * sign, s * sign, c
    return out


def _wave(rng, n, amp, lo=0.2, hi=1.2):
    t = np.arange(n) / FPS
    f, ph = rng.uniform(lo, hi, 2), rng.uniform(0, 2 * np.pi, 2)
    return amp * (0.6 * np.sin(2 * np.pi * f[0] * t + ph[0]) + 0.4 * np.sin(2 * np.pi * f[1] * t + ph[1]))


def synthetic_dance(n=300, seed=0, yaw_amp=0.6):
    """Forward kinematics of DEFAULT_REST_JOINTS with natural joint ranges: knees bend
    forward, elbows flex, the body turns and leans. Returns (N, 25, 3) metres."""
    rng = np.random.default_rng(seed)
    local = {e: np.repeat(np.eye(3)[None], n, axis=0) for e, _, _ in ORDER}
    bone = lambda a, b: lifting.BONE_OF[(J[a], J[b])]
    for side, out in (("L", -1.0), ("R", 1.0)):
        knee = np.abs(_wave(rng, n, 1.0)) + 0.1
        local[bone(f"{side}Hip", f"{side}Knee")] = _rot(0, -(knee * 0.6 + _wave(rng, n, 0.2)))
        local[bone(f"{side}Knee", f"{side}Ankle")] = _rot(0, knee)
        elbow = np.abs(_wave(rng, n, 1.4)) + 0.2
        arm = _rot(1, out * (0.3 + np.abs(_wave(rng, n, 0.8)))) @ _rot(0, -np.abs(_wave(rng, n, 1.0)))
        local[bone(f"{side}Shoulder", f"{side}Elbow")] = arm
        local[bone(f"{side}Elbow", f"{side}Wrist")] = _rot(0, -elbow)
    local[bone("MidHip", "Neck")] = _rot(0, 0.15 + _wave(rng, n, 0.1))
    yaw = _rot(2, _wave(rng, n, yaw_amp, 0.05, 0.2))
    glob, joints = {}, np.zeros((n, 25, 3))
    parent_edge = {b: e for e, a, b in ORDER}
    joints[:, 8] = DEFAULT_REST_JOINTS[8] + np.stack([_wave(rng, n, 0.1), np.zeros(n), np.zeros(n)], -1)
    for e, a, b in ORDER:
        parent = glob[parent_edge[a]] if a in parent_edge else yaw
        glob[e] = parent @ local[e]
        rest = DEFAULT_REST_JOINTS[b] - DEFAULT_REST_JOINTS[a]
        joints[:, b] = joints[:, a] + (glob[e] @ rest)
    joints[..., 2] -= joints[:, list(lifting.FOOT_JOINTS["left"] + lifting.FOOT_JOINTS["right"]), 2].min(1)[:, None]
    return joints


def _aligned_mpjpe(pred, truth):
    p = pred - pred[:, 8:9]
    t = truth - truth[:, 8:9]
    return float(np.linalg.norm(p - t, axis=-1).mean())


def _limb_depth_signs(joints):
    bones = [lifting.BONE_OF[(J[a], J[b])] for a, b in (
        ("RHip", "RKnee"), ("RKnee", "RAnkle"), ("LHip", "LKnee"), ("LKnee", "LAnkle"),
        ("RShoulder", "RElbow"), ("RElbow", "RWrist"), ("LShoulder", "LElbow"), ("LElbow", "LWrist"))]
    dz = joints[:, lifting.TO[bones], 1] - joints[:, lifting.FROM[bones], 1]
    return dz, bone_lengths(joints)[:, bones]


@pytest.fixture(scope="module")
def dance():
    truth = synthetic_dance(n=450, seed=3)
    poses = project(truth)
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    lifted = lift(poses, lengths, FPS, LiftOptions(lock_feet=False))
    return truth, poses, lengths, lifted


def test_lifting_beats_flat_baseline_and_gets_depth_order_right(dance):
    truth, poses, lengths, lifted = dance
    flat = np.zeros_like(truth)
    flat[..., [0, 2]] = poses * lifting.torso_length(DEFAULT_REST_JOINTS)
    err = _aligned_mpjpe(lifted.joints, truth)
    err_flat = _aligned_mpjpe(flat, truth)
    assert err < 0.5 * err_flat, (err, err_flat)
    dz_true, length = _limb_depth_signs(truth)
    dz_pred, _ = _limb_depth_signs(lifted.joints)
    clear = np.abs(dz_true) > 0.3 * length
    wrong = (np.sign(dz_true) != np.sign(dz_pred)) & clear
    assert wrong.sum() / clear.sum() < 0.10


def test_bone_lengths_are_the_targets_and_constant(dance):
    truth, poses, lengths, lifted = dance
    got = bone_lengths(lifted.joints)
    assert np.allclose(got, lengths[None, :], atol=1e-9)


def test_no_frame_to_frame_depth_flips(dance):
    truth, poses, lengths, lifted = dance
    dz, length = _limb_depth_signs(lifted.joints)
    deep = np.abs(dz) > 0.4 * length
    flips = (np.sign(dz[1:]) != np.sign(dz[:-1])) & deep[1:] & deep[:-1]
    assert flips.sum() == 0


def test_viewer_right_is_the_avatars_left():
    truth = synthetic_dance(n=60, seed=1, yaw_amp=0.0)
    poses = project(truth)
    assert (poses[:, J["LShoulder"], 0] > poses[:, J["RShoulder"], 0]).all()  # facing the viewer
    lifted = lift(poses, bone_lengths(DEFAULT_REST_JOINTS), FPS)
    neck_x = lifted.joints[:, J["Neck"], 0]
    assert (lifted.joints[:, J["LShoulder"], 0] > neck_x).all()  # the avatar's left is +X
    assert (lifted.joints[:, J["RShoulder"], 0] < neck_x).all()
    nose_ahead = lifted.joints[:, J["Nose"], 1] - lifted.joints[:, J["Neck"], 1]
    assert (nose_ahead < 0).mean() > 0.95  # the face looks toward -Y
    toes_ahead = lifted.joints[:, J["LBigToe"], 1] - lifted.joints[:, J["LAnkle"], 1]
    assert (toes_ahead < 0).mean() > 0.95  # feet point forward


def test_feet_on_floor_and_jumps_keep_their_height():
    truth = synthetic_dance(n=240, seed=5)
    jump = np.zeros(240)
    jump[100:118] = 0.3 * np.sin(np.linspace(0, np.pi, 18))  # a 0.3 m jump, 0.6 s flight
    truth[..., 2] += jump[:, None]
    poses = project(truth)
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    lifted = lift(poses, lengths, FPS, LiftOptions(keep_jumps=True))
    low = lifted.foot_height
    assert np.abs(low[:90]).max() < 0.02 and np.abs(low[140:]).max() < 0.02
    assert low[109] > 0.15  # the jump's apex is in the air
    assert low.min() > -0.02
    grounded = lift(poses, lengths, FPS).foot_height  # default: always on the floor
    assert np.abs(grounded).max() < 0.02


def test_foot_locking_stops_planted_feet_sliding():
    truth = synthetic_dance(n=300, seed=7)
    # keep the legs still and jitter the 2D ankles a little, as a generator does
    legs = [J[n] for n in ("LHip", "LKnee", "LAnkle", "LBigToe", "LSmallToe", "LHeel",
                           "RHip", "RKnee", "RAnkle", "RBigToe", "RSmallToe", "RHeel")]
    truth[:, legs] = truth[:1, legs]
    poses = project(truth)
    rng = np.random.default_rng(0)
    poses[:, legs] += rng.normal(0, 0.01, (300, len(legs), 2))
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    free = lift(poses, lengths, FPS, LiftOptions(lock_feet=False))
    locked = lift(poses, lengths, FPS)
    assert locked.contacts.mean() > 0.8
    before = lifting.foot_skating(free.joints, locked.contacts, FPS)
    after = lifting.foot_skating(locked.joints, locked.contacts, FPS)
    assert after < 0.2 * before, (before, after)
    assert np.allclose(bone_lengths(locked.joints), lengths[None], atol=1e-6)


def test_lifting_is_deterministic_and_finite():
    poses = project(synthetic_dance(n=90, seed=2))
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    a, b = lift(poses, lengths, FPS), lift(poses, lengths, FPS)
    assert np.array_equal(a.joints, b.joints)
    assert np.isfinite(a.joints).all()


def test_bad_input_gives_clear_errors():
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    with pytest.raises(DanceError, match="shape"):
        lift(np.zeros((10, 24, 2)), lengths, FPS)
    bad = project(synthetic_dance(n=20))
    bad[3, 4, 0] = np.nan
    with pytest.raises(DanceError, match="NaN"):
        lift(bad, lengths, FPS)
    with pytest.raises(DanceError, match="bone lengths"):
        lift(project(synthetic_dance(n=20)), lengths[:5], FPS)
