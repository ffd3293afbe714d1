"""The heuristic lifter (LiftOptions(method="heuristic"), the fallback) and the steps both
methods share, on synthetic skeletons with known 3D truth. The learned lifter, the default,
is tested in test_learned.py."""

import numpy as np
import pytest
from lift.dances import FPS, synthetic_dance

from core.errors import DanceError
from core.lift import lifting
from core.lift.lifting import DEFAULT_REST_JOINTS, J, LiftOptions, bone_lengths, lift, project
from core.metrics.feet import foot_sliding_3d

HEURISTIC = "heuristic"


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
    lifted = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC, lock_feet=False))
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
    lifted = lift(poses, bone_lengths(DEFAULT_REST_JOINTS), FPS, LiftOptions(method=HEURISTIC))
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
    exact = dict(floor_smoothing_s=None, step_feet=False)  # the lowest foot on the floor in every frame
    lifted = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC, keep_jumps=True, **exact))
    low = lifted.foot_height
    assert np.abs(low[:90]).max() < 0.02 and np.abs(low[140:]).max() < 0.02
    assert low[109] > 0.15  # the jump's apex is in the air
    assert low.min() > -0.02
    grounded = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC, **exact)).foot_height  # no jumps kept
    assert np.abs(grounded).max() < 0.02
    # the default floor, smoothed, keeps the jump's apex in the air too
    smoothed = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC, keep_jumps=True)).foot_height
    assert smoothed[109] > 0.15 and smoothed.min() > -1e-6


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
    free = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC, lock_feet=False))
    locked = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC))
    assert locked.contacts.mean() > 0.8
    before = lifting.foot_skating(free.joints, locked.contacts, FPS)
    after = lifting.foot_skating(locked.joints, locked.contacts, FPS)
    assert after < 0.2 * before, (before, after)
    assert np.allclose(bone_lengths(locked.joints), lengths[None], atol=1e-6)


def test_lifting_is_deterministic_and_finite():
    poses = project(synthetic_dance(n=90, seed=2))
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    options = LiftOptions(method=HEURISTIC)
    a, b = lift(poses, lengths, FPS, options), lift(poses, lengths, FPS, options)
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
    with pytest.raises(DanceError, match="lifting method 'guess'"):
        lift(project(synthetic_dance(n=20)), lengths, FPS, LiftOptions(method="guess"))
    with pytest.raises(DanceError, match="fps"):
        lift(project(synthetic_dance(n=20)), lengths, 0.0)


def test_planted_feet_carry_the_body_in_depth_and_the_travel_leaks_away():
    n = 48
    joints = np.repeat(DEFAULT_REST_JOINTS[None], n, axis=0)
    joints[:, :, 1] += 0.01 * np.arange(n)[:, None]  # everything slides away from the camera
    contacts = np.zeros((n, 2), dtype=bool)
    contacts[:24, 0] = True  # the left foot is planted for the first second
    out = lifting.travel_in_depth(joints, contacts, 24.0, leak_s=1e6)
    ankle = J["LAnkle"]
    assert np.allclose(out[:24, ankle, 1], out[0, ankle, 1])  # planted: the body moves, the foot does not
    assert np.allclose(np.diff(out[24:, ankle, 1]), 0.01)  # free again: the slide shows
    leaky = lifting.travel_in_depth(joints, contacts, 24.0, leak_s=0.5)
    travel = leaky[:, 8, 1] - joints[:, 8, 1]
    assert abs(travel[-1]) < 0.2 * abs(travel[23])  # half a second later most of it has leaked back
    assert np.array_equal(lifting.travel_in_depth(joints, np.zeros((n, 2), bool), 24.0, 4.0), joints)


def test_planted_foot_holds_its_mean_spot_and_eases_between_plants():
    # the left foot drifts 2 mm a frame in x; contacts 0-9 and 11-29, one free frame between;
    # knees a little forward, so the legs are bent and the IK can reach
    rest = DEFAULT_REST_JOINTS - [0.0, 0.0, DEFAULT_REST_JOINTS[:, 2].min()]
    rest[[J["LKnee"], J["RKnee"]], 1] -= 0.08
    joints = np.repeat(rest[None], 30, axis=0)
    left_foot = [J[n] for n in ("LAnkle", "LBigToe", "LSmallToe", "LHeel")]
    joints[:, left_foot, 0] += 0.002 * np.arange(30)[:, None]
    contacts = np.zeros((30, 2), dtype=bool)
    contacts[:10, 0] = contacts[11:, 0] = True
    lengths = bone_lengths(rest)
    out = lifting.lock_feet(joints, contacts, lengths, LiftOptions(lock_blend_frames=4))
    ankle = J["LAnkle"]
    first, second = joints[:10, ankle, 0].mean(), joints[11:, ankle, 0].mean()
    assert np.allclose(out[:10, ankle, 0], first, atol=1e-6) and np.allclose(out[11:, ankle, 0], second, atol=1e-6)
    # the free frame lies between the two spots, not back at the unlocked drift
    assert first < out[10, ankle, 0] < second
    assert np.abs(np.diff(out[:, ankle, 0])).max() < 0.6 * (second - first)
    assert np.allclose(bone_lengths(out), lengths[None], atol=1e-6)


def test_planted_feet_are_those_on_the_floor_not_those_held_above_it():
    """The learned lifter's defaults: a still foot held 2.5 cm up (0.05 torso lengths) stays up and
    unlocked, a foot turning on the floor at 1 torso length per second is planted and held still;
    the heuristic, whose standing feet hover up to ~3 cm, plants both."""
    n, fps = 48, 24.0
    rest = lifting.DEFAULT_REST_JOINTS
    torso = float(lifting.torso_length(rest[None])[0])
    joints = np.repeat(rest[None], n, axis=0).astype(np.float64)
    left, right = list(lifting.FOOT_JOINTS["left"]), list(lifting.FOOT_JOINTS["right"])
    joints[:, left, 2] += 0.05 * torso - joints[:, left, 2].min()
    joints[:, right, 0] += (np.arange(n) / fps * 1.0 * torso)[:, None]
    learned = lifting.detect_contacts(joints, fps, torso, LiftOptions())
    assert not learned[:, 0].any() and learned[:, 1].all()
    heuristic = lifting.detect_contacts(joints, fps, torso, LiftOptions(method=HEURISTIC))
    assert heuristic.all()
    locked = lifting.lock_feet(joints, learned, bone_lengths(rest), LiftOptions())
    assert np.allclose(locked[:, left], joints[:, left])  # the raised foot is not pulled down
    assert np.ptp(locked[:, lifting.FOOT_JOINTS["right"][0], 0]) < 0.01 * np.ptp(joints[:, right[0], 0])


def _standing(n):
    rest = DEFAULT_REST_JOINTS - [0.0, 0.0, DEFAULT_REST_JOINTS[:, 2].min()]
    rest = rest.copy()
    rest[[J["LKnee"], J["RKnee"]], 1] -= 0.08  # legs a little bent, so the IK can reach
    return rest, np.repeat(rest[None], n, axis=0).astype(np.float64)


def _swing_left_leg(joints, degrees):
    """The left leg (knee, ankle, foot) turned forwards about the left hip's sideways axis by `degrees` (N,)."""
    out = joints.copy()
    hip = joints[:, J["LHip"]]
    angle = np.radians(degrees)[:, None]
    for name in ("LKnee", "LAnkle", "LBigToe", "LSmallToe", "LHeel"):
        rel = joints[:, J[name]] - hip
        y = rel[:, 1:2] * np.cos(angle) + rel[:, 2:3] * np.sin(angle)
        z = -rel[:, 1:2] * np.sin(angle) + rel[:, 2:3] * np.cos(angle)
        out[:, J[name], 1:] = hip[:, 1:] + np.concatenate([y, z], axis=1)
    return out


def test_a_foot_swinging_fast_along_the_floor_steps_over_it():
    """The left leg swings from 12 degrees back to 12 forward in 10 frames (its foot within the floor band
    of the sliding metric at over 2 torso lengths a second) between two plants, the right stands planted
    on the floor: the sweep is raised on an arc (highest mid-swing, at step_clearance, eased at the
    ends), the leg keeps its lengths, and nothing planted moves."""
    n, fps = 40, 24.0
    rest, standing = _standing(n)
    torso = float(lifting.torso_length(rest[None])[0])
    left, right = list(lifting.FOOT_JOINTS["left"]), list(lifting.FOOT_JOINTS["right"])
    standing[:, [J["LKnee"]] + left, 2] += 0.015  # so that swinging back does not take its heel under the floor
    phase = np.clip((np.arange(n) - 15) / 10.0, 0.0, 1.0)
    joints = _swing_left_leg(standing, -12.0 + 24.0 * (3 * phase ** 2 - 2 * phase ** 3))
    contacts = np.zeros((n, 2), dtype=bool)
    contacts[:, 1] = True
    contacts[:14, 0] = contacts[27:, 0] = True
    lengths = bone_lengths(standing[0])
    step = np.abs(np.diff(joints[:, left, 1].mean(axis=1))) * fps
    assert step.max() > 2 * torso and joints[17:24, left, 2].min() < 0.05 * torso
    assert joints[:, left, 2].min() >= 0 and np.allclose(joints[:, right, 2].min(axis=1), 0.0)
    out = lifting.step_swinging_feet(joints, contacts, lengths, fps, LiftOptions())
    sole = out[:, left, 2].min(axis=1)
    assert sole[17:24].min() > 0.05 * torso  # off the floor for the whole fast part
    assert 0.09 * torso < sole.max() < 0.11 * torso
    assert 19 <= int(np.argmax(sole)) <= 21  # the arc peaks mid-swing
    assert np.abs(np.diff(sole)).max() < 0.4 * sole.max()  # eased: no jump onto the arc
    assert np.allclose(out[contacts[:, 0]][:, left], joints[contacts[:, 0]][:, left])
    assert np.allclose(out[:, right], joints[:, right])
    assert np.allclose(bone_lengths(out), lengths[None], atol=1e-6)
    # the same swing over 3 s is slow enough to pass for a glide the floor may carry: left alone
    slow = _swing_left_leg(standing[:1].repeat(72, axis=0), -12.0 + 24.0 * np.linspace(0.0, 1.0, 72))
    unplanted = np.zeros((72, 2), dtype=bool)
    assert np.allclose(lifting.step_swinging_feet(slow, unplanted, lengths, fps, LiftOptions()), slow)


def test_a_swinging_foot_with_no_other_to_stand_on_stays_on_the_floor():
    """The same swing with the right foot held 0.2 torso lengths up: the left is the only foot near the
    floor, so stepping it would float the dancer; it stays on the floor."""
    n, fps = 40, 24.0
    rest, standing = _standing(n)
    torso = float(lifting.torso_length(rest[None])[0])
    left, right = list(lifting.FOOT_JOINTS["left"]), list(lifting.FOOT_JOINTS["right"])
    standing[:, [J["LKnee"]] + left, 2] += 0.015
    standing[:, [J["RKnee"]] + right, 2] += 0.2 * torso
    phase = np.clip((np.arange(n) - 15) / 10.0, 0.0, 1.0)
    joints = _swing_left_leg(standing, -12.0 + 24.0 * (3 * phase ** 2 - 2 * phase ** 3))
    joints[..., 2] -= joints[:, left, 2].min(axis=1)[:, None]  # the lowest foot on the floor, as lift() puts it
    unplanted = np.zeros((n, 2), dtype=bool)
    out = lifting.step_swinging_feet(joints, unplanted, bone_lengths(standing[0]), fps, LiftOptions())
    assert np.allclose(out[:, left, 2].min(axis=1), 0.0)
    assert np.allclose(out[:, left, :2], joints[:, left, :2], atol=1e-3)


def test_lift_steps_feet_only_when_asked():
    truth = synthetic_dance(n=240, seed=11)
    poses = project(truth)
    lengths = bone_lengths(DEFAULT_REST_JOINTS)
    sliding = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC, step_feet=False))
    stepping = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC))
    slid = foot_sliding_3d(sliding.joints, FPS)
    stepped = foot_sliding_3d(stepping.joints, FPS)
    assert slid["skating_frames"] > 10
    assert stepped["skating_frames"] < 0.3 * slid["skating_frames"], (slid, stepped)
    assert np.allclose(bone_lengths(stepping.joints), lengths[None], atol=1e-6)
    torso = float(lifting.torso_length(DEFAULT_REST_JOINTS[None])[0])
    # off the floor by at most what the other foot may stand above it and still take the weight
    assert np.all(stepping.foot_height <= sliding.foot_height + (lifting.SUPPORT_HEIGHTS[1] + 0.01) * torso)
    assert np.all(stepping.foot_height >= sliding.foot_height - 1e-9)  # nor sinking


def test_the_smoothed_floor_stops_the_body_bobbing_and_keeps_the_feet_on_the_floor():
    """A dancer standing still whose feet jitter up and down in the 2D (as lifted depth noise moves the lowest
    foot's height from frame to frame): the floor under the lowest foot in every frame moved the whole body up
    and down with the noise. The default floor is smoothed: the hip's vertical jerk falls by over a quarter, no foot
    goes under the floor, none floats more than MAX_FLOOR_FLOAT, and planted feet stand on it."""
    n = 240
    rest = DEFAULT_REST_JOINTS - [0.0, 0.0, DEFAULT_REST_JOINTS[:, 2].min()]
    truth = np.repeat(rest[None], n, axis=0)
    truth[:, [J["LWrist"], J["RWrist"]], 2] += 0.1 * np.sin(np.arange(n) / FPS * 2 * np.pi)[:, None]  # arms wave
    poses = project(truth)
    rng = np.random.default_rng(1)
    for side in ("left", "right"):
        poses[:, list(lifting.FOOT_JOINTS[side]), 1] += rng.normal(0, 0.01, (n, 1))
    lengths = bone_lengths(rest)
    torso = float(lifting.torso_length(rest[None])[0])
    exact = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC, floor_smoothing_s=None))
    smooth = lift(poses, lengths, FPS, LiftOptions(method=HEURISTIC))
    jerk = lambda joints: np.abs(np.diff(joints[:, J["MidHip"], 2], 3)).mean()
    assert jerk(smooth.joints) < 0.75 * jerk(exact.joints), (jerk(smooth.joints), jerk(exact.joints))
    low = smooth.foot_height
    assert low.min() > -1e-6 and low.max() <= (lifting.MAX_FLOOR_FLOAT + 1e-6) * torso
    for k, side in enumerate(("left", "right")):
        sole = smooth.joints[:, list(lifting.FOOT_JOINTS[side]), 2].min(axis=1)
        assert smooth.contacts[:, k].mean() > 0.5 and np.abs(sole[smooth.contacts[:, k]]).max() < 1e-3  # a straight leg: within a mm
    assert np.allclose(bone_lengths(smooth.joints), lengths[None], atol=1e-6)


def _gliding_on_the_right_foot(n, speed_torso, left_up=True):
    """The standing figure carried sideways at `speed_torso` torso lengths a second, its right foot along the
    floor with it; the left leg swung 40 degrees forward (its foot well off the floor) unless left_up is False."""
    rest, standing = _standing(n)
    torso = float(lifting.torso_length(rest[None])[0])
    joints = _swing_left_leg(standing, np.full(n, 40.0)) if left_up else standing.copy()
    joints[..., 0] += (speed_torso * torso / 24.0 * np.arange(n))[:, None]
    return joints, torso


def test_a_foot_that_is_the_only_support_is_planted_though_it_glides_and_the_lock_holds_it():
    n, fps = 30, 24.0
    options = LiftOptions()
    assert options.contact_speed < 1.5 < options.support_speed < 3.0
    joints, torso = _gliding_on_the_right_foot(n, 1.5)
    left = list(lifting.FOOT_JOINTS["left"])
    assert joints[:, left, 2].min() > lifting.SUPPORT_HEIGHTS[1] * torso  # the other foot is clearly up
    planted = lifting.detect_contacts(joints, fps, torso, options)
    assert planted[:, 1].all() and not planted[:, 0].any()
    # only as the only support: not without the rule, nor with the left foot down too, nor gliding twice as fast
    assert not lifting.detect_contacts(joints, fps, torso, LiftOptions(support_speed=0.0))[:, 1].any()
    both_down, _ = _gliding_on_the_right_foot(n, 1.5, left_up=False)
    assert not lifting.detect_contacts(both_down, fps, torso, options)[:, 1].any()
    fast, _ = _gliding_on_the_right_foot(n, 3.0)
    assert not lifting.detect_contacts(fast, fps, torso, options)[:, 1].any()
    # the lock holds the planted foot at one spot while the body glides on, as far as the leg reaches
    # (a third of a second here: the body travels half a torso length)
    short, _ = _gliding_on_the_right_foot(8, 1.5)
    planted = lifting.detect_contacts(short, fps, torso, options)
    assert planted[:, 1].all()
    locked = lifting.lock_feet(short, planted, bone_lengths(short[0]), options)
    ankle = locked[:, J["RAnkle"], :2]
    assert np.abs(ankle - ankle[0]).max() < 1e-3 * torso
    assert np.ptp(short[:, J["RAnkle"], 0]) > 0.4 * torso  # where it glided before
    assert np.array_equal(locked[:, J["MidHip"]], short[:, J["MidHip"]])
    assert np.allclose(bone_lengths(locked), bone_lengths(short[0])[None], atol=1e-9)
