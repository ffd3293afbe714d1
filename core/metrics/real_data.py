"""Real reference data for the evaluation: 64-frame windows of 2D BODY_25 poses in body
units (what the generator speaks), the same windows in 3D (Z up, metres) where the
source is motion capture, style ids and clip groups (for splits that keep a clip's
overlapping windows together).

Sources: a windows .npz (keys windows, styles, style_names, fps; optional groups,
joints3d), or a folder of CMU ASF/AMC dance trials, glitch-repaired as for training
(core.data.repair) and each window seen from the dancer's front: an orthographic camera
at the window's mean facing (salsa's couple faces along the capture room's X axis, so a
camera fixed in the room sees it side-on, where the forward-back basic step is a slide
across the picture). Parsed folders are cached under runs/."""

import hashlib
import os

import numpy as np

from ..atomic import write_atomically
from ..errors import DanceError
from ..paths import ROOT
from ._checks import npz_arrays

WINDOW = 64
CACHE_DIR = os.path.join(ROOT, "runs", "metrics_cache")


def load_windows_npz(path):
    arrays = npz_arrays(path, ("windows", "styles", "style_names", "fps"), "file",
                        "a real-windows file needs windows (M, 64, 25, 2), styles (M,), style_names and fps")
    w = arrays["windows"]
    if w.ndim != 4 or w.shape[2:] != (25, 2) or len(arrays["styles"]) != len(w):
        raise DanceError(f"{path}: windows must be (M, frames, 25, 2) with one style id each, got {w.shape}")
    return {
        "windows": w.astype(np.float64), "styles": arrays["styles"].astype(np.int64),
        "style_names": [str(s) for s in arrays["style_names"]], "fps": float(arrays["fps"]),
        "groups": arrays.get("groups"), "joints3d": arrays.get("joints3d"), "source": os.path.abspath(path),
    }


# bump when the windows change meaning (2: glitch repair, frontal camera per window)
CACHE_VERSION = 2


def _cache_path(folder, fps, stride):
    names = sorted(n for n in os.listdir(folder) if n.lower().endswith((".amc", ".asf")))
    stamp = "|".join(f"{n}:{os.path.getsize(os.path.join(folder, n))}" for n in names)
    key = f"{CACHE_VERSION}|{os.path.abspath(folder)}|{fps}|{stride}|{stamp}"
    digest = hashlib.sha1(key.encode()).hexdigest()[:12]
    return os.path.join(CACHE_DIR, f"real_cmu_{digest}.npz")


def cut_3d(joints, length=WINDOW, stride=32):
    """(T, 25, 3) joints -> (M, length, 25, 3) windows every `stride` frames."""
    starts = range(0, len(joints) - length + 1, stride)
    if not len(starts):
        return np.zeros((0, length) + np.shape(joints)[1:])
    return np.stack([joints[s:s + length] for s in starts])


def frontal_windows(windows3d):
    """(M, T, 25, 3) Z-up windows of one trial -> (M, T, 25, 2), each seen by an orthographic
    camera in front of the dancer (the window's mean facing, core.data.body25.front_view),
    x to the viewer's right, y up; origin the window's first mid-hip, unit the trial's
    median 2D torso length."""
    from ..data.body25 import front_view
    from ..skeleton import MID_HIP

    windows3d = np.asarray(windows3d, dtype=np.float64)
    if not len(windows3d):
        return np.zeros(windows3d.shape[:-1] + (2,))
    flat = np.stack([front_view(w) for w in windows3d])
    torso = np.median(np.linalg.norm(flat[:, :, 1] - flat[:, :, MID_HIP], axis=-1))
    return (flat - flat[:, :1, MID_HIP:MID_HIP + 1]) / max(float(torso), 1e-9)


def load_mocap_folder(folder, fps, stride=32, progress=print):
    from ..data import asf_amc, body25, cmu
    from ..data.repair import repair_glitches
    from ..data.resample import resample

    if not os.path.isdir(folder):
        raise DanceError(f"no motion-capture folder at {folder}: give the CMU folder (e.g. --data ../shared/data/cmu)")
    cache = _cache_path(folder, fps, stride)
    if os.path.isfile(cache):
        out = load_windows_npz(cache)
        out["source"] = os.path.abspath(folder)
        return out
    trials, _ = cmu.find_trials(folder)
    if not trials:
        raise DanceError(f"{folder} holds no known CMU dance trials (.amc with its subject's .asf)")
    style_names = sorted({t[1] for t in trials})
    parts = {"windows": [], "joints3d": [], "styles": [], "groups": []}
    for k, (trial, style, capture_fps, asf, amc) in enumerate(trials):
        progress(f"real data: {trial} ({style}) {k + 1}/{len(trials)}")
        joints, _, _ = repair_glitches(body25.to_body25(asf_amc.load_asf_amc(asf, amc, capture_fps)), capture_fps)
        joints = resample(joints, capture_fps, fps)
        w3 = cut_3d(joints, WINDOW, stride)
        w2 = frontal_windows(w3)
        parts["windows"].append(w2)
        parts["joints3d"].append(w3)
        parts["styles"].append(np.full(len(w2), style_names.index(style)))
        parts["groups"].append(np.array([cmu.split_group(trial)] * len(w2), dtype="U32"))
    out = {key: np.concatenate(v) for key, v in parts.items()}
    os.makedirs(CACHE_DIR, exist_ok=True)
    write_atomically(cache, lambda tmp: np.savez(tmp, style_names=np.array(style_names), fps=np.float64(fps), **out))
    out.update(style_names=style_names, fps=float(fps), source=os.path.abspath(folder))
    return out


def load_real(path, fps, stride=32, progress=print):
    if os.path.isdir(path):
        return load_mocap_folder(path, fps, stride, progress)
    if os.path.isfile(path) and path.endswith(".npz"):
        real = load_windows_npz(path)
        if abs(real["fps"] - fps) > 1e-6:
            raise DanceError(f"{path} holds windows at {real['fps']:g} fps but the evaluation runs at {fps:g} fps: "
                             f"pass --fps {real['fps']:g}")
        return real
    raise DanceError(f"--real {path}: give a folder of CMU .asf/.amc dance trials or a windows .npz file")


def gan_validation_groups(data_dir, seed=0, fps=24.0, split_rule="matched", cache_dir=CACHE_DIR):
    """The clip groups (core.data.cmu.split_group) that the GAN trainer holds out for
    validation from `data_dir` with split rule `split_rule` (a generator's
    `training_split`) and its other default settings: whole trials. The evaluation
    compares with these by default, so no number is measured on dances the model was
    trained on."""
    from ..data import cmu
    from ..data.dataset import build_motion_windows
    from ..train.gan import FRONT_YAWS

    held_out = build_motion_windows(data_dir, split="val", fps=fps, seed=seed, stride=16, yaws=FRONT_YAWS,
                                    split_rule=split_rule, cache_dir=cache_dir)
    return {cmu.split_group(clip) for clip in held_out.clips()}


def training_split(meta):
    """The split rule (core.data.dataset.SPLIT_RULES) a generator's training run held its
    validation trials out by, from its metadata: files exported before the rule was
    recorded were all trained with the random split."""
    return (meta.get("training") or {}).get("split", "random")


def select_groups(real, groups, keep=True):
    """The real windows whose group is (keep=True) or is not (keep=False) in `groups`."""
    if real.get("groups") is None:
        raise DanceError("the real data has no clip groups, so it cannot be split into held-out and training trials: "
                         "give a CMU folder, or pass --reference all")
    mask = np.isin(np.asarray(real["groups"]).astype(str), sorted(groups)) == keep
    out = dict(real)
    for key in ("windows", "styles", "groups", "joints3d"):
        if real.get(key) is not None:
            out[key] = np.asarray(real[key])[mask]
    return out
