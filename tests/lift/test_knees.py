"""Lifted knees bend forwards (core.lift.knees)."""

import numpy as np

from core.lift.knees import fold_knees_forward, knee_forward_offsets
from core.lift.lifting import DEFAULT_REST_JOINTS, J, LiftOptions, bone_lengths, lift


def bent_legs(depths):
    """The rest pose per frame with both knees pushed along the depth axis (-Y is the
    avatar's front): depth < 0 bends them forwards, > 0 backwards."""
    joints = np.repeat(DEFAULT_REST_JOINTS[None], len(depths), axis=0).copy()
    for knee in (J["RKnee"], J["LKnee"]):
        joints[:, knee, 1] += depths
    return joints


def test_a_knee_bent_backwards_is_mirrored_forwards_keeping_every_bone():
    joints = bent_legs(np.array([-0.1, -0.03, 0.06, 0.12]))  # the rest pose's knees are 2 cm forwards
    before = knee_forward_offsets(joints)
    assert (np.sign(before) == [[1, 1], [1, 1], [-1, -1], [-1, -1]]).all()
    out = fold_knees_forward(joints)
    after = knee_forward_offsets(out)
    np.testing.assert_allclose(after[:2], before[:2], atol=1e-12)  # forwards: untouched
    np.testing.assert_allclose(after[2:], -before[2:], atol=1e-12)  # backwards: as far in front
    np.testing.assert_allclose(bone_lengths(out), bone_lengths(joints), atol=1e-12)
    moved = np.abs(out - joints).max(axis=(0, 2)) > 0
    assert set(np.nonzero(moved)[0]) == {J["RKnee"], J["LKnee"]}


def test_folding_is_continuous_through_a_straight_knee():
    depths = np.linspace(-0.03, 0.08, 221)  # through the straight knee at about +0.02
    out = fold_knees_forward(bent_legs(depths))
    assert np.abs(np.diff(out[:, J["RKnee"]], axis=0)).max() < 2 * (depths[1] - depths[0])


def test_the_shipped_dances_lifted_never_bend_a_knee_backwards():
    from core.motion.generate import generate_dance
    from core.motion.runtime import GeneratorRuntime
    from core.music.timeline import single_style
    from core.paths import DEFAULT_GENERATOR

    dance = generate_dance(GeneratorRuntime.load(DEFAULT_GENERATOR), 20.0, 0, single_style(20.0, "salsa"), fps=24.0)
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    plain = lift(dance.poses, lengths, 24.0, LiftOptions(fold_knees=False))
    folded = lift(dance.poses, lengths, 24.0)
    assert knee_forward_offsets(plain.joints).min() < -0.03  # the lifted depth put some knees behind
    assert knee_forward_offsets(folded.joints).min() > -1e-9
    np.testing.assert_allclose(bone_lengths(folded.joints), bone_lengths(plain.joints), atol=1e-9)
