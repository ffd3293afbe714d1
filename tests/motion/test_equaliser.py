"""The joint-angle band equaliser (core/motion/equaliser.py): exact angle round trip, bone
lengths kept whatever the gains, the designed response, and gains fitted from spectra."""

import numpy as np
import pytest
from support import STANDING

from core.motion import equaliser as eq
from core.motion.output_filter import amplitude_response
from core.skeleton import EDGES
from core.skeleton import JOINT_INDEX as J

FPS = 24.0


def swinging_dance(frames=240, arm_hz=1.5, amplitude=0.5, turn=False, seed=0):
    """The standing skeleton (front view, body units) swinging its arms and bending a knee
    at `arm_hz`, with a little high-frequency shake; `turn`: the shoulder line shrinks
    through zero and flips, as when a dancer turns sideways."""
    rng = np.random.default_rng(seed)
    t = np.arange(frames) / FPS
    base = STANDING[:, [0, 2]] / 0.5
    base = base - base[J["MidHip"]]
    poses = np.repeat(base[None], frames, axis=0)
    swing = amplitude * np.sin(2 * np.pi * arm_hz * t)
    for shoulder, elbow, wrist in ((2, 3, 4), (5, 6, 7)):
        for joint in (elbow, wrist):
            rel = base[joint] - base[shoulder]
            c, s = np.cos(swing), np.sin(swing)
            poses[:, joint] = base[shoulder] + np.stack([c * rel[0] - s * rel[1], s * rel[0] + c * rel[1]], axis=-1)
    poses[:, J["LAnkle"], 0] += 0.2 * np.sin(2 * np.pi * arm_hz * t)
    if turn:
        width = np.cos(2 * np.pi * 0.25 * t)[:, None]  # the shoulders' image width goes through zero
        for joint in (2, 3, 4, 5, 6, 7):
            poses[:, joint, 0] = poses[:, 1, 0] + (poses[:, joint, 0] - poses[:, 1, 0]) * width[:, 0]
    poses += 0.01 * rng.normal(size=poses.shape)
    return poses


def identity_taps():
    """One style's taps that pass everything unchanged."""
    taps = np.zeros((1, 2 * eq.HALF_WIDTH + 1))
    taps[0, eq.HALF_WIDTH] = 1.0
    return taps


def amplitude_at(values, hz, middle=slice(48, -48)):
    """Amplitude of the `hz` sine in `values` (T, ...) over the frames away from the reflected ends."""
    t = np.arange(len(values)) / FPS
    wave = np.sin(2 * np.pi * hz * t[middle]).reshape((-1,) + (1,) * (np.ndim(values) - 1))
    return 2 * np.mean(np.asarray(values)[middle] * wave, axis=0)


def bone_lengths(poses):
    return np.stack([np.linalg.norm(poses[:, c] - poses[:, p], axis=-1) for p, c in EDGES], axis=1)


def test_joint_angles_round_trip_exactly():
    poses = swinging_dance(turn=True)
    back = eq.from_joint_angles(*eq.to_joint_angles(poses))
    assert np.abs(back - poses).max() < 1e-9


def test_identity_taps_change_nothing():
    poses = swinging_dance()
    assert np.abs(eq.equalise(poses, np.zeros(len(poses), int), identity_taps()) - poses).max() < 1e-5


def test_taps_follow_the_requested_gains_and_pass_a_still_pose():
    freqs = np.array([0.5, 1.0, 2.0, 3.0, 6.0, 12.0])
    gains = np.array([1.5, 2.0, 2.0, 1.0, 0.5, 0.5])
    taps = eq.gain_taps(freqs, gains, FPS)
    assert taps.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(taps, taps[::-1])  # zero phase
    response = amplitude_response(taps, [0.0, 1.5, 2.0, 8.0], FPS)
    assert response[0] == pytest.approx(1.0, abs=1e-6)
    # within 0.25: 4 s of taps blur the curve over about half a hertz
    np.testing.assert_allclose(response[1:], [2.0, 2.0, 0.5], atol=0.25)


def test_a_boost_makes_the_swing_bigger_and_keeps_every_bone_length():
    poses = swinging_dance(turn=True)
    taps = eq.gain_taps(np.array([1.0, 2.0, 3.0, 4.0]), np.array([2.0, 2.0, 1.0, 1.0]), FPS)[None]
    out = eq.equalise(poses, np.zeros(len(poses), int), taps)
    np.testing.assert_allclose(bone_lengths(out), bone_lengths(poses), atol=1e-5)
    middle = slice(48, -48)  # away from the reflected ends
    speed = lambda p: np.linalg.norm(np.diff(p[middle], axis=0), axis=-1)[:, [4, 7]].mean()  # noqa: E731
    assert speed(out) > 1.5 * speed(poses)
    # twice the swing, yet the wrists' worst jerk grows far less (the gain is 1 above 3 Hz),
    # even while the shoulder line turns through zero width
    jerk = lambda p: np.linalg.norm(np.diff(p[middle], 3, axis=0), axis=-1)[:, [4, 7]].max()  # noqa: E731
    assert jerk(out) < 1.5 * jerk(poses)


def test_fitted_gains_undo_a_missing_band():
    real = np.stack([swinging_dance(64, amplitude=0.6, seed=s) for s in range(12)])
    weak = np.stack([swinging_dance(64, amplitude=0.3, seed=s) for s in range(12)])
    freqs, gains = eq.fit_gains(real, weak, FPS)
    at_swing = gains[np.argmin(np.abs(freqs - 1.5))]
    assert 1.5 < at_swing <= eq.MAX_GAIN
    assert (gains[freqs >= eq.BOOST_LIMIT_HZ] <= 1.0).all() and (gains >= eq.MIN_GAIN).all()
    same_freqs, same = eq.fit_gains(real, real, FPS)
    np.testing.assert_allclose(same, 1.0)


def test_the_rest_curve_takes_the_shake_out_of_shoulders_and_head_and_leaves_the_swing():
    poses = swinging_dance()
    t = np.arange(len(poses)) / FPS
    shaken = poses.copy()
    rest_joints = [J[n] for n in ("RShoulder", "LShoulder", "REye", "LEye", "REar", "LEar")]
    shaken[:, rest_joints, 1] += 0.03 * np.sin(2 * np.pi * 6.0 * t)[:, None]
    identity = identity_taps()
    cut = eq.gain_taps(np.array([3.0, 4.5, 12.0]), np.array([1.0, 0.4, 0.4]), FPS)[None]
    styles = np.zeros(len(poses), int)
    out = eq.equalise(shaken, styles, identity, rest_taps=cut)
    middle = slice(48, -48)
    shake = lambda p: amplitude_at(p[:, rest_joints, 1], 6.0)  # noqa: E731
    np.testing.assert_allclose(shake(shaken), 0.03, atol=0.01)
    assert np.abs(shake(out)).max() < 0.5 * 0.03
    # the arms' 1.5 Hz swing (driven angles, identity taps) is drawn as before, on the steadier shoulders
    swing = lambda p: np.linalg.norm(np.diff(p[middle], axis=0), axis=-1)[:, [4, 7]].mean()  # noqa: E731
    assert swing(out) == pytest.approx(swing(shaken), rel=0.15)
    assert np.isfinite(out).all()
    # identity taps for both curves change nothing
    both = eq.equalise(shaken, styles, identity, rest_taps=identity)
    assert np.abs(both - shaken).max() < 1e-5


def test_the_rest_curve_only_ever_cuts():
    real = np.stack([swinging_dance(64, amplitude=0.6, seed=s) for s in range(12)])
    weak = np.stack([swinging_dance(64, amplitude=0.3, seed=s) for s in range(12)])
    _, driven = eq.fit_gains(real, weak, FPS)
    _, rest = eq.fit_gains(real, weak, FPS, part="rest")
    assert driven.max() > 1.5 and rest.max() <= 1.0 and (rest >= eq.MIN_GAIN).all()


def test_the_root_curve_calms_a_swaying_hip_path_and_leaves_the_body_on_it():
    poses = swinging_dance()
    t = np.arange(len(poses)) / FPS
    swaying = poses + 0.4 * np.sin(2 * np.pi * 1.2 * t)[:, None, None] * np.array([1.0, 0.0])  # the whole body sways
    identity = identity_taps()
    calm = eq.gain_taps(np.array([0.5, 3.0, 12.0]), np.array([0.5, 0.5, 0.5]), FPS)[None]
    styles = np.zeros(len(poses), int)
    out = eq.equalise(swaying, styles, identity, root_taps=calm)
    sway = lambda p: amplitude_at(p[:, J["MidHip"], 0], 1.2)  # noqa: E731
    assert sway(swaying) == pytest.approx(0.4, abs=0.02)
    assert sway(out) == pytest.approx(0.4 * amplitude_response(calm[0], [1.2], FPS)[0], abs=0.02)
    assert sway(out) < 0.7 * 0.4
    # the body rides on the calmer path unchanged: every joint relative to the mid-hip is as before
    relative = lambda p: p - p[:, [J["MidHip"]]]  # noqa: E731
    assert np.abs(relative(out) - relative(swaying)).max() < 1e-4
    # without a root curve (files fitted before it) the first curve filters the path, as it did
    assert np.abs(eq.equalise(swaying, styles, identity) - swaying).max() < 1e-5
    # fitted: real hips sway half as far as these, so the root gains halve the band, the limbs' are 1
    real = np.stack([swinging_dance(64, seed=s) + 0.2 * np.sin(2 * np.pi * 1.2 * t[:64] + s)[:, None, None]
                     * np.array([1.0, 0.0]) for s in range(12)])
    wide = np.stack([swinging_dance(64, seed=s) + 0.4 * np.sin(2 * np.pi * 1.2 * t[:64] + s)[:, None, None]
                     * np.array([1.0, 0.0]) for s in range(12)])
    freqs, root = eq.fit_gains(real, wide, FPS, part="root")
    assert root[np.argmin(np.abs(freqs - 1.2))] == pytest.approx(0.5, abs=0.08)
    _, limbs = eq.fit_gains(real, wide, FPS)
    np.testing.assert_allclose(limbs, 1.0)
