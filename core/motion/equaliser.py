"""A band equaliser on the dance's joint angles, one gain curve per style, fitted so the
generated motion has the frequency content of real motion of that style.

Why: the trained generator's dances are too slow and too small (joint speed 0.55-0.76 x
real); their velocity spectrum shows why: in the band real dance lives in (0.5-3 Hz: steps,
sways, arm swings on the beat) they have 1.5-2.5 x less amplitude than real, while
above 4 Hz they still have more. Gains on frequency bands of joint angles are the classic
animator's tool for this ("motion signal processing", Bruderlin & Williams, SIGGRAPH 1995):
raising a band exaggerates the movements of that time scale and keeps the poses' shape.

How: a 2D pose becomes the mid-hip's position plus, for every other joint, the length and
the angle of its bone: angles that a gain cannot stretch into impossible limbs. The
equalised limbs' angles are measured from the torso, not from the bone they hang on: in 2D
a shoulder line or an upper arm pointing at the camera shrinks to a point and its direction
flips, and a joint angle taken from it would jump by half a turn (filtered, that jump
became a jerk). Hips, shoulders and head hang on the torso too; feet, hands, eyes and ears
keep their angle to their parent bone. Angles are unwrapped along time. The torso's lean, the
head, elbows, wrists, knees and ankles (DRIVEN) and the mid-hip's path go through one
zero-phase FIR per style. A second, cut-only curve per style (optional in a weights file)
filters everything else: every other angle and every bone's 2D length (foreshortening
jitter: generated 2D lengths change 1.4-1.8 x as fast as real ones, and the shoulders,
head and feet shook at 4-6 Hz with 2-2.7 x real velocity power, most of the excess jerk).
Gains are 1 at 0 Hz, so the mean pose and steady travel are unchanged.

A third curve per style (optional too) is the mid-hip's path alone: the generated hips
travelled and swayed 1.6-2.5 x as far as real ones (ballet, 0.3-3 Hz) while the limbs
moved too little, and one curve shared by both boosted the hips further.

Fitting (`fit_gains`): the per-frequency ratio of real to generated velocity amplitude
(64-frame windows) of what each curve draws, in the 2D picture the check scores: the
DRIVEN joints' bone vectors for the first curve, every bone vector for the second, the
mid-hip's path for the third (real mocap's 2D angles swing where a bone points at the camera while the
joint hardly moves, so a fit on the angles themselves passed the generated 4-6 Hz shake);
clipped to [MIN_GAIN, MAX_GAIN] and to at most 1 from BOOST_LIMIT_HZ up (the rest curve:
to [MIN_GAIN, 1], it only takes away). numpy only (runs in Blender)."""

import numpy as np

from ..skeleton import JOINT_INDEX, MID_HIP, NECK, NUM_JOINTS, PARENTS
from .output_filter import apply_output_filter, velocity_spectrum

HALF_WIDTH = 48  # taps each side: 97 taps, 4 s at 24 fps (the response blurs over about half a hertz)
MIN_GAIN, MAX_GAIN = 0.4, 2.5
# no gain above 1 from here up: jerk lives there, and real mocap's power there is partly marker noise;
# a 4 Hz limit raised ballet's kinetic FID from 1.0 to 1.4 x its floor for 0.01 more speed
BOOST_LIMIT_HZ = 3.0
WINDOW = 64  # frames, as the quality check and the trainer cut dances
DRIVEN = tuple(JOINT_INDEX[name] for name in (
    "Neck", "Nose", "RElbow", "RWrist", "LElbow", "LWrist", "RKnee", "RAnkle", "LKnee", "LAnkle"))
BONES = tuple(j for j in range(NUM_JOINTS) if j != MID_HIP)  # each joint's bone to its parent
REST = tuple(j for j in BONES if j not in DRIVEN)  # angles the rest curve filters (with every length)
PARTS = ("driven", "rest", "root")  # what a fit writes; files before the root curve have the first two


def _tree():
    """Parent of each joint in the tree re-rooted at the mid-hip, and the (from, to) bone
    each joint's angle is measured against (None: the image's x axis)."""
    parent = list(PARENTS)
    parent[NECK], parent[MID_HIP] = MID_HIP, -1
    reference = [None] * NUM_JOINTS
    for joint in range(NUM_JOINTS):
        p = parent[joint]
        if p < 0 or joint == NECK:
            continue
        if p in (MID_HIP, NECK) or joint in DRIVEN:
            reference[joint] = (MID_HIP, NECK)
        else:
            reference[joint] = (parent[p], p)
    order, seen = [], {MID_HIP}
    while len(order) < NUM_JOINTS - 1:  # parents before children
        for joint in range(NUM_JOINTS):
            if joint not in seen and parent[joint] in seen:
                order.append(joint)
                seen.add(joint)
    return tuple(parent), tuple(reference), tuple(order)


PARENT, REFERENCE, ORDER = _tree()


def _angle(v):
    return np.arctan2(v[..., 1], v[..., 0])


def to_joint_angles(poses):
    """(T, 25, 2) poses -> root (T, 2), lengths (T, 25), angles (T, 25) unwrapped along
    time (root entries zero)."""
    poses = np.asarray(poses, dtype=np.float64)
    frames = len(poses)
    lengths, angles = np.zeros((frames, NUM_JOINTS)), np.zeros((frames, NUM_JOINTS))
    for joint in ORDER:
        bone = poses[:, joint] - poses[:, PARENT[joint]]
        lengths[:, joint] = np.linalg.norm(bone, axis=-1)
        absolute = _angle(bone)
        ref = REFERENCE[joint]
        relative = absolute if ref is None else absolute - _angle(poses[:, ref[1]] - poses[:, ref[0]])
        angles[:, joint] = np.unwrap(np.angle(np.exp(1j * relative)))
    return poses[:, MID_HIP].copy(), lengths, angles


def from_joint_angles(root, lengths, angles):
    """The inverse of to_joint_angles: (T, 25, 2) float64."""
    frames = len(root)
    poses = np.zeros((frames, NUM_JOINTS, 2))
    poses[:, MID_HIP] = root
    for joint in ORDER:  # a joint's reference bone is always built before it
        ref = REFERENCE[joint]
        base = 0.0 if ref is None else _angle(poses[:, ref[1]] - poses[:, ref[0]])
        absolute = base + angles[:, joint]
        direction = np.stack([np.cos(absolute), np.sin(absolute)], axis=-1)
        poses[:, joint] = poses[:, PARENT[joint]] + lengths[:, joint, None] * direction
    return poses


def gain_taps(freqs_hz, gains, fps, half_width=HALF_WIDTH):
    """Zero-phase taps (2 half_width + 1,) whose response follows `gains` at `freqs_hz`
    (linear in between, flat beyond the last), exactly 1 at 0 Hz: frequency sampling on a
    fine grid, Hamming window, the centre tap set so the taps sum to 1."""
    grid = np.fft.rfftfreq(4096, d=1.0 / fps)
    response = np.interp(grid, np.concatenate([[0.0], freqs_hz]), np.concatenate([[1.0], gains]))
    impulse = np.fft.irfft(response, n=4096)
    n = np.arange(-half_width, half_width + 1)
    taps = impulse[n % 4096] * np.hamming(2 * half_width + 1)
    taps[half_width] += 1.0 - taps.sum()  # exactly 1 at 0 Hz; shifting (not scaling) keeps the band gains
    return taps


def equalise(poses, frame_styles, taps, rest_taps=None, root_taps=None):
    """Apply per-style taps (S, K) to (T, 25, 2) poses with style ids (T,): the DRIVEN
    joint angles are filtered, and the mid-hip's path too (by `root_taps` (S, K) when
    given, else by `taps`, as files fitted before the root curve do); with `rest_taps`
    (S, K) the other angles and every bone length too, else they are kept. float32 (T, 25, 2)."""
    root, lengths, angles = to_joint_angles(poses)
    def through(signals, curve):
        return apply_output_filter(signals[:, :, None], frame_styles, curve).astype(np.float64)[:, :, 0]

    root = through(root, taps if root_taps is None else root_taps)
    angles = angles.copy()
    angles[:, DRIVEN] = through(angles[:, DRIVEN], taps)
    if rest_taps is not None:
        rest = through(np.concatenate([lengths[:, BONES], angles[:, REST]], axis=1), rest_taps)
        lengths = lengths.copy()
        lengths[:, BONES] = np.maximum(rest[:, :len(BONES)], 0.0)
        angles[:, REST] = rest[:, len(BONES):]
    return from_joint_angles(root, lengths, angles).astype(np.float32)


def _signals(window, part):
    """(T, C) signals of one (T, 25, 2) window whose spectrum fits the `part` curve: the 2D
    bone vectors its angles (and, for "rest", lengths) draw; for "root", the mid-hip path."""
    if part == "root":
        return window[:, MID_HIP]
    joints = BONES if part == "rest" else DRIVEN
    return (window[:, list(joints)] - window[:, [PARENT[j] for j in joints]]).reshape(len(window), -1)


def signal_spectrum(windows, fps, part="driven"):
    """(frequencies, mean velocity power) of the `part` curve's fitting signals (`_signals`:
    "driven": the DRIVEN joints' bone vectors; "rest": every bone vector; "root": the
    mid-hip path) in (M, T, 25, 2) windows; Hann window, mean removed."""
    rows = [_signals(window, part) for window in np.asarray(windows, dtype=np.float64)]
    return velocity_spectrum(np.stack(rows)[..., None], fps)


def fit_gains(real_windows, generated_windows, fps, smooth_bins=1, part="driven"):
    """(frequencies (F,), gains (F,)): sqrt(real / generated) velocity power of the
    `part` signals per frequency bin (0 Hz left out), averaged over 2 smooth_bins + 1
    neighbouring bins, clipped by clip_gains."""
    freqs, real = signal_spectrum(real_windows, fps, part)
    _, generated = signal_spectrum(generated_windows, fps, part)
    kernel = np.ones(2 * smooth_bins + 1) / (2 * smooth_bins + 1)
    real_s = np.convolve(np.pad(real, smooth_bins, mode="edge"), kernel, mode="valid")
    gen_s = np.convolve(np.pad(generated, smooth_bins, mode="edge"), kernel, mode="valid")
    gains = np.sqrt(real_s / np.maximum(gen_s, 1e-12 * max(gen_s.max(), 1e-300)))
    return freqs[1:], clip_gains(freqs[1:], gains[1:], part)


def clip_gains(freqs, gains, part="driven"):
    """Gains within [MIN_GAIN, MAX_GAIN], and at most 1 from BOOST_LIMIT_HZ up (the rest
    curve: at most 1 everywhere)."""
    if part == "rest":
        return np.clip(gains, MIN_GAIN, 1.0)
    ceiling = np.where(np.asarray(freqs) >= BOOST_LIMIT_HZ, 1.0, MAX_GAIN)
    return np.clip(gains, MIN_GAIN, ceiling)
