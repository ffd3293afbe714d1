"""Foot skating (metrics.md, "Foot skating").

2D: a foot is in contact when its heel and big toe are both within `height` torso
lengths of the ground line, a running low percentile of foot height (y up); it skates
when it moves horizontally more than `speed` torso lengths per frame at 30 fps while in
contact in two consecutive frames. 3D (Z up, metres): the ground is z = 0 and the
thresholds are in torso lengths of the clip. Also EDGE's physical foot contact score."""

import numpy as np

from ..skeleton import JOINT_INDEX, MID_HIP
from ._checks import positive, sequence
from .normalise import torso_length

FOOT_POINTS = {  # (heel, big toe)
    "left": (JOINT_INDEX["LHeel"], JOINT_INDEX["LBigToe"]),
    "right": (JOINT_INDEX["RHeel"], JOINT_INDEX["RBigToe"]),
}
CONTACT_HEIGHT = 0.05  # torso lengths
SKATE_SPEED = 0.02  # torso lengths per frame at 30 fps
REFERENCE_FPS = 30.0


def running_percentile(values, window, q):
    """Percentile q of `values` over a centred window of `window` samples."""
    values = np.asarray(values, dtype=np.float64)
    half = max(int(window) // 2, 0)
    out = np.empty_like(values)
    for i in range(len(values)):
        out[i] = np.percentile(values[max(0, i - half):i + half + 1], q)
    return out


def _skating(heights, horizontal, ground, fps, height, speed, down=np.all):
    """(down frame pairs, skating ones, distance moved over the down pairs) of one foot.
    heights: (T, 2 points) per foot; horizontal: (T, 2 points, H) positions. `down`:
    np.all (heel and toe both on the floor) or np.any (either)."""
    contact = down(heights - ground[:, None] <= height, axis=1)
    step = np.linalg.norm(np.diff(horizontal.mean(axis=1), axis=0), axis=-1)  # per frame
    limit = speed * REFERENCE_FPS / fps
    both = contact[1:] & contact[:-1]
    skating = both & (step > limit)
    return int(both.sum()), int(skating.sum()), float(step[both].sum())


def _summary(counts):
    contact = sum(c for c, _, _ in counts.values())
    skate = sum(s for _, s, _ in counts.values())
    return {
        "ratio": skate / contact if contact else 0.0,
        "contact_frames": contact,
        "skating_frames": skate,
        "travel": sum(d for _, _, d in counts.values()),  # torso lengths the down feet moved, both summed
        "per_foot": {foot: {"contact_frames": c, "skating_frames": s} for foot, (c, s, _) in counts.items()},
    }


def foot_skating_2d(poses, fps, height=CONTACT_HEIGHT, speed=SKATE_SPEED, window_seconds=2.0, percentile=5.0):
    """Skating ratio of a (T, 25, 2) body-unit sequence: skating frames / contact
    frames, both feet pooled."""
    arr = sequence(poses, 2, min_frames=2)
    fps = positive(fps, "fps")
    scale = torso_length(arr)
    arr = arr / scale
    feet = np.concatenate([arr[:, list(p), 1] for p in FOOT_POINTS.values()], axis=1)
    ground = running_percentile(feet.min(axis=1), max(3, int(round(window_seconds * fps))), percentile)
    counts = {
        foot: _skating(arr[:, list(p), 1], arr[:, list(p), :1], ground, fps, height, speed)
        for foot, p in FOOT_POINTS.items()
    }
    return _summary(counts)


def foot_skating_3d(joints, fps, height=CONTACT_HEIGHT, speed=SKATE_SPEED, ground=0.0, percentile=5.0, down=np.all):
    """Same for a lifted (T, 25, 3) sequence, Z up, metres, ground plane z = `ground`;
    ground="auto" takes a low percentile of the foot heights (motion capture, whose
    markers put the soles a little above or below z = 0)."""
    arr = sequence(joints, 3, name="3D joints", min_frames=2)
    fps = positive(fps, "fps")
    scale = torso_length(arr)
    arr = arr / scale
    if ground == "auto":
        feet = np.concatenate([arr[:, list(p), 2] for p in FOOT_POINTS.values()], axis=1)
        floor = np.full(len(arr), np.percentile(feet.min(axis=1), percentile))
    else:
        floor = np.full(len(arr), float(ground) / scale)
    counts = {
        foot: _skating(arr[:, list(p), 2], arr[:, list(p), :2], floor, fps, height, speed, down)
        for foot, p in FOOT_POINTS.items()
    }
    return _summary(counts)


def foot_sliding_3d(joints, fps, height=CONTACT_HEIGHT, speed=SKATE_SPEED, ground=0.0):
    """foot_skating_3d with a foot down when its heel or its toe is on the floor. The
    skating test (both down) never sees a foot that slides on its toes or its heel: a tune
    that pointed ballet's feet cut its both-down frames from 8,125 to 2,380 and its lifted
    feet slid more on the floor, which this counts (model card)."""
    return foot_skating_3d(joints, fps, height=height, speed=speed, ground=ground, down=np.any)


def physical_foot_contact(joints, fps):
    """EDGE's PFC on a (T, 25, 3) Z-up sequence: mean over time of the normalised root
    acceleration times the minimum horizontal speed of each foot (ankle and big toe),
    the two feet multiplied. Speeds are metres per frame at 30 fps, so values are
    comparable across frame rates. Lower is more physical."""
    arr = sequence(joints, 3, name="3D joints", min_frames=4)
    fps = positive(fps, "fps")
    per_frame = REFERENCE_FPS / fps
    root_v = np.diff(arr[:, MID_HIP], axis=0) / per_frame
    root_a = np.diff(root_v, axis=0) / per_frame
    root_a[:, 2] = np.maximum(root_a[:, 2], 0.0)  # falling under gravity is not a contact problem
    root_a = np.linalg.norm(root_a, axis=-1)
    peak = root_a.max()
    if peak <= 0:
        return 0.0
    root_a = root_a / peak
    feet = {"left": (JOINT_INDEX["LAnkle"], JOINT_INDEX["LBigToe"]),
            "right": (JOINT_INDEX["RAnkle"], JOINT_INDEX["RBigToe"])}
    mins = []
    for idx in feet.values():
        v = np.linalg.norm(np.diff(arr[1:, list(idx), :2], axis=0), axis=-1) / per_frame
        mins.append(v.min(axis=1))
    return float(np.mean(mins[0] * mins[1] * root_a))
