"""Generated dances as written by `python -m core generate` (npz: poses, fps, styles,
style_names, seed, duration), grouped by the music they were made for, and cut into
the same 64-frame windows as the real data."""

import os
import re

import numpy as np

from ..errors import DanceError
from ._checks import npz_arrays
from .normalise import resample, windows as cut_windows

REQUIRED = ("poses", "fps", "styles", "style_names", "seed", "duration")
SEED_SUFFIX = re.compile(r"([_.-]seed[_-]?\d+)$", re.IGNORECASE)


def music_key(path):
    """Dances of one song share the file name up to a `__` (e.g. SONG__ballet_seed0.npz)
    or, without one, the name without a trailing `_seedN`."""
    stem = os.path.splitext(os.path.basename(path))[0]
    return stem.split("__", 1)[0] if "__" in stem else SEED_SUFFIX.sub("", stem)


def load_dance(path):
    arrays = npz_arrays(path, REQUIRED, "dance", "write dances with `python -m core generate`")
    poses = arrays["poses"].astype(np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (25, 2) or len(arrays["styles"]) != len(poses):
        raise DanceError(f"{path}: poses must be (frames, 25, 2) with a style per frame, got {poses.shape}")
    return {
        "path": os.path.abspath(path), "music": music_key(path), "poses": poses, "fps": float(arrays["fps"]),
        "styles": arrays["styles"].astype(np.int64), "style_names": [str(s) for s in arrays["style_names"]],
        "seed": int(arrays["seed"]), "duration": float(arrays["duration"]),
    }


def load_dance_folder(folder):
    if not os.path.isdir(folder):
        raise DanceError(f"--generated {folder} is not a folder of .npz dances")
    files = sorted(f for f in os.listdir(folder) if f.endswith(".npz"))
    if not files:
        raise DanceError(f"{folder} holds no .npz dances: write some with `python -m core generate SONG --out DIR/SONG_seed0.npz`")
    return [load_dance(os.path.join(folder, f)) for f in files]


def dance_windows(dances, fps, style_names, length=64, stride=32):
    """Windows of every dance at `fps`, each with the majority style (as an id into the
    real data's `style_names`), its dance index and window index. Windows of styles the
    real data lacks are dropped and counted."""
    out = {"windows": [], "styles": [], "dance": [], "index": []}
    dropped = 0
    for d_idx, dance in enumerate(dances):
        poses = resample(dance["poses"], dance["fps"], fps)
        nearest = np.clip(np.round(np.arange(len(poses)) * dance["fps"] / fps).astype(np.int64),
                          0, len(dance["styles"]) - 1)
        frame_styles = dance["styles"][nearest]
        w = cut_windows(poses, length, stride)
        for k in range(len(w)):
            sid = np.bincount(frame_styles[k * stride:k * stride + length]).argmax()
            name = dance["style_names"][sid]
            if name not in style_names:
                dropped += 1
                continue
            out["windows"].append(w[k])
            out["styles"].append(style_names.index(name))
            out["dance"].append(d_idx)
            out["index"].append(k)
    if not out["windows"]:
        raise DanceError(f"no 64-frame window of the generated dances has a style of the real data "
                         f"({', '.join(style_names)}); generate longer dances or in those styles")
    result = {key: np.asarray(v) for key, v in out.items()}
    result["dropped"] = dropped
    return result
