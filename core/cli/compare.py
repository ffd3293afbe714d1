"""`python -m core compare CANDIDATE BASELINE [--styles STYLE ...] [--z Z]`

Compares two `python -m core evaluate` reports of the same real data repeat by repeat
(core/metrics/paired.py): per style, whether the candidate's FID, GAN-test and GAN-train are
further from real than the baseline's by more than Z standard errors of the paired
differences, and the kinetic FID ratio."""

import json
import os

from ..errors import DanceError


def add_parser(sub):
    p = sub.add_parser("compare", help="compare two evaluate reports repeat by repeat (paired): is a candidate "
                                       "measurably further from real than a baseline?")
    p.add_argument("candidate", help="the candidate's evaluate folder or its metrics.json")
    p.add_argument("baseline", help="the baseline's evaluate folder or its metrics.json (same --real, --seed, "
                                    "--epochs and --reference)")
    p.add_argument("--styles", nargs="+", default=None, help="only these styles (default: every style in both)")
    p.add_argument("--z", type=float, default=2.0,
                   help="standard errors a difference must reach to count (default 2: about 95 %%)")
    p.add_argument("--json", action="store_true", help="print the comparison as JSON instead of a table")
    p.set_defaults(run=run)


def load_metrics(path):
    file = os.path.join(path, "metrics.json") if os.path.isdir(path) else path
    if not os.path.isfile(file):
        raise DanceError(f"{file} not found: give an evaluate folder (python -m core evaluate --out DIR) "
                         "or its metrics.json")
    try:
        with open(file, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError) as exc:
        raise DanceError(f"{file} is not a readable evaluate metrics.json ({exc})") from None


def run(args):
    from ..metrics.paired import kinetic_ratios, paired_differences, verdict

    if not args.z > 0:
        raise DanceError(f"--z must be above 0, got {args.z}")
    candidate, baseline = load_metrics(args.candidate), load_metrics(args.baseline)
    learned = paired_differences(candidate, baseline, styles=args.styles)
    kinetic = kinetic_ratios(candidate, baseline)
    if args.json:
        for figures in learned.values():
            for entry in figures.values():
                entry["verdict"] = verdict(entry, args.z)
        print(json.dumps({"learned": learned, "kinetic_fid": {s: {"candidate": c, "baseline": b, "ratio": r}
                                                               for s, (c, b, r) in kinetic.items()}}, indent=1))
        return 0
    n = next(iter(next(iter(learned.values())).values()))["n"]
    print(f"{n} paired repeats; difference = candidate's distance to real minus the baseline's (+: further), "
          f"counted at {args.z:g} standard errors\n")
    print("| style | figure | candidate | baseline | real | difference +- se | verdict |")
    print("|---|---|---|---|---|---|---|")
    for style, figures in learned.items():
        for figure, e in figures.items():
            print(f"| {style} | {figure} | {e['candidate']:.3f} | {e['baseline']:.3f} | {e['real']:.3f} | "
                  f"{e['difference']:+.3f} +- {e['se']:.3f} | {verdict(e, args.z)} |")
    shown = args.styles or list(kinetic)
    print("\n| style | kinetic FID candidate | baseline | ratio |")
    print("|---|---|---|---|")
    for style in shown:
        if style in kinetic:
            c, b, r = kinetic[style]
            print(f"| {style} | {c:.2f} | {b:.2f} | {r:.3f} |")
    return 0
