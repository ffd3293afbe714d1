"""The GAN's training set: fixed-length 2D BODY_25 windows with a style label each.

Sources (detected from the folder's layout):
- "cmu": Acclaim files as in ../shared/data/cmu (NN.asf + NN_MM.amc; styles and frame
  rates from core.data.cmu);
- "bvh": `<root>/<style>/**/*.bvh` (frame rate from each file);
- "original": the paper's dataset, `<root>/<style>/<clip>/openpose/json/*.json` or
  `<root>/<style>/<clip>/data/*.npy`, 15 fps.
3D sources become BODY_25 in 3D, have capture glitches repaired (core.data.repair), are
resampled to `fps`, and are seen by several
virtual cameras (front-biased yaws relative to where the dancer faces, jittered
distance, elevation and aim height, each also mirrored). 2D sources are gap-filled and
resampled, without camera augmentation. Windows of `window` frames are cut with
`stride` (`scarce_stride` for styles with under half the frames of the largest) and
normalised per `normalisation` (core.data.normalise). The split holds out whole clips
(CMU: whole trials; a salsa couple's two trials together), ~`val_fraction` per style: by
default the clips that move most like the rest of their style (`split_rule` "matched"), or a
seeded draw ("random")."""

import hashlib
import json
import os
import sys
import time
import zlib
from dataclasses import dataclass, field, replace
from functools import partial

import numpy as np

from ..atomic import write_atomically
from ..errors import DanceError
from ..skeleton import MID_HIP, NECK
from . import cmu
from .asf_amc import load_asf_amc, parse_asf
from .body25 import front_view, mean_facing, to_body25
from .bvh import load_bvh
from .camera import camera_rig, project
from .gapfill import fill_missing
from .normalise import METHODS, normalise
from .openpose import ORIGINAL_FPS, find_original_clips, load_clip
from .repair import repair_glitches
from .resample import resample

CACHE_VERSION = 4  # 4: the matched split rule
DEFAULT_YAWS = (0.0, 25.0, -25.0, 50.0, -50.0, 90.0, -90.0, 180.0)  # degrees from the dancer's facing
MIN_JOINTS_IN_FRAME = 8  # 2D frames with fewer detected joints split a clip
SPLITS = ("train", "val", "all")
SPLIT_RULES = ("matched", "random")


@dataclass
class MotionWindows:
    windows: np.ndarray  # float32 (M, window, 25, 2)
    styles: np.ndarray  # int64 (M,)
    style_names: tuple
    clip_ids: np.ndarray  # str (M,)
    params: np.ndarray  # float32 normalisation parameters, see normalise.normalise
    normalisation: str
    fps: float
    window: int
    views: np.ndarray  # int16 (M,): camera index per clip (-1 for 2D sources)
    mirrored: np.ndarray  # bool (M,)
    starts: np.ndarray  # int32 (M,): first frame within the clip
    is_val: np.ndarray  # bool (M,)
    info: dict = field(default_factory=dict)

    def __len__(self):
        return int(self.windows.shape[0])

    def subset(self, mask):
        mask = np.asarray(mask)
        fields = ("windows", "styles", "clip_ids", "params", "views", "mirrored", "starts", "is_val")
        parts = {name: getattr(self, name)[mask] for name in fields}
        return MotionWindows(style_names=self.style_names, normalisation=self.normalisation, fps=self.fps,
                             window=self.window, info=dict(self.info), **parts)

    def counts(self):
        return {name: int(np.sum(self.styles == i)) for i, name in enumerate(self.style_names)}

    def clips(self):
        return sorted(set(self.clip_ids.tolist()))

    def save(self, path):
        meta = {"style_names": list(self.style_names), "normalisation": self.normalisation, "fps": self.fps,
                "window": self.window, "info": self.info, "cache_version": CACHE_VERSION}
        write_atomically(path, lambda tmp: np.savez(
            tmp, windows=self.windows, styles=self.styles, clip_ids=self.clip_ids, params=self.params,
            views=self.views, mirrored=self.mirrored, starts=self.starts, is_val=self.is_val,
            meta=np.array(json.dumps(meta))))

    @classmethod
    def load(cls, path):
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            return cls(windows=data["windows"], styles=data["styles"], clip_ids=data["clip_ids"],
                       params=data["params"], views=data["views"], mirrored=data["mirrored"],
                       starts=data["starts"], is_val=data["is_val"], style_names=tuple(meta["style_names"]),
                       normalisation=meta["normalisation"], fps=meta["fps"], window=meta["window"],
                       info=meta["info"])


# ---------------------------------------------------------------- sources

def detect_source(data_dir):
    """'cmu', 'bvh' or 'original' for a data folder; DanceError saying what each layout
    looks like when it matches none."""
    data_dir = os.fspath(data_dir)
    if not os.path.isdir(data_dir):
        raise DanceError(f"data folder not found: {data_dir}")
    names = os.listdir(data_dir)
    if any(n.lower().endswith(".amc") for n in names) and any(n.lower().endswith(".asf") for n in names):
        return "cmu"
    if find_original_clips(data_dir):
        return "original"
    for style in names:
        style_dir = os.path.join(data_dir, style)
        if os.path.isdir(style_dir):
            for _, _, files in os.walk(style_dir):
                if any(f.lower().endswith(".bvh") for f in files):
                    return "bvh"
    raise DanceError(
        f"{data_dir} matches none of the supported data layouts: a CMU folder (NN.asf with NN_MM.amc "
        "trials), a BVH tree (<dir>/<style>/*.bvh), or the original dataset "
        "(<dir>/<style>/<clip>/openpose/json/*.json or <dir>/<style>/<clip>/data/*.npy)")


@dataclass
class Clip:
    clip_id: str
    style: str
    group: str  # clips of one group fall on the same side of the split
    load: object  # () -> (sequence, fps, dims): 3D (T, 25, 3) or 2D keypoints (T, 25, 3)
    dims: int


def list_clips(data_dir, kind):
    data_dir = os.fspath(data_dir)
    clips, notes = [], []
    if kind == "cmu":
        trials, unknown = cmu.find_trials(data_dir)
        if unknown:
            notes.append(f"ignored {len(unknown)} CMU trials without a style in core/data/cmu.py: {', '.join(unknown)}")
        skeletons = {}

        def loader(asf, amc, fps):
            def load():
                if asf not in skeletons:
                    skeletons[asf] = parse_asf(asf)
                motion = load_asf_amc(asf, amc, fps, skeleton=skeletons[asf])
                return to_body25(motion), motion.fps
            return load

        for trial, style, fps, asf, amc in trials:
            clips.append(Clip(trial, style, cmu.split_group(trial), loader(asf, amc, fps), 3))
    elif kind == "bvh":
        for style in sorted(os.listdir(data_dir)):
            style_dir = os.path.join(data_dir, style)
            if not os.path.isdir(style_dir):
                continue
            for root, _, files in sorted(os.walk(style_dir)):
                for name in sorted(files):
                    if name.lower().endswith(".bvh"):
                        path = os.path.join(root, name)
                        rel = os.path.relpath(path, data_dir)

                        def load(path=path):
                            motion = load_bvh(path)
                            return to_body25(motion), motion.fps
                        clips.append(Clip(rel, style, rel, load, 3))
    elif kind == "original":
        for style, clip, fmt, folder in find_original_clips(data_dir):
            def load(fmt=fmt, folder=folder):
                return load_clip(fmt, folder), ORIGINAL_FPS
            cid = f"{style}/{clip}"
            clips.append(Clip(cid, style, cid, load, 2))
    else:
        raise DanceError(f"unknown data source '{kind}'")
    return clips, notes


def _valid_runs(keypoints, min_length):
    ok = (keypoints[..., 2] > 0).sum(axis=1) >= MIN_JOINTS_IN_FRAME
    runs, start = [], None
    for t, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = t
        elif not good and start is not None:
            if t - start >= min_length:
                runs.append((start, t))
            start = None
    return runs


def _clip_seed(seed, clip_id):
    return np.random.default_rng([int(seed), zlib.crc32(clip_id.encode("utf-8"))])


def _cut(sequence, window, stride):
    starts = np.arange(0, len(sequence) - window + 1, stride)
    if starts.size == 0:
        return np.zeros((0, window) + sequence.shape[1:]), starts
    index = starts[:, None] + np.arange(window)[None, :]
    return sequence[index], starts


# ---------------------------------------------------------------- building

def _fingerprint(data_dir, settings):
    h = hashlib.sha1(json.dumps(settings, sort_keys=True).encode())
    for root, _, files in sorted(os.walk(data_dir)):
        for name in sorted(files):
            st = os.stat(os.path.join(root, name))
            h.update(f"{os.path.relpath(os.path.join(root, name), data_dir)}:{st.st_size}:{int(st.st_mtime)}".encode())
    return h.hexdigest()[:16]


def _split_groups(group_frames, val_fraction, seed):
    """{group: is_val}. `group_frames`: {style: {group: frames}}. Per style, groups are
    visited in a seeded random order and held out until they hold about `val_fraction`
    of the style's frames (whole groups only; at least one on each side when a style
    has two or more groups)."""
    rng = np.random.default_rng(int(seed))
    val = {}
    for style in sorted(group_frames):
        frames = group_frames[style]
        groups = sorted(frames)
        target = val_fraction * sum(frames.values())
        chosen, held = set(), 0
        if len(groups) >= 2 and val_fraction > 0:
            for g in rng.permutation(groups).tolist():
                if held >= 0.75 * target or len(chosen) == len(groups) - 1:
                    break
                if held + frames[g] <= 1.5 * target:
                    chosen.add(g)
                    held += frames[g]
            if not chosen:
                chosen.add(min(groups, key=lambda g: (frames[g], g)))
        for g in groups:
            val[g] = g in chosen
    return val


def _window_speeds(points, window):
    """Mean joint speed of `points` (T, 25, 2 or 3) over each `window`-frame stretch (half
    overlapping), in the piece's median torso lengths (neck to mid-hip) per frame, as a
    camera in front of the dancer sees it: 3D stretches are turned to face the camera by
    their mean facing and their depth dropped, as the motion-quality check sees real trials."""
    points = np.asarray(points, dtype=np.float64)
    step = max(1, window // 2)
    starts = range(0, max(1, len(points) - window + 1), step)
    stretches = [points[a:a + window] for a in starts]
    if points.shape[-1] == 3:
        stretches = [front_view(w) for w in stretches]
    every = np.concatenate(stretches)
    torso = float(np.median(np.linalg.norm(every[:, NECK] - every[:, MID_HIP], axis=-1)))
    return [float(np.linalg.norm(np.diff(w, axis=0), axis=-1).mean()) / max(torso, 1e-9) for w in stretches]


def _speed_mismatch(held, kept):
    """How unlike two samples of window speeds are: their Wasserstein-1 distance over the
    kept sample's mean, plus |log| of the ratio of their means (W1 alone lets a mostly slow
    set with one fast clip pass for a typical one)."""
    from scipy.stats import wasserstein_distance

    mean_kept = max(float(np.mean(kept)), 1e-12)
    return (wasserstein_distance(held, kept) / mean_kept
            + abs(float(np.log(max(float(np.mean(held)), 1e-12) / mean_kept))))


def _held_out_score(held, frames, speeds, target):
    """Sort key of a held-out set of groups: speed mismatch, then distance from the target
    share, then the names."""
    samples = [[v for g in sorted(frames) if (g in held) == side for v in speeds[g]] for side in (True, False)]
    return _speed_mismatch(*samples), abs(sum(frames[g] for g in held) - target), held


def _matched_split(group_frames, group_speeds, val_fraction):
    """{group: is_val}. `group_frames`: {style: {group: frames}}; `group_speeds`: {style:
    {group: [window speeds]}} (_window_speeds). Per style, the whole groups to hold out are
    the ones, among all sets holding 0.75-1.5 x `val_fraction` of the style's frames (at
    least one group on each side), whose window speeds are distributed most like the
    remaining groups' (_speed_mismatch): a held-out set that moves like the training set,
    so "generated moves at 1.0 x held-out real" means "at the speed it was trained on".
    Exhaustive up to 16 groups, greedy beyond; ties go to the share nearest `val_fraction`."""
    from itertools import combinations

    val = {}
    for style in sorted(group_frames):
        frames, speeds = group_frames[style], group_speeds[style]
        groups = sorted(frames)
        target = val_fraction * sum(frames.values())
        chosen = ()
        if len(groups) >= 2 and val_fraction > 0:
            score = partial(_held_out_score, frames=frames, speeds=speeds, target=target)
            if len(groups) <= 16:
                options = [c for k in range(1, len(groups)) for c in combinations(groups, k)
                           if 0.75 * target <= sum(frames[g] for g in c) <= 1.5 * target]
            else:
                held = ()
                while sum(frames[g] for g in held) < 0.75 * target and len(held) < len(groups) - 1:
                    held = min((tuple(sorted(held + (g,))) for g in groups if g not in held), key=score)
                options = [held]
            if not options:  # no set fits the share: the smallest group, as the random rule does
                options = [(min(groups, key=lambda g: (frames[g], g)),)]
            chosen = min(options, key=score)
        for g in groups:
            val[g] = g in chosen
    return val


def build_motion_windows(data_dir, styles=None, fps=24.0, window=64, normalisation="root_window", seed=0,
                         split="train", stride=32, scarce_stride=16, yaws=DEFAULT_YAWS, mirror=True,
                         val_fraction=0.15, split_rule="matched", cache_dir=None, log=None):
    """Build (or load from `cache_dir`) the windows of `data_dir` and return the
    requested split ('train', 'val' or 'all') as MotionWindows. `split_rule`: which whole
    clips are held out, 'matched' (those that move most like the rest, _matched_split) or
    'random' (seeded, _split_groups: what runs before the matched rule were trained on)."""
    if split not in SPLITS:
        raise DanceError(f"unknown split '{split}': use one of {', '.join(SPLITS)}")
    if split_rule not in SPLIT_RULES:
        raise DanceError(f"unknown split rule '{split_rule}': use one of {', '.join(SPLIT_RULES)}")
    if normalisation not in METHODS:
        raise DanceError(f"unknown normalisation '{normalisation}': use one of {', '.join(METHODS)}")
    if window < 4 or stride < 1 or scarce_stride < 1:
        raise DanceError(f"window ({window}) must be at least 4 frames and strides at least 1")
    if not fps or fps <= 0:
        raise DanceError(f"fps must be positive, got {fps}")
    data_dir = os.path.abspath(os.fspath(data_dir))
    kind = detect_source(data_dir)
    settings = {"kind": kind, "styles": sorted(styles) if styles else None, "fps": float(fps), "window": int(window),
                "normalisation": normalisation, "seed": int(seed), "stride": int(stride),
                "scarce_stride": int(scarce_stride), "yaws": [float(y) for y in yaws], "mirror": bool(mirror),
                "val_fraction": float(val_fraction), "split_rule": split_rule, "version": CACHE_VERSION,
                "data_dir": data_dir}
    cache_path = None
    if cache_dir:
        os.makedirs(cache_dir, exist_ok=True)
        cache_path = os.path.join(cache_dir, f"motion_windows_{_fingerprint(data_dir, settings)}.npz")
        if os.path.isfile(cache_path):
            try:
                data = MotionWindows.load(cache_path)
            except (OSError, ValueError, KeyError):
                data = None  # unreadable (e.g. cut short): rebuild it
            if data is not None:
                if log:
                    log(f"loaded {len(data)} windows from cache {cache_path}")
                return _select(data, split)
    data = _build(data_dir, kind, settings, log)
    if cache_path:
        data.save(cache_path)
        if log:
            log(f"cached {len(data)} windows in {cache_path}")
    return _select(data, split)


def _select(data, split):
    if split == "all":
        return data
    return data.subset(data.is_val if split == "val" else ~data.is_val)


def _build(data_dir, kind, settings, log):
    started = time.time()
    clips, notes = list_clips(data_dir, kind)
    wanted = settings["styles"]
    if wanted:
        present = sorted({c.style for c in clips})
        unknown = [s for s in wanted if s not in present]
        if unknown:
            raise DanceError(f"style '{unknown[0]}' is not in {data_dir} (it has: {', '.join(present) or 'none'})")
        clips = [c for c in clips if c.style in wanted]
    if not clips:
        raise DanceError(f"{data_dir} holds no usable clips")
    fps, window = settings["fps"], settings["window"]
    # load and resample every clip first: strides depend on how much data each style has
    sequences, repairs = [], {}
    for n, clip in enumerate(clips, 1):
        seq, src_fps = clip.load()
        if clip.dims == 3:
            seq, replaced, unpaired = repair_glitches(seq, src_fps)
            if replaced or unpaired:
                repairs[clip.clip_id] = {"joint_frames_interpolated": replaced, "single_jumps_left": unpaired}
            pieces = [resample(seq, src_fps, fps)]
        else:
            min_src = int(np.ceil(window * src_fps / fps)) + 1
            pieces = []
            for a, b in _valid_runs(seq, min_src):
                poses, _ = fill_missing(seq[a:b])
                pieces.append(resample(poses, src_fps, fps))
        pieces = [p for p in pieces if len(p) >= window]
        if not pieces:
            notes.append(f"{clip.clip_id}: shorter than one {window}-frame window at {fps:g} fps, not used")
        sequences.append((clip, pieces))
        if log:
            frames = sum(len(p) for p in pieces)
            log(f"[{n}/{len(clips)}] {clip.clip_id} ({clip.style}): {frames} frames at {fps:g} fps")
    style_names = tuple(sorted({c.style for c, pieces in sequences if pieces}))
    if not style_names:
        raise DanceError(f"{data_dir}: no clip is long enough for one {window}-frame window at {fps:g} fps")
    frames_per_style = {s: sum(len(p) for c, ps in sequences if c.style == s for p in ps) for s in style_names}
    most = max(frames_per_style.values())
    stride_of = {s: settings["scarce_stride"] if frames_per_style[s] < 0.5 * most else settings["stride"]
                 for s in style_names}
    group_frames = {}
    for clip, pieces in sequences:
        if pieces:
            per_style = group_frames.setdefault(clip.style, {})
            per_style[clip.group] = per_style.get(clip.group, 0) + sum(len(p) for p in pieces)
    if settings["split_rule"] == "matched":
        group_speeds = {}
        for clip, pieces in sequences:
            for piece in pieces:
                group_speeds.setdefault(clip.style, {}).setdefault(clip.group, []).extend(
                    _window_speeds(piece if clip.dims == 3 else piece[..., :2], window))
        val_of_group = _matched_split(group_frames, group_speeds, settings["val_fraction"])
    else:
        val_of_group = _split_groups(group_frames, settings["val_fraction"], settings["seed"])
    cameras = {}  # clip -> per piece, per view: yaw, elevation (rad), distance, target x, y, z (m)
    parts = {k: [] for k in ("windows", "styles", "clip_ids", "views", "mirrored", "starts", "is_val")}
    for clip, pieces in sequences:
        if not pieces:
            continue
        stride = stride_of[clip.style]
        rng = _clip_seed(settings["seed"], clip.clip_id)
        for piece in pieces:
            if clip.dims == 3:
                head = piece[: max(1, int(fps))]
                facing = mean_facing(head)
                centre = piece[:, 8, :2].mean(axis=0)
                cams = camera_rig(centre, facing, settings["yaws"], rng)
                cameras.setdefault(clip.clip_id, []).append(
                    [[c.yaw, c.elevation, c.distance, *c.target] for c in cams])
                mirrors = (False, True) if settings["mirror"] else (False,)
                images = [(v, m, project(piece, replace(cam, mirror=m))) for v, cam in enumerate(cams) for m in mirrors]
            else:
                images = [(-1, False, piece)]
            for v, m, image in images:
                cut, starts = _cut(image, window, stride)
                if not len(cut):
                    continue
                parts["windows"].append(cut)
                parts["starts"].append(starts)
                count = len(cut)
                parts["styles"].append(np.full(count, style_names.index(clip.style)))
                parts["clip_ids"].append(np.full(count, clip.clip_id))
                parts["views"].append(np.full(count, v))
                parts["mirrored"].append(np.full(count, m))
                parts["is_val"].append(np.full(count, val_of_group[clip.group]))
    raw = np.concatenate(parts["windows"])
    normalised, params = normalise(raw, settings["normalisation"])
    val_clips = sorted({c.clip_id for c, ps in sequences if ps and val_of_group[c.group]})
    info = {"source": kind, "data_dir": data_dir, "notes": notes, "strides": stride_of,
            "frames_per_style": frames_per_style, "val_clips": val_clips, "cameras": cameras, "glitch_repairs": repairs,
            "build_seconds": round(time.time() - started, 2), "settings": settings}
    data = MotionWindows(
        windows=normalised.astype(np.float32), styles=np.concatenate(parts["styles"]).astype(np.int64),
        style_names=style_names, clip_ids=np.concatenate(parts["clip_ids"]).astype(str),
        params=params.astype(np.float32), normalisation=settings["normalisation"], fps=fps, window=window,
        views=np.concatenate(parts["views"]).astype(np.int16), mirrored=np.concatenate(parts["mirrored"]).astype(bool),
        starts=np.concatenate(parts["starts"]).astype(np.int32), is_val=np.concatenate(parts["is_val"]).astype(bool),
        info=info,
    )
    if log:
        log(f"built {len(data)} windows ({', '.join(f'{k} {v}' for k, v in data.counts().items())}) "
            f"in {info['build_seconds']} s")
        for note in notes:
            log(f"note: {note}")
    return data


def default_log(message):
    print(message, file=sys.stderr, flush=True)
