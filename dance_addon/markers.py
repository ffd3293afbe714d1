"""Style markers: the song's style timeline as timeline markers an artist can see and edit.

Detect Styles (and Generate with Auto style when the song has no style marker yet)
classifies the music and writes one marker per segment, named after its style, at the
segment's first frame, and records every marker it writes in `scene.dance.segments`
(frame, style, start, end, confidence). TimelineMarker has no custom properties, so that
record is how a marker is recognised as the add-on's own: a marker is its own while its
name and frame are exactly as recorded. A marker the artist renames ('ballet' -> 'pop') or
moves no longer matches, and is the artist's from then on: Detect Styles replaces only its
own markers, never writes one on a frame where the artist's style marker already is, and
Generate reads every style marker (the artist's and its own, by name, case-insensitively)
but never changes one."""

import os

import numpy as np

from ..core.music.style_timeline import classify_samples, default_weights_path, load_runtime

_classifier_cache = {}


def classifier(path):
    """The music style classifier at `path` (absolute; empty: the shipped weights),
    loaded once per file version."""
    path = path or default_weights_path()
    key = (path, os.path.getmtime(path) if os.path.isfile(path) else None)
    if key not in _classifier_cache:
        runtime = load_runtime(path)  # a missing file: one clear error naming it
        _classifier_cache.clear()
        _classifier_cache[key] = runtime
    return _classifier_cache[key]


def detect(samples, rate, classifier_path=""):
    """(segments, the classifier's style names) for mono samples."""
    runtime = classifier(classifier_path)
    segments, _ = classify_samples(samples, rate, runtime)
    return segments, tuple(runtime.style_names)


def segment_frame(seconds, frame_start, fps):
    return int(round(frame_start + seconds * fps))


def _key(name, frame):
    return name.strip(), int(frame)


def is_own(marker, records):
    return _key(marker.name, marker.frame) in {_key(r.style, r.frame) for r in records}


def own_markers(scene):
    records = scene.dance.segments
    return [m for m in scene.timeline_markers if is_own(m, records)]


def style_markers(scene, frame_start, fps, style_names):
    """[(seconds from the song's start, style name)] of every marker named after one of
    `style_names` (case and surrounding spaces ignored)."""
    by_lower = {s.lower(): s for s in style_names}
    return [((m.frame - frame_start) / fps, by_lower[m.name.strip().lower()])
            for m in scene.timeline_markers if m.name.strip().lower() in by_lower]


def write_markers(scene, segments, frame_start, fps, style_names):
    """Replace the add-on's own style markers with one per segment; returns the number of
    markers written. The artist's markers stay as they are."""
    records = scene.dance.segments
    for marker in own_markers(scene):
        scene.timeline_markers.remove(marker)
    by_lower = {s.lower() for s in style_names}
    artist_frames = {m.frame for m in scene.timeline_markers if m.name.strip().lower() in by_lower}
    records.clear()
    written = 0
    for seg in segments:
        frame = segment_frame(seg.start, frame_start, fps)
        record = records.add()
        record.frame, record.style = frame, seg.style
        record.start, record.end, record.confidence = float(seg.start), float(seg.end), float(seg.confidence)
        if frame in artist_frames:  # the artist already decided this frame's style
            continue
        scene.timeline_markers.new(seg.style, frame=frame)
        written += 1
    return written


def segment_rows(scene):
    """What the panel lists: (time 'm:ss.s', style, confidence 0..1, marker state) per
    recorded segment, the state being '' (the marker is as detected) or 'edited'."""
    now = {_key(m.name, m.frame) for m in scene.timeline_markers}
    rows = []
    for r in scene.dance.segments:
        minutes, seconds = divmod(max(0.0, r.start), 60.0)
        state = "" if _key(r.style, r.frame) in now else "edited"
        rows.append((f"{int(minutes)}:{seconds:04.1f}", r.style, float(np.clip(r.confidence, 0, 1)), state))
    return rows
