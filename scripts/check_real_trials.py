"""How would real dances the model never saw score on the motion-quality check? Each
training trial of a style in turn plays the generator (leave one trial out), against the
same held-out trials as scripts/check_motion_quality.py (core.metrics.real_trials):

    .venv/bin/python scripts/check_real_trials.py [--styles pop ...] [--split matched]
        [--data ../shared/data/cmu] [--seed 0] [--json OUT.json]

Prints one markdown row per trial and, per style, the share of real trials that pass each
bound: the check's calibration. A bound that most real performances fail says how like the
held-out trials a dance is, not whether it passes for motion capture."""

import argparse
import json
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core.data.dataset import SPLIT_RULES  # noqa: E402
from core.errors import DanceError  # noqa: E402
from core.metrics.real_data import (  # noqa: E402
    gan_validation_groups,
    load_mocap_folder,
    select_groups,
)
from core.metrics.real_trials import format_real_trials, pass_rates, score_real_trials  # noqa: E402

FPS = 24.0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data", "cmu"))
    ap.add_argument("--styles", nargs="+", default=None, help="styles to score (default: all)")
    ap.add_argument("--split", choices=SPLIT_RULES, default="matched",
                    help="which trials are held out (default matched, the shipped generator's)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kinetic FID's subsample draws")
    ap.add_argument("--json", default=None, help="also write the rows and pass rates here")
    args = ap.parse_args(argv)
    started = time.time()
    real = load_mocap_folder(args.data, FPS, stride=32, progress=lambda text: None)
    names = list(real["style_names"])
    unknown = sorted(set(args.styles or []) - set(names))
    if unknown:
        raise DanceError(f"--styles {' '.join(unknown)}: not in {args.data} (it has {', '.join(names)})")
    held_out = gan_validation_groups(args.data, split_rule=args.split)
    train, val = select_groups(real, held_out, keep=False), select_groups(real, held_out, keep=True)
    print(f"{args.split} split: held out {', '.join(sorted(held_out))}", file=sys.stderr)
    scored = score_real_trials(train, val, names, FPS, styles=args.styles, seed=args.seed)
    print(format_real_trials(scored))
    print(f"\n({time.time() - started:.0f} s)", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": scored, "pass_rates": {n: pass_rates(r) for n, r in scored.items()}}, f, indent=2)
    return 0


if __name__ == "__main__":
    import _exit

    _exit.run(main)
