"""Style timelines: contiguous segments of a song, each with one style, and their
conversion to the per-frame and per-latent-step style ids the generator takes."""

from dataclasses import asdict, dataclass

import numpy as np

from ..errors import DanceError


@dataclass
class Segment:
    start: float  # seconds
    end: float  # seconds
    style: str
    confidence: float = 1.0

    def to_dict(self):
        return asdict(self)


def single_style(duration, style):
    return [Segment(0.0, float(duration), style, 1.0)]


def style_id(style_names, style):
    try:
        return list(style_names).index(style)
    except ValueError:
        raise DanceError(
            f"unknown style '{style}': this model knows {', '.join(style_names)} (or use 'auto')"
        ) from None


def frame_styles(segments, num_frames, fps, style_names):
    """Style id of each frame (frame i sits at time i / fps); frames past the last
    segment keep its style."""
    if not segments:
        raise ValueError("empty style timeline")
    ids = np.full(num_frames, style_id(style_names, segments[-1].style), dtype=np.int64)
    times = np.arange(num_frames) / float(fps)
    for seg in segments:
        ids[(times >= seg.start) & (times < seg.end)] = style_id(style_names, seg.style)
    return ids


def step_styles(frame_ids, frames_per_step, num_steps):
    """Majority style of each latent step's frames (frames padded with the last style)."""
    frame_ids = np.asarray(frame_ids)
    total = frames_per_step * num_steps
    padded = np.empty(total, dtype=np.int64)
    n = min(total, len(frame_ids))
    padded[:n] = frame_ids[:n]
    padded[n:] = frame_ids[-1] if len(frame_ids) else 0
    blocks = padded.reshape(num_steps, frames_per_step)
    return np.array([np.bincount(b).argmax() for b in blocks], dtype=np.int64)


def markers_to_segments(base_segments, markers, duration, style_names):
    """Overlay timeline markers [(time_seconds, style)] on a timeline: from each marker
    on, its style is forced until the next marker. Markers whose name is not a style are
    ignored (artists use markers for other things)."""
    known = set(style_names)
    marks = sorted((float(t), s) for t, s in markers if s in known and 0.0 <= float(t) < duration)
    if not marks:
        return list(base_segments)
    out = [Segment(s.start, min(s.end, marks[0][0]), s.style, s.confidence)
           for s in base_segments if s.start < marks[0][0]]
    for i, (t, style) in enumerate(marks):
        end = marks[i + 1][0] if i + 1 < len(marks) else duration
        if end > t:
            out.append(Segment(t, end, style, 1.0))
    return [s for s in out if s.end > s.start]
