"""3D motion capture for the learned lifter: every CMU trial as BODY_25 joints (Z up,
metres) at the lifter's frame rate, each marked training or held out.

The lifter's split is the GAN's former one, the random rule (core.data.dataset.
_split_groups, val_fraction 0.15, seed 0, 24 fps frame counts, 64-frame windows): whole
trials (a salsa couple's two trials together), about 15 % of each style's frames. It stays
so because the shipped lifter was trained on it; the GAN now holds out its 'matched'
trials, some of which the lifter has seen (which only matters for 3D numbers measured on
the GAN's held-out trials; the lifter's own figures use these held-out trials).
Trials are loaded, glitch-repaired and resampled exactly as core.data.dataset does for
the GAN's windows. The prepared set is cached as one .npz (numpy only, no pickles)."""

import hashlib
import json
import os
import time
from dataclasses import dataclass

import numpy as np

from ..atomic import write_atomically
from ..errors import DanceError
from ..data.dataset import _split_groups, detect_source, list_clips
from ..data.repair import repair_glitches
from ..data.resample import resample

LIFTER_FPS = 24.0
# The random split's settings as the GAN trainer used them (build_motion_windows defaults,
# core.train.gan's --fps and --seed defaults, --split random): the shipped lifter's held-out trials.
GAN_WINDOW = 64
GAN_VAL_FRACTION = 0.15
GAN_SPLIT_SEED = 0
CACHE_VERSION = 1


@dataclass
class MocapSet:
    trials: tuple  # trial ids, e.g. "05_03"
    styles: tuple  # style of each trial
    sequences: list  # float32 (T_i, 25, 3) per trial, Z up, metres, at `fps`
    is_val: np.ndarray  # bool per trial: held out (the GAN's validation split)
    fps: float

    def split(self, which):
        """Indices of the 'train' or 'val' trials."""
        if which not in ("train", "val"):
            raise DanceError(f"unknown split '{which}': use train or val")
        want = which == "val"
        return [i for i in range(len(self.trials)) if bool(self.is_val[i]) == want]

    def frames(self, indices=None):
        indices = range(len(self.trials)) if indices is None else indices
        return int(sum(len(self.sequences[i]) for i in indices))

    def save(self, path):
        lengths = np.array([len(s) for s in self.sequences], dtype=np.int64)
        meta = {"trials": list(self.trials), "styles": list(self.styles), "fps": self.fps,
                "cache_version": CACHE_VERSION}
        joints = np.concatenate(self.sequences).astype(np.float32)
        write_atomically(path, lambda tmp: np.savez(tmp, joints=joints, lengths=lengths,
                                                     is_val=self.is_val.astype(bool), meta=np.array(json.dumps(meta))))

    @classmethod
    def load(cls, path):
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            if meta.get("cache_version") != CACHE_VERSION:
                raise DanceError(f"{path} is an older mocap cache: delete it to rebuild")
            bounds = np.concatenate([[0], np.cumsum(data["lengths"])])
            joints = data["joints"]
            sequences = [joints[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
            return cls(trials=tuple(meta["trials"]), styles=tuple(meta["styles"]), sequences=sequences,
                       is_val=data["is_val"].astype(bool), fps=float(meta["fps"]))


def _fingerprint(data_dir, fps):
    h = hashlib.sha1(json.dumps({"fps": float(fps), "version": CACHE_VERSION, "window": GAN_WINDOW,
                                 "val_fraction": GAN_VAL_FRACTION, "seed": GAN_SPLIT_SEED}).encode())
    for name in sorted(os.listdir(data_dir)):
        if name.lower().endswith((".asf", ".amc")):
            st = os.stat(os.path.join(data_dir, name))
            h.update(f"{name}:{st.st_size}:{int(st.st_mtime)}".encode())
    return h.hexdigest()[:16]


def build_mocap(data_dir, fps=LIFTER_FPS, log=None):
    """Load every known CMU trial of `data_dir` and split it with the random rule."""
    data_dir = os.path.abspath(os.fspath(data_dir))
    if detect_source(data_dir) != "cmu":
        raise DanceError(f"{data_dir} is not a CMU motion-capture folder (NN.asf with NN_MM.amc trials): "
                         "the lifter trains on 3D motion capture")
    clips, _ = list_clips(data_dir, "cmu")
    trials, styles, sequences, groups, split_frames = [], [], [], [], {}
    for n, clip in enumerate(clips, 1):
        seq, src_fps = clip.load()
        seq, _, _ = repair_glitches(seq, src_fps)
        gan_piece = resample(seq, src_fps, 24.0)  # the GAN's split counts its own 24 fps frames
        ours = gan_piece if fps == 24.0 else resample(seq, src_fps, fps)
        if len(gan_piece) >= GAN_WINDOW:
            per_style = split_frames.setdefault(clip.style, {})
            per_style[clip.group] = per_style.get(clip.group, 0) + len(gan_piece)
        trials.append(clip.clip_id)
        styles.append(clip.style)
        sequences.append(ours.astype(np.float32))
        groups.append(clip.group)
        if log:
            log(f"[{n}/{len(clips)}] {clip.clip_id} ({clip.style}): {len(ours)} frames at {fps:g} fps")
    if not trials:
        raise DanceError(f"{data_dir} holds no known CMU dance trials (see core/data/cmu.py)")
    val_of_group = _split_groups(split_frames, GAN_VAL_FRACTION, GAN_SPLIT_SEED)
    is_val = np.array([val_of_group.get(g, False) for g in groups], dtype=bool)
    return MocapSet(trials=tuple(trials), styles=tuple(styles), sequences=sequences, is_val=is_val, fps=float(fps))


def load_mocap(data_dir, cache_dir=None, fps=LIFTER_FPS, log=None):
    """The MocapSet of `data_dir`, from `cache_dir` when it was prepared before."""
    data_dir = os.path.abspath(os.fspath(data_dir))
    if not os.path.isdir(data_dir):
        raise DanceError(f"motion-capture folder not found: {data_dir}")
    path = None
    if cache_dir:
        os.makedirs(cache_dir, exist_ok=True)
        path = os.path.join(cache_dir, f"mocap_{_fingerprint(data_dir, fps)}.npz")
        if os.path.isfile(path):
            return MocapSet.load(path)
    started = time.time()
    data = build_mocap(data_dir, fps, log)
    if path:
        data.save(path)
        if log:
            log(f"prepared {len(data.trials)} trials ({data.frames()} frames) in {time.time() - started:.0f} s: {path}")
    return data
