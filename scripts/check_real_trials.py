"""How would real dances the model never saw score on the motion-quality check? Each
training trial of a style in turn plays the generator (leave one trial out), against the
same held-out trials as scripts/check_motion_quality.py (core.metrics.real_trials):

    .venv/bin/python scripts/check_real_trials.py [--styles pop ...] [--split matched]
        [--data ../shared/data/cmu] [--seed 0] [--json OUT.json]

Prints one markdown row per trial and, per style, the share of real trials that pass each
bound: the check's calibration. Then, per style, where the copy check's held-out reference
(the held-out windows' nearest-neighbour distances to the training trials) sits among every
other choice of as many held-out trials. A bound that most real performances fail says how like the
held-out trials a dance is, not whether it passes for motion capture."""

import argparse
import json
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core.data.dataset import SPLIT_RULES  # noqa: E402
from core.errors import DanceError  # noqa: E402
from core.metrics.real_data import (  # noqa: E402
    gan_validation_groups,
    load_mocap_folder,
    select_groups,
)
from core.metrics.real_trials import (  # noqa: E402
    format_held_out_choices,
    format_real_trials,
    held_out_choices,
    pass_rates,
    score_real_trials,
)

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
    print("\nThe copy check's held-out reference had other trials been held out (as many per style):")
    choices = {}
    groups = np.asarray(real["groups"]).astype(str)
    for s, name in enumerate(names):
        if args.styles and name not in args.styles:
            continue
        mine = np.asarray(real["styles"]) == s
        held = sorted(set(groups[mine]) & set(held_out))
        choices[name] = held_out_choices(np.asarray(real["windows"])[mine], groups[mine], len(held), args.seed)
        print(format_held_out_choices(name, choices[name], held))
    print(f"\n({time.time() - started:.0f} s)", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rows": scored, "pass_rates": {n: pass_rates(r) for n, r in scored.items()},
                       "held_out_choices": choices}, f, indent=2)
    return 0


if __name__ == "__main__":
    import _exit

    _exit.run(main)
