"""`python -m core generate AUDIO --out OUT.npz [--weights W] [--seed N] [--style auto|NAME] [--fps F]`"""

import os

from .atomic import write_atomically
from .audio import decode_audio
from .errors import DanceError
from .generate import DEFAULT_FPS, generate_dance
from .paths import DEFAULT_GENERATOR
from .runtime import GeneratorRuntime
from .timeline import single_style, style_id

ANALYSIS_RATE = 16000


def add_parser(sub):
    p = sub.add_parser("generate", help="generate a dance (2D poses) for a music file")
    p.add_argument("audio", help="music file: wav, flac, ogg or mp3")
    p.add_argument("--out", required=True, help="output .npz (poses, fps, styles, style_names, seed, duration)")
    p.add_argument("--weights", default=None, help=f"generator weights .npz (default {DEFAULT_GENERATOR})")
    p.add_argument("--seed", type=int, default=0, help="random seed: same seed, same dance")
    p.add_argument("--style", default="auto", help="'auto' (classify the music) or a style name of the model")
    p.add_argument("--fps", type=float, default=DEFAULT_FPS, help="frames per second of the output")
    p.set_defaults(run=run)


def load_generator(path=None):
    path = path or DEFAULT_GENERATOR
    if not os.path.isfile(path) and path == DEFAULT_GENERATOR:
        raise DanceError(
            f"no generator weights at {path}: pass --weights W, or train and export them "
            "(python -m core train gan ..., python -m core export ...)"
        )
    return GeneratorRuntime.load(path)


def style_segments(style, samples, rate, runtime, classifier_weights=None):
    """The style timeline for a song: forced, or from the audio classifier."""
    duration = len(samples) / float(rate)
    if style != "auto":
        style_id(runtime.style_names, style)  # unknown style -> clear error
        return single_style(duration, style), None
    try:
        from .style_timeline import timeline_for_audio
    except ImportError:
        raise DanceError(
            "--style auto needs the audio style classifier, which this version lacks: "
            f"pass --style with one of {', '.join(runtime.style_names)}"
        ) from None
    segments, info = timeline_for_audio(samples, rate, classifier_weights)
    for seg in segments:
        style_id(runtime.style_names, seg.style)
    return segments, info


def _check_output(path):
    directory = os.path.dirname(os.path.abspath(path)) or "."
    if not os.path.isdir(directory):
        raise DanceError(f"output folder does not exist: {directory}")
    if not path.endswith(".npz"):
        raise DanceError(f"output file must end in .npz: {path}")


def run(args):
    _check_output(args.out)
    runtime = load_generator(args.weights)
    samples, rate = decode_audio(args.audio, ANALYSIS_RATE)
    segments, _ = style_segments(args.style, samples, rate, runtime)
    dance = generate_dance(runtime, len(samples) / float(rate), args.seed, segments, fps=args.fps)
    write_atomically(args.out, dance.save)
    names = ", ".join(f"{s.style} {s.start:.1f}-{s.end:.1f}s" for s in segments)
    print(f"wrote {args.out}: {len(dance.poses)} frames at {dance.fps:g} fps, seed {dance.seed}, styles: {names}")
    return 0
