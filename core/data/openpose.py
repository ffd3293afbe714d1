"""2D BODY_25 poses from OpenPose output: a folder of per-frame keypoint JSON files (a
user's own video, or the original dataset's `<clip>/openpose/json/`), or the original
dataset's per-frame `<clip>/data/<frame>.npy` (25 x 2).

Returned keypoints are (T, 25, 3): x, y, confidence, with y flipped to point UP
(y = -pixel row), matching the rest of core.data. Missing joints have confidence 0
(core.data.gapfill fills them). The original dataset is 15 fps."""

import json
import os
import re

import numpy as np

from ..errors import DanceError
from ..skeleton import NUM_JOINTS

ORIGINAL_FPS = 15.0
_NUMBER = re.compile(r"(\d+)")


def _natural_key(name):
    return [int(part) if part.isdigit() else part for part in _NUMBER.split(name)]


def _person_keypoints(person, path):
    flat = person.get("pose_keypoints_2d")
    if flat is None:
        flat = person.get("pose_keypoints")
    if flat is None:
        raise DanceError(f"{path}: a person has no 'pose_keypoints_2d' list; is this OpenPose JSON output?")
    arr = np.asarray(flat, dtype=np.float64)
    if arr.size != NUM_JOINTS * 3:
        raise DanceError(f"{path}: a person has {arr.size} keypoint numbers, BODY_25 needs {NUM_JOINTS * 3} "
                         "(run OpenPose with --model_pose BODY_25)")
    return arr.reshape(NUM_JOINTS, 3)


def read_openpose_json(path):
    """All people in one OpenPose JSON frame: list of (25, 3) arrays in pixels (y down)."""
    try:
        with open(path, "r", encoding="utf-8") as handle:
            data = json.load(handle)
    except OSError as exc:
        raise DanceError(f"cannot read OpenPose file {path}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise DanceError(f"{path} is not valid JSON ({exc}); re-run OpenPose with --write_json") from None
    if not isinstance(data, dict) or "people" not in data:
        raise DanceError(f"{path} has no 'people' list; is this OpenPose JSON output?")
    return [_person_keypoints(p, path) for p in data["people"]]


def _pick(people, previous):
    """The dancer: the most confident, largest person in the first frame, then the
    person whose visible joints lie closest to the previous frame's choice."""
    def size(p):
        ok = p[:, 2] > 0
        if ok.sum() < 2:
            return 0.0
        return float(np.ptp(p[ok, :2], axis=0).prod()) * float(p[ok, 2].mean())

    if previous is None or not (previous[:, 2] > 0).any():
        return max(people, key=size)

    def distance(p):
        both = (p[:, 2] > 0) & (previous[:, 2] > 0)
        if not both.any():
            return np.inf
        return float(np.linalg.norm(p[both, :2] - previous[both, :2], axis=1).mean())

    return min(people, key=distance)


def load_openpose_folder(folder):
    """(T, 25, 3) keypoints (x, y up, confidence) from the *.json files in `folder`,
    in natural frame order; a frame without people is all-missing."""
    folder = os.fspath(folder)
    if not os.path.isdir(folder):
        raise DanceError(f"OpenPose folder not found: {folder}")
    names = sorted((n for n in os.listdir(folder) if n.lower().endswith(".json")), key=_natural_key)
    if not names:
        raise DanceError(f"{folder} holds no OpenPose .json files (run OpenPose with --write_json {folder})")
    frames, previous = [], None
    for name in names:
        people = read_openpose_json(os.path.join(folder, name))
        if people:
            chosen = _pick(people, previous).copy()
            previous = chosen
        else:
            chosen = np.zeros((NUM_JOINTS, 3))
        frames.append(chosen)
    keypoints = np.stack(frames)
    keypoints[..., 1] *= -1.0
    keypoints[keypoints[..., 2] <= 0] = 0.0
    if not (keypoints[..., 2] > 0).any():
        raise DanceError(f"{folder}: OpenPose found no person in any of its {len(names)} frames")
    return keypoints


def load_npy_folder(folder):
    """(T, 25, 3) keypoints from the original dataset's per-frame (25, 2) .npy files
    (pixels, y down); a joint at exactly (0, 0) is OpenPose's 'not detected'."""
    folder = os.fspath(folder)
    names = sorted((n for n in os.listdir(folder) if n.lower().endswith(".npy")), key=_natural_key)
    if not names:
        raise DanceError(f"{folder} holds no .npy pose files")
    frames = []
    for name in names:
        path = os.path.join(folder, name)
        try:
            arr = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise DanceError(f"{path} is not a readable .npy array ({exc})") from None
        arr = np.asarray(arr, dtype=np.float64).reshape(-1, arr.shape[-1]) if arr.ndim > 2 else np.asarray(arr, float)
        if arr.shape != (NUM_JOINTS, 2) and arr.shape != (NUM_JOINTS, 3):
            raise DanceError(f"{path}: expected a (25, 2) BODY_25 pose, got shape {arr.shape}")
        frames.append(arr[:, :2])
    xy = np.stack(frames)
    conf = (np.abs(xy).sum(axis=-1) > 0).astype(np.float64)
    keypoints = np.concatenate([xy * np.array([1.0, -1.0]), conf[..., None]], axis=-1)
    keypoints[conf == 0] = 0.0
    return keypoints


def clip_source(clip_dir):
    """('json', folder) or ('npy', folder) for an original-dataset clip, else None."""
    json_dir = os.path.join(clip_dir, "openpose", "json")
    npy_dir = os.path.join(clip_dir, "data")
    if os.path.isdir(json_dir) and any(n.lower().endswith(".json") for n in os.listdir(json_dir)):
        return "json", json_dir
    if os.path.isdir(npy_dir) and any(n.lower().endswith(".npy") for n in os.listdir(npy_dir)):
        return "npy", npy_dir
    return None


def find_original_clips(root):
    """[(style, clip_name, kind, folder)] for `<root>/<style>/<clip>/openpose/json` or
    `<root>/<style>/<clip>/data` (JSON preferred when both exist)."""
    root = os.fspath(root)
    clips = []
    for style in sorted(os.listdir(root)):
        style_dir = os.path.join(root, style)
        if not os.path.isdir(style_dir):
            continue
        for clip in sorted(os.listdir(style_dir), key=_natural_key):
            clip_dir = os.path.join(style_dir, clip)
            if os.path.isdir(clip_dir):
                found = clip_source(clip_dir)
                if found:
                    clips.append((style, clip, found[0], found[1]))
    return clips


def load_clip(kind, folder):
    return load_openpose_folder(folder) if kind == "json" else load_npy_folder(folder)
