"""`python -m core classify AUDIO [--json] [--weights W]`: the song's style timeline and tempo."""

import json

from ..errors import DanceError
from ..music.classifier_runtime import RATE
from ..music.decode import decode_audio
from ..music.style_timeline import SILENCE_DB, classify_samples, load_runtime


def add_parser(sub):
    p = sub.add_parser("classify", help="music style timeline of an audio file")
    p.add_argument("audio", help="wav, flac, ogg or mp3 file")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--weights", default=None, help="classifier weights (default: the shipped assets/weights/classifier.npz)")
    p.set_defaults(run=run)
    return p


def run(args):
    runtime = load_runtime(args.weights)
    samples, rate = decode_audio(args.audio, RATE)
    segments, info = classify_samples(samples, rate, runtime)
    if info["silent_windows"] == info["windows"]:
        raise DanceError(
            f"{args.audio} is silent (below {SILENCE_DB:.0f} dBFS throughout): there is no music to classify. "
            f"Generation with --style auto would use the fallback style '{segments[0].style}'; "
            "pass --style to choose one")
    if args.json:
        print(json.dumps({
            "duration": round(info["duration"], 3),
            "segments": [{"start": round(s.start, 3), "end": round(s.end, 3), "style": s.style,
                          "confidence": s.confidence} for s in segments],
            "tempo": info["tempo"], "meter": info["meter"], "warnings": info["warnings"],
        }))
        return 0
    tempo = f"{info['tempo']:.1f} BPM, {info['meter']}/4" if info["tempo"] else "no beat found"
    print(f"{args.audio}: {info['duration']:.1f} s, tempo {tempo}")
    print(f"{'start':>8} {'end':>8}  {'style':<8} confidence")
    for s in segments:
        print(f"{s.start:8.2f} {s.end:8.2f}  {s.style:<8} {s.confidence:.2f}")
    for w in info["warnings"]:
        print(f"warning: {w}")
    return 0
