"""Style timeline of a song: classify consecutive windows (one generator block, ~4.27 s,
each) and smooth the decisions into segments that do not flicker.

Smoothing: a window only switches the style when the new style beats the current one
by a margin (hysteresis on confidence), then segments shorter than a minimum length are
merged into the neighbour that explains them best. Silent windows carry no evidence and
follow their neighbours; a song with no audible music gets the fallback style with
confidence 0 and a warning, never a guessed style. numpy only (Blender runs this)."""

import os

import numpy as np

from ..errors import DanceError
from . import classifier_runtime as cr
from .timeline import Segment, single_style, style_id

SILENCE_DB = -55.0  # window RMS below this (dBFS) counts as silence
HYSTERESIS = 0.15
MIN_SEGMENT_WINDOWS = 2


def default_weights_path():
    from ..paths import DEFAULT_CLASSIFIER

    return DEFAULT_CLASSIFIER


def smooth_decisions(probs, silent=None, hysteresis=HYSTERESIS, min_windows=MIN_SEGMENT_WINDOWS):
    """Per-window style ids from (n, k) probabilities: hysteresis then minimum segment
    length. Silent windows keep the style around them."""
    probs = np.asarray(probs, dtype=np.float64)
    n, k = probs.shape
    silent = np.zeros(n, bool) if silent is None else np.asarray(silent, bool)
    loud = np.flatnonzero(~silent)
    if len(loud) == 0:
        return np.zeros(n, dtype=np.int64)
    current = int(probs[loud[0]].argmax())
    ids = np.empty(n, dtype=np.int64)
    for i in range(n):
        if not silent[i]:
            best = int(probs[i].argmax())
            if best != current and probs[i, best] - probs[i, current] > hysteresis:
                current = best
        ids[i] = current
    # merge short runs, shortest first, into the neighbour whose style they support more
    while True:
        runs = _runs(ids)
        if len(runs) <= 1:
            break
        lengths = [e - s for s, e, _ in runs]
        j = int(np.argmin(lengths))
        if lengths[j] >= min_windows:
            break
        s, e, _ = runs[j]
        options = [runs[m][2] for m in (j - 1, j + 1) if 0 <= m < len(runs)]
        support = [probs[s:e, c].sum() for c in options]
        ids[s:e] = options[int(np.argmax(support))]
    return ids


def _runs(ids):
    out, start = [], 0
    for i in range(1, len(ids) + 1):
        if i == len(ids) or ids[i] != ids[start]:
            out.append((start, i, int(ids[start])))
            start = i
    return out


def segments_from_ids(ids, probs, spans, style_names, silent=None):
    """Contiguous segments covering spans[0][0]..spans[-1][1]; confidence is the mean
    probability of the segment's style over its audible windows (0 if none)."""
    silent = np.zeros(len(ids), bool) if silent is None else np.asarray(silent, bool)
    segments = []
    for s, e, style in _runs(ids):
        audible = [i for i in range(s, e) if not silent[i]]
        conf = float(np.mean([probs[i, style] for i in audible])) if audible else 0.0
        segments.append(Segment(spans[s][0], spans[e - 1][1], style_names[style], round(conf, 4)))
    return segments


def classify_samples(samples, rate, runtime, hysteresis=HYSTERESIS, min_windows=MIN_SEGMENT_WINDOWS):
    """(segments, info) for mono samples with a loaded ClassifierRuntime."""
    samples = np.asarray(samples, dtype=np.float32)
    if samples.ndim != 1:
        raise DanceError("the style classifier needs mono audio (one channel)")
    if len(samples) == 0:
        raise DanceError("the audio is empty: nothing to classify")
    analysis = cr.SongAnalysis(samples, rate)
    duration = analysis.duration
    spans = cr.window_spans(duration)
    loudness = cr.window_rms_db(analysis.samples, spans)
    silent = loudness < SILENCE_DB
    starts = [s for s, _ in spans]
    probs = runtime.window_probabilities(analysis, starts)
    probs[silent] = 1.0 / probs.shape[1]
    from .tempo import beat_info_from_envelope

    beats = beat_info_from_envelope(analysis.env, analysis.env_fps)
    info = {"duration": duration, "window_seconds": cr.WINDOW_SECONDS, "windows": len(spans),
            "window_probabilities": probs.round(4).tolist(), "silent_windows": int(silent.sum()),
            "tempo": round(beats.tempo_bpm, 1), "meter": beats.meter,
            "beat_times": beats.beat_times.round(3).tolist(), "warnings": [],
            "front_end": runtime.front_end, "weights": runtime.path}
    names = runtime.style_names
    if silent.all():
        fallback = runtime.meta.get("fallback_style", names[0])
        if fallback not in names:
            fallback = names[0]
        info["warnings"].append(
            f"no audible music (every window is below {SILENCE_DB:.0f} dBFS): using the fallback style "
            f"'{fallback}' with confidence 0; pick a style yourself for silent audio")
        info["tempo"] = None
        info["beat_times"] = []
        return [Segment(0.0, duration, fallback, 0.0)], info
    if silent.any():
        info["warnings"].append(f"{int(silent.sum())} of {len(spans)} windows are silent: they follow their neighbours")
    ids = smooth_decisions(probs, silent, hysteresis, min_windows)
    return segments_from_ids(ids, probs, spans, names, silent), info


def load_runtime(weights_path=None):
    path = weights_path or default_weights_path()
    if not os.path.isfile(path):
        raise DanceError(
            f"style classifier weights not found: {path}. Reinstall the add-on (it ships "
            "assets/weights/classifier.npz), pass --weights W, or train them: "
            "python scripts/build_music_set.py && python -m core train classifier")
    return cr.ClassifierRuntime.load(path)


def timeline_for_audio(samples, rate, weights_path=None):
    """Style segments for `--style auto`: (list of core.music.timeline.Segment, info dict with
    tempo, meter, beat times, window probabilities and warnings)."""
    return classify_samples(samples, rate, load_runtime(weights_path))


def style_segments(style, samples, rate, runtime, classifier_weights=None):
    """The style timeline for a song: forced (`style` a name of the generator `runtime`'s
    styles), or from the audio classifier (`style` 'auto'). Returns (segments, info or None)."""
    duration = len(samples) / float(rate)
    if style != "auto":
        style_id(runtime.style_names, style)  # unknown style -> clear error
        return single_style(duration, style), None
    segments, info = timeline_for_audio(samples, rate, classifier_weights)
    for seg in segments:
        style_id(runtime.style_names, seg.style)
    return segments, info
