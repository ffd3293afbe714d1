"""Render the style classifier's training music set (see core/music/musicset.py).

    python scripts/build_music_set.py --out runs/music --per-class 100 --heldout-per-class 20

Re-running resumes: finished clips are skipped."""

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.errors import DanceError  # noqa: E402
from core.music import musicset  # noqa: E402


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="runs/music", help="output folder (default runs/music)")
    parser.add_argument("--per-class", type=int, default=100, help="training clips per style")
    parser.add_argument("--heldout-per-class", type=int, default=20,
                        help="clips per style in each held-out split (held-out pieces/grooves, held-out soundfont)")
    parser.add_argument("--seconds", type=float, default=20.0, help="clip length in seconds")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=60.0, help="time limit per MIDI render, seconds")
    args = parser.parse_args(argv)
    t0 = time.time()
    try:
        done, skipped, failed = musicset.build(args.out, args.per_class, args.heldout_per_class, args.seed,
                                               args.seconds, args.timeout,
                                               log=lambda m: print(f"{time.time() - t0:7.1f}s {m}", flush=True))
    except DanceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"rendered {done}, already there {skipped}, failed {failed} in {time.time() - t0:.0f} s -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
