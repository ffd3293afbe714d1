"""Does a generator's dance pass for motion capture? The motion-quality check, per style,
against the CMU trials the GAN trainer holds out (core.metrics.quality):

    .venv/bin/python scripts/check_motion_quality.py [--weights W ...] [--seeds 8] [--seconds 20]
        [--data ../shared/data/cmu] [--no-stgcn] [--json OUT.json]

Each generator dances `--seeds` seeds x every style x `--seconds` s to a synthetic 120 BPM
song (the same song for all, through core.motion.generate like `python -m core generate`,
beat sync included unless `--beat-sync off`);
its 64-frame windows (stride 32) are compared with the frontal 2D windows of the held-out
trials (the ones the generator's own training run held out, from its metadata); the
classifiers and the kinetic-FID floor use the training trials. Prints one
markdown table per generator."""

import argparse
import json
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core.metrics import quality  # noqa: E402
from core.metrics.normalise import windows as cut_windows  # noqa: E402
from core.metrics.real_data import gan_validation_groups, load_mocap_folder, select_groups, training_split  # noqa: E402
from core.motion.generate import generate_dance  # noqa: E402
from core.motion.runtime import GeneratorRuntime  # noqa: E402
from core.music.timeline import single_style  # noqa: E402

FPS = 24.0


def song_beats(seconds):
    """The beats of the synthetic 120 BPM song, as `python -m core generate` would track them."""
    from core.cli.bench import synth_song
    from core.music.beats import track

    rate = 16000
    return track(synth_song(seconds, rate, seed=0), rate)


def generated_windows(weights, style_names, seeds, seconds, foot_lock=True, beat_sync=True):
    runtime = GeneratorRuntime.load(weights)
    beats = song_beats(seconds) if beat_sync else None
    out_w, out_s = [], []
    for name in runtime.style_names:
        if name not in style_names:
            continue
        for seed in range(seeds):
            dance = generate_dance(runtime, seconds, seed, single_style(seconds, name), fps=FPS, foot_lock=foot_lock,
                                   beats=beats, beat_sync=beat_sync)
            w = cut_windows(dance.poses.astype(np.float64), 64, 32)
            out_w.append(w)
            out_s.append(np.full(len(w), style_names.index(name)))
    return {"windows": np.concatenate(out_w), "styles": np.concatenate(out_s)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", nargs="+", default=[os.path.join(ROOT, "assets", "weights", "generator.npz")])
    ap.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data", "cmu"))
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--no-stgcn", action="store_true", help="skip the ST-GCN classifier (needs torch)")
    ap.add_argument("--no-foot-lock", action="store_true", help="generate without the 2D foot-contact step")
    ap.add_argument("--beat-sync", choices=("on", "off"), default="on",
                    help="time-warp the dances onto the song's beats, as `python -m core generate` does (default on)")
    ap.add_argument("--seed", type=int, default=0, help="seed of subsampling and classifier training")
    ap.add_argument("--reference", choices=["val", "train", "both"], default="both",
                    help="real trials the motion statistics compare with: the held-out ones (val), the training "
                         "ones, or a table for each (default)")
    ap.add_argument("--split", choices=("auto", "matched", "random"), default="auto",
                    help="which trials are held out: the ones each generator's training run held out (auto, "
                         "from its metadata), or those of the given split rule")
    ap.add_argument("--json", default=None, help="also write the reports here")
    ap.add_argument("--sheet", default=None, help="also write a skeleton contact sheet PNG (real training-trial and "
                    "generated windows per style) of the first --weights")
    args = ap.parse_args(argv)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        args.no_stgcn = True
    started = time.time()
    real = load_mocap_folder(args.data, FPS, stride=32, progress=lambda text: None)
    names = list(real["style_names"])
    reports = {}
    for weights in args.weights:
        rule = args.split if args.split != "auto" else training_split(GeneratorRuntime.load(weights).meta)
        held_out = gan_validation_groups(args.data, split_rule=rule)
        train, val = select_groups(real, held_out, keep=False), select_groups(real, held_out, keep=True)
        print(f"{os.path.basename(weights)}: {rule} split, real: {len(train['windows'])} training-trial windows, "
              f"{len(val['windows'])} held-out ({', '.join(sorted(held_out))})", file=sys.stderr)
        gen = generated_windows(weights, names, args.seeds, args.seconds, foot_lock=not args.no_foot_lock,
                                beat_sync=args.beat_sync == "on")
        if args.sheet and weights == args.weights[0]:
            from core.metrics.report import plot_contact_sheet

            plot_contact_sheet(train, gen, names, args.sheet, frames=8, seed=args.seed)
        say = lambda text: print(text, file=sys.stderr)  # noqa: E731
        recalls = quality.classifier_recalls(train, val, gen, names, FPS, args.seed, not args.no_stgcn, progress=say)
        for reference in (["val", "train"] if args.reference == "both" else [args.reference]):
            report = quality.motion_quality(train, val, gen, names, FPS, seed=args.seed, reference=reference,
                                            recalls=recalls, progress=say)
            reports[f"{weights} vs {reference}"] = report
            print(f"\n### {os.path.relpath(weights, ROOT)} against the {'held-out' if reference == 'val' else 'training'}"
                  f" trials ({len(gen['windows'])} windows, {args.seeds} seeds x {args.seconds:g} s per style)\n")
            print(quality.format_report(report))
    print(f"\n({time.time() - started:.0f} s)", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(reports, f, indent=2)
    return 0


if __name__ == "__main__":
    import _exit

    _exit.run(main)
