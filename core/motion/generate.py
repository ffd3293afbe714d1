"""From a duration, a style timeline and a seed to a sequence of 2D poses:
GP noise -> numpy generator -> output filter -> body units -> neck and mid-hip on their
pairs' midpoints -> joint-angle equaliser ->
the only support's glide off -> beat sync or resampling to the requested fps -> planted feet."""

import math
from dataclasses import dataclass

import numpy as np

from ..data import normalise
from ..errors import DanceError
from ..music.timeline import frame_styles, step_styles
from ..skeleton import MID_HIP
from .beat_sync import sample_poses, sync_times
from .equaliser import equalise as equalise_angles
from .foot_contact import lock_feet
from .latent import sample_gp_noise
from .midpoints import centre_limbs
from .output_filter import apply_output_filter
from .runtime import FRAMES_PER_STEP
from .smoothing import smooth_poses
from .support_glide import hold_support

MIN_DURATION = 0.5
DEFAULT_FPS = 24.0
MAX_SEED = 2**31 - 1  # the largest value Blender's integer fields hold, so a seed means the same everywhere
MIN_FPS, MAX_FPS = 1.0, 240.0


def check_seed(seed):
    """The seed as an int, or one clear DanceError: seeds are whole numbers 0 to MAX_SEED."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) <= MAX_SEED:
        raise DanceError(f"seed {seed} is out of range: use a whole number from 0 to {MAX_SEED}")
    return int(seed)


def check_fps(fps):
    """The frame rate as a float, or one clear DanceError."""
    try:
        value = float(fps)
    except (TypeError, ValueError):
        raise DanceError(f"fps {fps!r} is not a number: use {MIN_FPS:g} to {MAX_FPS:g} frames per second") from None
    if not (MIN_FPS <= value <= MAX_FPS):
        raise DanceError(f"fps {value:g} is out of range: use {MIN_FPS:g} to {MAX_FPS:g} frames per second")
    return value


@dataclass
class Dance:
    poses: np.ndarray  # (N, 25, 2) float32, body units (x viewer's right, y up, torso lengths)
    styles: np.ndarray  # (N,) style id per frame
    style_names: list
    fps: float
    seed: int
    duration: float
    beats: np.ndarray = None  # music beat times (s) the dance was synchronised to, or None
    sync: object = None  # core.motion.beat_sync.SyncReport when beats were given

    def save(self, path):
        """Write the `python -m core generate` output file."""
        np.savez(
            path,
            poses=self.poses.astype(np.float32),
            fps=np.float64(self.fps),
            styles=self.styles.astype(np.int64),
            style_names=np.array(self.style_names),
            seed=np.int64(self.seed),
            duration=np.float64(self.duration),
            beats=np.asarray(self.beats if self.beats is not None else [], dtype=np.float64),
        )


def to_body_units(poses, normalisation):
    """Invert the training normalisation recorded in the weights' metadata."""
    method = normalisation.get("method")
    if method not in normalise.METHODS:
        raise DanceError(f"unknown normalisation '{method}' in the generator's metadata")
    return normalise.to_body_units(poses, method)


def resample_frames(poses, fps_in, fps_out, num_frames):
    """Linear interpolation of an already smooth sequence onto a new frame rate."""
    if fps_in == fps_out and len(poses) >= num_frames:
        return poses[:num_frames]
    t_out = np.arange(num_frames) / float(fps_out)
    src = np.clip(t_out * fps_in, 0, len(poses) - 1)
    lo = np.floor(src).astype(np.int64)
    hi = np.minimum(lo + 1, len(poses) - 1)
    frac = (src - lo)[:, None, None].astype(poses.dtype)
    return poses[lo] * (1 - frac) + poses[hi] * frac


def generate_dance(runtime, duration, seed, segments, fps=None, smooth=True, foot_lock=True, beats=None, beat_sync=True,
                   equalise=True):
    """Generate a dance of `duration` seconds. `segments`: the style timeline (list of
    core.music.timeline.Segment). `foot_lock`: hold planted feet still in 2D
    and keep a foot that is the only support from gliding with the body
    (core.motion.foot_contact, core.motion.support_glide). `beats`: the music's beats (core.music.beats.SongBeats, or
    beat times in s); with `beat_sync` the motion is time-warped onto them
    (core.motion.beat_sync). `equalise`: apply the weights' joint-angle band gains, when they
    have them (core.motion.equaliser). Same seed and inputs give the same poses, bit for bit."""
    duration = float(duration)
    if not math.isfinite(duration) or duration < MIN_DURATION:
        raise DanceError(f"the music is {duration:.2f} s long; a dance needs at least {MIN_DURATION} s")
    fps_out = check_fps(runtime.fps if fps is None else fps)
    seed = check_seed(seed)
    model_fps = runtime.fps
    model_frames = math.ceil(duration * model_fps)
    steps = max(1, math.ceil(model_frames / FRAMES_PER_STEP))
    ids_model = frame_styles(segments, steps * FRAMES_PER_STEP, model_fps, runtime.style_names)
    noise = sample_gp_noise(steps, runtime.noise_channels, rng=seed)
    raw = runtime.forward(noise, step_styles(ids_model, FRAMES_PER_STEP, steps))
    if runtime.filter_taps is not None:
        # trained through this filter: it is part of the model, so it runs whatever `smooth` says
        raw = apply_output_filter(raw, ids_model, runtime.filter_taps)
    poses = to_body_units(raw[:model_frames + 1], runtime.meta.get("normalisation", {"method": "root_window"}))
    poses = centre_limbs(poses)
    if smooth and runtime.filter_taps is None:
        poses = smooth_poses(poses, model_fps)
    planted = None  # the dance whose foot contacts count, when not the output's own
    if equalise and runtime.equaliser_taps is not None:
        hips = poses[:, MID_HIP].astype(np.float64)
        poses = equalise_angles(poses, ids_model[:len(poses)], runtime.equaliser_taps, runtime.equaliser_rest_taps,
                                runtime.equaliser_root_taps)
        if runtime.equaliser_root_taps is not None:
            # the hip-path curve carries the whole body, planted feet too: their contacts are
            # found on the equalised dance back on the network's own hip path, then held
            planted = poses + (hips - poses[:, MID_HIP])[:, None, :]
    if foot_lock:
        poses, planted = hold_support(poses, model_fps, also=planted)
    n_out = max(1, int(round(duration * fps_out)))
    beat_times, times, report = _beat_times(beats), None, None
    if beat_times is not None and beat_sync:
        # the warp is planned on the dance with its feet planted (its accents are those that
        # ship), then the unplanted dance is warped and its feet planted at the output's pace
        planned = lock_feet(poses, model_fps, contacts_from=planted)[0] if foot_lock else poses
        times, report = sync_times(planned, model_fps, n_out, fps_out, duration, beat_times,
                                   [s.start for s in segments[1:]], getattr(beats, "meter", 4),
                                   getattr(beats, "downbeats", None))

    def to_output(frames):
        if times is not None:
            return sample_poses(frames, model_fps, times)
        return resample_frames(frames, model_fps, fps_out, n_out)

    poses = to_output(poses)
    if foot_lock:
        # after the warp: it plays stretches up to 1.25 x as fast, and a foot gliding slowly
        # enough to pass for planted at the model's pace skated in the frames that shipped
        poses, _ = lock_feet(poses, fps_out, contacts_from=None if planted is None else to_output(planted))
    poses = poses.astype(np.float32)
    return Dance(
        poses=poses,
        styles=frame_styles(segments, n_out, fps_out, runtime.style_names),
        style_names=list(runtime.style_names),
        fps=fps_out,
        seed=seed,
        duration=duration,
        beats=beat_times,
        sync=report,
    )


def _beat_times(beats):
    if beats is None:
        return None
    return np.asarray(getattr(beats, "beat_times", beats), dtype=np.float64).ravel()
