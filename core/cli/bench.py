"""`python -m core bench [--seconds 180] [--weights W] [--classifier C]`: wall-clock
seconds of every stage of the pipeline for one song, on this machine, as a table.

The song is synthesised (a 120 BPM drum-and-chord loop, seeded) and written as FLAC so
the decode stage runs the real decoder. Without trained generator weights an untrained
generator of the same architecture is exported to a temporary file (needs torch): the
speed of a forward pass does not depend on the weights' values."""

import importlib.util
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

from ..errors import DanceError
from ..paths import ROOT


def add_parser(sub):
    p = sub.add_parser("bench", help="time every pipeline stage for a 3-minute song")
    p.add_argument("--seconds", type=float, default=180.0, help="song length")
    p.add_argument("--weights", default=None, help="generator weights (default: the shipped ones, else untrained)")
    p.add_argument("--classifier", default=None, help="style classifier weights (default: the shipped ones)")
    p.add_argument("--fps", type=float, default=24.0)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(run=run)


def synth_song(seconds, rate, seed):
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * rate)) / rate
    beat = 0.5
    phase = np.mod(t, beat)
    kick = np.sin(2 * np.pi * 60 * phase) * np.exp(-phase * 30)
    hat = rng.normal(size=len(t)) * np.exp(-np.mod(t + beat / 2, beat) * 60) * 0.2
    chord = sum(np.sin(2 * np.pi * f * t) for f in (220.0, 277.2, 329.6)) * 0.08
    return (0.5 * (kick + hat + chord)).astype(np.float32)


def _timed(rows, stage, fn, note="", repeats=1):
    """Run fn `repeats` times; the row keeps the fastest (a stage found by subtracting two
    rows needs both free of a busy machine's noise)."""
    best = None
    for _ in range(max(1, repeats)):
        start = time.perf_counter()
        out = fn()
        took = time.perf_counter() - start
        best = took if best is None else min(best, took)
    rows.append((stage, best, note))
    return out


def _blender_script(name, *script_args, timeout=900):
    """Run one of the repo's Blender benchmark scripts (bpy module) in its own process: core
    itself never imports bpy. Returns its stdout, or None where it cannot run."""
    script = os.path.join(ROOT, "scripts", name)
    if not os.path.isfile(script):
        return None
    proc = subprocess.run([sys.executable, script, *map(str, script_args)], capture_output=True, text=True,
                          timeout=timeout)
    return proc.stdout if proc.returncode == 0 else None


def blender_rows(seconds, fps, weights):
    """Keying (the add-on's own pipeline in Blender) and Workbench rendering, when bpy is installed."""
    if importlib.util.find_spec("bpy") is None:
        return [("keying / rendering", None, "skipped: bpy is not installed")]
    rows = []
    out = _blender_script("bench_addon.py", "--seconds", seconds, "--fps", int(fps), "--repeat", 1,
                          "--weights", weights)
    split = re.search(r"run 0: .*\[(.*)\]", out or "")
    if split:
        timings = dict((k, float(v)) for k, v in re.findall(r"(\w+) ([0-9.]+)", split.group(1)))
        for stage in ("retarget", "key"):
            if stage in timings:
                rows.append((f"{stage} (in Blender)", timings[stage], "scripts/bench_addon.py, bpy module"))
    else:
        rows.append(("keying", None, "scripts/bench_addon.py did not run here"))
    out = _blender_script("bench_render.py", "--engines", "WORKBENCH", "--frames", 24, "--weights", weights)
    row = re.search(r"\|\s*WORKBENCH\s*\|\s*(\d+)\s*\|\s*([0-9.]+)\s*\|\s*([0-9.]+)\s*\|", out or "")
    if row:
        rows.append(("render (Workbench 640x360)", None,
                     f"{float(row.group(3)):.2f} frames/s after a {float(row.group(2)):.1f} s first frame "
                     f"({seconds * fps / max(float(row.group(3)), 1e-9):.0f} s for the whole song)"))
    else:
        rows.append(("render", None, "scripts/bench_render.py did not run here"))
    return rows


def run(args):
    import soundfile

    from ..lift import lifting
    from ..motion.generate import generate_dance
    from ..motion.runtime import GeneratorRuntime
    from ..music.beats import track as track_beats
    from ..music.decode import backend_name, decode_audio
    from ..music.timeline import single_style
    from ..paths import DEFAULT_CLASSIFIER, DEFAULT_GENERATOR

    if not 5.0 <= args.seconds <= 3600.0:
        raise DanceError(f"--seconds must be from 5 to 3600, got {args.seconds}")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        song = os.path.join(tmp, "bench_song.flac")
        soundfile.write(song, synth_song(args.seconds, 44100, args.seed), 44100)
        samples, rate = _timed(rows, "decode", lambda: decode_audio(song, 16000),
                               f"{backend_name()}, 44.1 kHz FLAC -> 16 kHz mono")
        beats = _timed(rows, "beats", lambda: track_beats(samples, rate), "onset envelope + beat tracker")
        classifier = args.classifier or DEFAULT_CLASSIFIER
        if os.path.isfile(classifier):
            from ..music.style_timeline import timeline_for_audio

            segments, _ = _timed(rows, "classify", lambda: timeline_for_audio(samples, rate, classifier),
                                 os.path.basename(classifier))
        else:
            segments = None
            rows.append(("classify", None, f"skipped: no classifier weights at {classifier}"))
        weights = args.weights or DEFAULT_GENERATOR
        note = os.path.basename(weights)
        if not os.path.isfile(weights):
            from ..train.export import random_generator_weights

            weights = random_generator_weights(os.path.join(tmp, "untrained.npz"), seed=args.seed, fps=args.fps)
            note = "untrained weights, same architecture"
        runtime = _timed(rows, "load generator", lambda: GeneratorRuntime.load(weights), note)
        duration = len(samples) / float(rate)
        style = runtime.style_names[0]
        if segments is None or any(s.style not in runtime.style_names for s in segments):
            segments = single_style(duration, style)
        smoothing = "output filter" if runtime.filter_taps is not None else "smoothing spline"
        if runtime.equaliser_taps is not None:
            smoothing += " + equaliser"
        _timed(rows, "generate", lambda: generate_dance(runtime, duration, args.seed, segments, fps=args.fps,
                                                         foot_lock=False, beat_sync=False),
               f"GP noise + generator + {smoothing}", repeats=3)
        dance = _timed(rows, "plant feet + beat sync",
                       lambda: generate_dance(runtime, duration, args.seed, segments, fps=args.fps, beats=beats),
                       "the whole generate_dance again, minus the row above (fastest of 3 each)", repeats=3)
        rows[-1] = (rows[-1][0], max(0.0, rows[-1][1] - rows[-2][1]), rows[-1][2])
        lengths = lifting.bone_lengths(lifting.DEFAULT_REST_JOINTS)
        _timed(rows, "lift", lambda: lifting.lift(dance.poses, lengths, args.fps), "2D -> 3D, feet locked")
        rows.extend(blender_rows(args.seconds, args.fps, weights))
    frames = len(dance.poses)
    print(f"bench: {args.seconds:g} s song, {frames} frames at {args.fps:g} fps, {os.cpu_count()} CPU cores, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    print(f"| stage | seconds | x real time | notes |")
    print("|---|---|---|---|")
    total = 0.0
    for stage, secs, note in rows:
        if secs is None:
            print(f"| {stage} | - | - | {note} |")
            continue
        total += secs
        print(f"| {stage} | {secs:.3f} | {args.seconds / max(secs, 1e-9):.0f} | {note} |")
    print(f"| total | {total:.3f} | {args.seconds / max(total, 1e-9):.0f} | |")
    return 0
