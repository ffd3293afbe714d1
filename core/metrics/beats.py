"""Beat alignment score (metrics.md, "Beat alignment score").

Kinematic beats are local minima of the Gaussian-smoothed mean joint speed. The score
averages exp(-d^2 / (2 sigma^2)) over music beats (d = distance to the nearest kinematic
beat) and, as some public code does, over kinematic beats (d = distance to the nearest
music beat). Chance level: the same score against circularly shifted music beats."""

import numpy as np

from ..errors import DanceError
from ._checks import positive, sequence

SMOOTH_SECONDS = 5.0 / 60.0  # sigma of the speed smoothing: 5 frames at 60 fps
ALIGN_SIGMA = 0.05  # seconds


def gaussian_smooth(signal, sigma):
    """1D Gaussian filter with mirrored edges (scipy's when present)."""
    signal = np.asarray(signal, dtype=np.float64)
    if sigma <= 0:
        return signal.copy()
    try:
        from scipy.ndimage import gaussian_filter1d
    except ImportError:
        radius = int(4.0 * sigma + 0.5)
        x = np.arange(-radius, radius + 1)
        kernel = np.exp(-0.5 * (x / sigma) ** 2)
        kernel /= kernel.sum()
        padded = np.pad(signal, radius, mode="symmetric")
        return np.convolve(padded, kernel, mode="valid")
    return gaussian_filter1d(signal, sigma, mode="reflect")


def joint_speed(poses, fps):
    """Mean joint speed per frame (T,), units per second, from central differences so
    a minimum lands on its frame rather than half a frame late."""
    arr = sequence(poses, None, min_frames=2)
    return np.linalg.norm(np.gradient(arr, axis=0), axis=-1).mean(axis=1) * fps


def kinematic_beats(poses, fps, smooth_seconds=SMOOTH_SECONDS):
    """Times (s) of the local minima of the smoothed mean joint speed."""
    fps = positive(fps, "fps")
    speed = gaussian_smooth(joint_speed(poses, fps), smooth_seconds * fps)
    inner = (speed[1:-1] < speed[:-2]) & (speed[1:-1] <= speed[2:])
    return (np.nonzero(inner)[0] + 1) / fps


def _nearest_distance(points, targets):
    targets = np.sort(np.asarray(targets, dtype=np.float64))
    points = np.asarray(points, dtype=np.float64)
    idx = np.clip(np.searchsorted(targets, points), 1, len(targets) - 1) if len(targets) > 1 else None
    if idx is None:
        return np.abs(points - targets[0])
    return np.minimum(np.abs(points - targets[idx - 1]), np.abs(points - targets[idx]))


def _score(points, targets, sigma):
    if len(points) == 0 or len(targets) == 0:
        return 0.0
    d = _nearest_distance(points, targets)
    return float(np.mean(np.exp(-(d ** 2) / (2.0 * sigma ** 2))))


def beat_alignment(music_beats, motion_beats, sigma=ALIGN_SIGMA):
    """{'music': mean over music beats, 'motion': mean over kinematic beats}."""
    sigma = positive(sigma, "beat alignment sigma")
    music = np.asarray(music_beats, dtype=np.float64).ravel()
    motion = np.asarray(motion_beats, dtype=np.float64).ravel()
    return {"music": _score(music, motion, sigma), "motion": _score(motion, music, sigma)}


def shifted_beats(music_beats, duration, shift):
    """Music beats circularly shifted by `shift` seconds within [0, duration)."""
    return np.sort(np.mod(np.asarray(music_beats, dtype=np.float64) + shift, duration))


def chance_alignment(music_beats, motion_beats, duration, seed, shifts=32, sigma=ALIGN_SIGMA):
    """Mean score against music beats circularly shifted by seeded random offsets
    (at least 0.5 s away from no shift, so a dance that follows the beat does not get
    credit for it)."""
    duration = positive(duration, "duration")
    rng = np.random.default_rng(seed)
    margin = min(0.5, duration / 4.0)
    offsets = rng.uniform(margin, duration - margin, size=int(shifts))
    scores = [beat_alignment(shifted_beats(music_beats, duration, s), motion_beats, sigma) for s in offsets]
    return {key: float(np.mean([s[key] for s in scores])) for key in ("music", "motion")}


def beat_alignment_report(music_beats, poses, fps, seed, sigma=ALIGN_SIGMA, shifts=32):
    """Both averages, their chance levels, and the beats themselves (for plots)."""
    fps = positive(fps, "fps")
    duration = len(poses) / fps
    music = np.asarray(music_beats, dtype=np.float64).ravel()
    music = music[(music >= 0) & (music < duration)]
    if len(music) == 0:
        raise DanceError("beat alignment: the beat tracker found no music beats inside the dance")
    motion = kinematic_beats(poses, fps)
    score = beat_alignment(music, motion, sigma)
    chance = chance_alignment(music, motion, duration, seed, shifts, sigma)
    return {
        "music_average": score["music"],
        "motion_average": score["motion"],
        "chance_music_average": chance["music"],
        "chance_motion_average": chance["motion"],
        "music_beats": music.tolist(),
        "motion_beats": motion.tolist(),
        "duration": duration,
    }


def music_beats_from_audio(samples, rate):
    """Beat times (s) from a real beat tracker (core.music.tempo, imported on use)."""
    from ..music import tempo

    result = tempo.estimate_beats(samples, rate)
    beats = getattr(result, "beats", result)
    if isinstance(beats, tuple):  # (tempo, beat_times) style return values
        beats = beats[-1]
    return np.asarray(beats, dtype=np.float64).ravel()
