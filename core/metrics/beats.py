"""Beat alignment score (metrics.md, "Beat alignment score") and the on-beat share.

Kinematic beats are local minima of the Gaussian-smoothed mean joint speed. The score
averages exp(-d^2 / (2 sigma^2)) over music beats (d = distance to the nearest kinematic
beat) and, as some public code does, over kinematic beats (d = distance to the nearest
music beat). Chance level: the same score against circularly shifted music beats.

Motion beats (the beat-sync issue's definition, used by core.motion.beat_sync and by
scripts/bench_beats.py): the kinematic beats whose smoothed speed dips below
MOTION_BEAT_DEPTH x its centred LOCAL_MEAN_SECONDS mean, i.e. the visible accents, not
every wobble. On-beat share: the part of them within +-1 frame of a music beat; its
chance level is the same share against the music shifted by half a beat. numpy only
(the add-on runs the motion beats inside Blender)."""

import numpy as np

from ..errors import DanceError
from ._checks import positive, sequence

SMOOTH_SECONDS = 5.0 / 60.0  # sigma of the speed smoothing: 5 frames at 60 fps
ALIGN_SIGMA = 0.05  # seconds
MOTION_BEAT_DEPTH = 0.8  # a motion beat's speed is below this share of the local mean
LOCAL_MEAN_SECONDS = 1.0  # width of the centred mean it is compared with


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


def _numpy_gaussian_smooth(signal, sigma):
    """gaussian_smooth without scipy: the same kernel (radius 4 sigma) and mirrored edges,
    so motion beats are the same in Blender (numpy only) and here, bit for bit."""
    signal = np.asarray(signal, dtype=np.float64)
    if sigma <= 0 or len(signal) < 2:
        return signal.copy()
    radius = min(int(4.0 * sigma + 0.5), len(signal) - 1)
    x = np.arange(-radius, radius + 1)
    kernel = np.exp(-0.5 * (x / sigma) ** 2)
    kernel /= kernel.sum()
    return np.convolve(np.pad(signal, radius, mode="symmetric"), kernel, mode="valid")


def motion_beat_frames(poses, fps, depth=MOTION_BEAT_DEPTH, local_seconds=LOCAL_MEAN_SECONDS,
                       smooth_seconds=SMOOTH_SECONDS):
    """(frames, dips): frame indices of the motion beats and how deep each dips, 1 - speed
    / local mean (> 1 - depth). Local minima of the smoothed mean 2D joint speed that
    fall below `depth` x its centred mean over `local_seconds` (near the ends, the mean
    of the part of the window inside the dance)."""
    fps = positive(fps, "fps")
    speed = _numpy_gaussian_smooth(joint_speed(poses, fps), smooth_seconds * fps)
    if len(speed) < 3:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    k = max(3, int(round(local_seconds * fps)) | 1)
    box = np.ones(k)
    local = np.convolve(speed, box, mode="same") / np.convolve(np.ones_like(speed), box, mode="same")
    inner = (speed[1:-1] < speed[:-2]) & (speed[1:-1] <= speed[2:])
    frames = np.nonzero(inner)[0] + 1
    ratio = speed[frames] / np.maximum(local[frames], 1e-12)
    keep = (ratio < depth) & (local[frames] > 1e-9)
    return frames[keep].astype(np.int64), 1.0 - ratio[keep]


def motion_beats(poses, fps, **kwargs):
    """Times (s) of the motion beats (motion_beat_frames / fps)."""
    return motion_beat_frames(poses, fps, **kwargs)[0] / float(fps)


def half_beat_shifted(music_beats):
    """The music beats moved by half of the local beat period (midpoints between beats;
    the first and last move by half their neighbouring period): the chance level of the
    on-beat share."""
    beats = np.sort(np.asarray(music_beats, dtype=np.float64).ravel())
    if len(beats) < 2:
        return beats.copy()
    return np.concatenate([(beats[:-1] + beats[1:]) / 2.0, [beats[-1] + (beats[-1] - beats[-2]) / 2.0]])


def on_beat_share(motion, music_beats, fps, frames=1.0):
    """Share of motion beats (s) within +-`frames` frames at `fps` of a music beat (0 when
    there are no motion beats or no music beats)."""
    motion = np.asarray(motion, dtype=np.float64).ravel()
    music = np.asarray(music_beats, dtype=np.float64).ravel()
    if len(motion) == 0 or len(music) == 0:
        return 0.0
    tolerance = frames / positive(fps, "fps") + 1e-9
    return float(np.mean(_nearest_distance(motion, music) <= tolerance))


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
