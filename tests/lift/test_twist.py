"""The lifted pelvis stays within a human twist of the shoulders (core.lift.twist)."""

import numpy as np
import pytest
from lift.dances import FPS, synthetic_dance

from core.lift import lifting
from core.lift.lifting import (
    DEFAULT_REST_JOINTS,
    HIP_BONES,
    SHOULDER_BONES,
    J,
    LiftOptions,
    bone_lengths,
    lift,
)
from core.lift.twist import limit_pelvis_twist, soft_limit, twist_angles


def twist_degrees(joints):
    """|angle| about the vertical between the hip and the shoulder lines of (N, 25, 3) joints."""
    h = joints[:, J["RHip"], :2] - joints[:, J["LHip"], :2]
    s = joints[:, J["RShoulder"], :2] - joints[:, J["LShoulder"], :2]
    return np.abs(np.degrees(np.arctan2(s[:, 0] * h[:, 1] - s[:, 1] * h[:, 0], (h * s).sum(-1))))


def directions(joints):
    u = joints[:, lifting.TO] - joints[:, lifting.FROM]
    return u / np.linalg.norm(u, axis=-1, keepdims=True)


def test_soft_limit_keeps_small_twists_and_eases_large_ones_below_the_limit():
    angles = np.linspace(-179.0, 179.0, 3581)
    out = soft_limit(angles, 35.0, 50.0)
    small = np.abs(angles) <= 35.0
    np.testing.assert_array_equal(out[small], angles[small])
    assert np.abs(out).max() < 50.0
    assert (np.diff(out) >= 0).all()  # monotone: a larger twist never comes out smaller
    assert np.abs(np.diff(out)).max() <= 0.1 + 1e-9  # continuous, no steeper than the input


def test_a_wrung_pelvis_turns_back_within_the_limit_and_nothing_else_moves():
    rest = np.repeat(DEFAULT_REST_JOINTS[None], 5, axis=0)
    u = directions(rest)
    turned = u.copy()
    for k, deg in enumerate((0.0, 20.0, 80.0, 150.0, -120.0)):  # the hip bones about the vertical
        c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
        for bone in HIP_BONES:
            x, y = u[k, bone, 0], u[k, bone, 1]
            turned[k, bone, :2] = c * x - s * y, s * x + c * y
    before = np.abs(np.degrees(twist_angles(turned, HIP_BONES, SHOULDER_BONES)))
    np.testing.assert_allclose(before, [0, 20, 80, 150, 120], atol=1e-6)
    out, turn = limit_pelvis_twist(turned, HIP_BONES, SHOULDER_BONES)
    after = np.abs(np.degrees(twist_angles(out, HIP_BONES, SHOULDER_BONES)))
    np.testing.assert_allclose(after[:2], [0, 20], atol=1e-9)  # human twists stay as lifted
    np.testing.assert_allclose(turn[:2], 0.0, atol=1e-12)
    assert (after[2:] < 50.0).all() and (after[2:] > 35.0).all()
    others = [b for b in range(u.shape[1]) if b not in HIP_BONES]
    np.testing.assert_array_equal(out[:, others], turned[:, others])
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(out[..., 2], turned[..., 2], atol=1e-12)  # a turn about the vertical only


def test_lifting_a_pose_whose_hips_are_the_wrong_way_round_gives_a_human_pelvis():
    truth = synthetic_dance(n=120, seed=5)
    poses = lifting.project(truth)
    mid = poses[:, J["MidHip"]]
    for hip in ("RHip", "LHip"):  # hips mirrored about the mid-hip, legs where they were
        poses[:, J[hip], 0] = 2 * mid[:, 0] - poses[:, J[hip], 0]
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    wrung = lift(poses, lengths, FPS, LiftOptions(twist_limit=None))
    limited = lift(poses, lengths, FPS)
    assert np.median(twist_degrees(wrung.joints)) > 90.0
    assert twist_degrees(limited.joints).max() < 50.0
    np.testing.assert_allclose(bone_lengths(limited.joints), np.broadcast_to(lengths, (120, len(lengths))), rtol=1e-9)


def test_real_like_motion_lifts_the_same_with_or_without_the_limit():
    truth = synthetic_dance(n=200, seed=2)
    poses = lifting.project(truth)
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    assert twist_degrees(truth).max() < 35.0
    plain = lift(poses, lengths, FPS, LiftOptions(twist_limit=None)).joints
    limited = lift(poses, lengths, FPS, LiftOptions(twist_smoothing=0.0)).joints
    assert np.abs(limited - plain).max() < 0.02  # metres: only where the lifted twist passed the knee


def test_an_impossible_limit_is_refused():
    u = directions(np.repeat(DEFAULT_REST_JOINTS[None], 2, axis=0))
    with pytest.raises(ValueError, match="knee < limit"):
        limit_pelvis_twist(u, HIP_BONES, SHOULDER_BONES, knee_deg=60.0, limit_deg=40.0)
