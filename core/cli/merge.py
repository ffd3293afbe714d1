"""`python -m core merge PARENT.npz TUNE.npz [TUNE.npz ...] --out MERGED.npz`"""

import os

from ..errors import DanceError


def add_parser(sub):
    p = sub.add_parser("merge", help="put style tunes of one generator together: the parent's weights with each "
                                     "tuned style's rows from its tune (core/train/merge.py)")
    p.add_argument("parent", help="the exported generator the tunes started from (train gan --init-from)")
    p.add_argument("tunes", nargs="+", help="exported epochs (or averages) of --tune-style runs, one per style")
    p.add_argument("--out", required=True, help="output .npz (fit its equaliser afterwards: train equaliser)")
    p.add_argument("--recalibrate", action="store_true",
                   help="then measure the merged network's batch-norm statistics afresh (changes every style a "
                        "little: check them all)")
    p.add_argument("--seed", type=int, default=0, help="seed of the recalibration noise")
    p.add_argument("--force", action="store_true", help="replace --out if it exists")
    p.set_defaults(run=run)


def run(args):
    from ..train.merge import merge_style_tunes

    if not args.out.endswith(".npz"):
        raise DanceError(f"--out must end in .npz: {args.out}")
    if os.path.exists(args.out) and not args.force:
        raise DanceError(f"{args.out} exists: choose another --out, or pass --force to replace it")
    merged = merge_style_tunes(args.parent, args.tunes, args.out, recalibrate=args.recalibrate, seed=args.seed)
    for style, tune in merged.items():
        print(f"{style}: from {tune['file']} (epoch {tune['epochs']})")
    print(f"wrote {args.out}; fit its equaliser next: python -m core train equaliser --weights {args.out} "
          f"--data DATA --out GENERATOR.npz")
    return 0
