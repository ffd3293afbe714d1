"""`python -m core generate AUDIO --out OUT.npz [--weights W] [--seed N] [--style auto|NAME] [--fps F]
[--beat-sync on|off]`"""

import os

from ..atomic import write_atomically
from ..errors import DanceError
from ..motion.generate import DEFAULT_FPS, MAX_FPS, MAX_SEED, MIN_FPS, check_fps, check_seed, generate_dance
from ..motion.runtime import GeneratorRuntime
from ..music.beats import track as track_beats
from ..music.decode import decode_audio
from ..music.style_timeline import style_segments
from ..paths import DEFAULT_GENERATOR

ANALYSIS_RATE = 16000


def add_parser(sub):
    p = sub.add_parser("generate", help="generate a dance (2D poses) for a music file")
    p.add_argument("audio", help="music file: wav, flac, ogg or mp3")
    p.add_argument("--out", required=True, help="output .npz (poses, fps, styles, style_names, seed, duration, beats)")
    p.add_argument("--weights", default=None, help=f"generator weights .npz (default {DEFAULT_GENERATOR})")
    p.add_argument("--seed", type=int, default=0,
                   help=f"random seed, a whole number from 0 to {MAX_SEED} (others are refused): same seed, same dance")
    p.add_argument("--style", default="auto", help="'auto' (classify the music) or a style name of the model")
    p.add_argument("--fps", type=float, default=DEFAULT_FPS,
                   help=f"frames per second of the output, {MIN_FPS:g} to {MAX_FPS:g}")
    p.add_argument("--beat-sync", choices=("on", "off"), default="on",
                   help="time-warp the dance so its accents land on the music's beats (default on)")
    p.set_defaults(run=run)


def load_generator(path=None):
    path = path or DEFAULT_GENERATOR
    if not os.path.isfile(path) and path == DEFAULT_GENERATOR:
        raise DanceError(
            f"no generator weights at {path}: pass --weights W, or train and export them "
            "(python -m core train gan ..., python -m core export ...)"
        )
    return GeneratorRuntime.load(path)


def _check_output(path):
    directory = os.path.dirname(os.path.abspath(path)) or "."
    if not os.path.isdir(directory):
        raise DanceError(f"output folder does not exist: {directory}")
    if not path.endswith(".npz"):
        raise DanceError(f"output file must end in .npz: {path}")


def run(args):
    check_seed(args.seed)
    check_fps(args.fps)
    _check_output(args.out)
    runtime = load_generator(args.weights)
    samples, rate = decode_audio(args.audio, ANALYSIS_RATE)
    segments, _ = style_segments(args.style, samples, rate, runtime)
    beats = track_beats(samples, rate)
    dance = generate_dance(runtime, len(samples) / float(rate), args.seed, segments, fps=args.fps,
                           beats=beats, beat_sync=args.beat_sync == "on")
    write_atomically(args.out, dance.save)
    names = ", ".join(f"{s.style} {s.start:.1f}-{s.end:.1f}s" for s in segments)
    print(f"wrote {args.out}: {len(dance.poses)} frames at {dance.fps:g} fps, seed {dance.seed}, styles: {names}")
    print(sync_summary(beats, dance.sync))
    return 0


def sync_summary(beats, report):
    """One line on the music's beats and what the beat sync did (None: it was off)."""
    music = (f"{len(beats.beat_times)} music beats, {beats.tempo_bpm:.0f} BPM, {beats.meter}/4"
             if len(beats.beat_times) else "no music beats")
    if report is None:
        return f"beat sync off ({music})"
    if not report.applied:
        return f"warning: beat sync: {'; '.join(report.warnings)} ({music})"
    every = {1: "every beat", 2: "every second beat"}
    levels = ", ".join(sorted({every[v] for v in report.levels if v in every}))
    return (f"beat sync: {report.assigned} of {report.motion_beats} motion beats moved onto the beat ({levels}; "
            f"{music}), playback rate {report.rate_range[0]:.2f}-{report.rate_range[1]:.2f}x")
