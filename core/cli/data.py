"""`python -m core data --data DIR [--cache DIR] [--styles ...] [--normalisation ...]`:
build (or load from the cache) the training windows of a motion folder and print what
it holds: windows per style and split, the validation clips, glitch repairs, and the
root-motion and foot-skating statistics of the real windows (`--json FILE` saves them)."""

import json
import os
import time

from ..data.dataset import DEFAULT_YAWS, SPLIT_RULES, build_motion_windows, default_log
from ..data.normalise import METHODS


def add_parser(sub):
    parser = sub.add_parser("data", help="build the motion training windows and print their statistics")
    parser.add_argument("--data", required=True, help="CMU folder, BVH tree (<dir>/<style>/*.bvh) or the "
                                                      "original dataset (<dir>/<style>/<clip>/openpose/json)")
    parser.add_argument("--cache", default=os.path.join("runs", "data_cache"), help="cache folder (default: %(default)s)")
    parser.add_argument("--styles", nargs="+", help="only these styles")
    parser.add_argument("--normalisation", choices=METHODS, default="root_window")
    parser.add_argument("--fps", type=float, default=24.0)
    parser.add_argument("--window", type=int, default=64)
    parser.add_argument("--stride", type=int, default=32)
    parser.add_argument("--scarce-stride", type=int, default=16)
    parser.add_argument("--yaws", type=float, nargs="+", default=list(DEFAULT_YAWS), help="camera yaws in degrees")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--split", choices=SPLIT_RULES, default="matched",
                        help="which whole clips are held out (core.data.dataset; default %(default)s, the GAN "
                             "trainer's)")
    parser.add_argument("--skating-windows", type=int, default=2000,
                        help="windows per style for the foot-skating ratio (seeded subset; default %(default)s)")
    parser.add_argument("--json", help="write the statistics to this JSON file")
    parser.set_defaults(run=run)


def run(args):
    from ..data.stats import foot_skating, root_motion

    started = time.time()
    data = build_motion_windows(args.data, styles=args.styles, fps=args.fps, window=args.window,
                                normalisation=args.normalisation, seed=args.seed, split="all",
                                stride=args.stride, scarce_stride=args.scarce_stride, yaws=args.yaws,
                                split_rule=args.split, cache_dir=args.cache, log=default_log)
    report = {"windows": len(data), "normalisation": data.normalisation, "fps": data.fps,
              "seconds": round(time.time() - started, 2), "styles": {}, "val_clips": data.info["val_clips"],
              "strides": data.info["strides"], "glitch_repairs": data.info.get("glitch_repairs", {}),
              "notes": data.info["notes"]}
    for index, style in enumerate(data.style_names):
        mine = data.subset(data.styles == index)
        report["styles"][style] = {
            "train_windows": int((~mine.is_val).sum()), "val_windows": int(mine.is_val.sum()),
            "clips": len(mine.clips()),
            "root_motion": root_motion(mine.windows, data.normalisation),
            "foot_skating": foot_skating(mine.windows, data.fps, data.normalisation, limit=args.skating_windows,
                                         seed=args.seed),
        }
    for style, r in report["styles"].items():
        rm, fs = r["root_motion"], r["foot_skating"]
        print(f"{style:8s} train {r['train_windows']:6d}  val {r['val_windows']:5d}  clips {r['clips']:3d}  "
              f"travel/window {rm['travel']['mean']:.2f}  bounce std {rm['bounce_std']['mean']:.3f}  "
              f"x range {rm['x_range']['mean']:.2f} (torso lengths)  foot skating {fs['ratio']:.3f} "
              f"(contact {fs['contact_share']:.2f})")
    print(f"{len(data)} windows, normalisation {data.normalisation}, validation clips: {', '.join(data.info['val_clips'])}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as handle:
            json.dump(report, handle, indent=1, sort_keys=True)
        print(f"wrote {args.json}")
    return 0
