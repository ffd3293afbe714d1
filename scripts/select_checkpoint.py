"""Pick the training epoch to ship.

GAN losses say little about quality, and epochs differ a lot; this scores each saved
checkpoint (RUN/epochs/epN.pt, copied while training) by how close its generated dances
come to the real windows, per style: mean joint speed, pose spread across clips,
wrist height spread, shoulder width and jerk (third difference per frame: jitter), each as
|log(generated / real)|, plus how well the styles are told apart: a style classifier (the
metrics' ST-GCN one) trained on the training split's real windows labels the generated
clips, and every style's miss rate counts 4 (12 for all three styles wrong, nearly as much
as all 15 statistics off by e). Lower is better.

Which real windows the statistics compare with (`--reference`): all of them (default), or only
the validation split's. The validation split is whole held-out trials, and for a style with few
trials it need not look like the style: on CMU the two held-out ballet trials move at 0.017
torso lengths a frame against 0.059 in the training trials (wrist-height spread 0.12 vs 0.39,
jerk 0.008 vs 0.025), so against them a generator that dances like the training ballet lost
~4 points on ballet alone, and a still one won. The previous default model (epoch 22 of
runs/style_w2) was picked with `--reference val`, before this was measured; the shipped one
with the default. The style classifier is always
trained on the training split only (its ceiling is printed on the validation split).

    .venv/bin/python scripts/select_checkpoint.py runs/gan_default [--seconds 8] [--seeds 4] [--top 8 --top-seeds 16]

With 4 seeds a style's recognition is counted on 12 windows, so scores are noisy; the
`--top` best epochs are scored again with `--top-seeds` seeds (other seeds than the first
pass, so a lucky first draw does not count twice) and the best of that second pass wins.
"""

import argparse
import glob
import json
import os
import re
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core.metrics.smoothness import mean_jerk  # noqa: E402
from core.motion.generate import generate_dance  # noqa: E402
from core.motion.runtime import GeneratorRuntime  # noqa: E402
from core.music.timeline import single_style  # noqa: E402


def features(clips):
    """clips (N, T, 25, 2) in body units -> the compared statistics."""
    speed = np.linalg.norm(np.diff(clips, axis=1), axis=-1).mean()
    spread = clips.std(axis=0).mean()
    wrist = clips[:, :, [4, 7], 1].std(axis=1).mean()
    shoulders = np.abs(clips[:, :, 5, 0] - clips[:, :, 2, 0]).mean()
    jerk = np.mean([mean_jerk(clip, fps=1.0) for clip in clips])  # per frame
    return {"speed": float(speed), "spread": float(spread), "wrist_y_std": float(wrist), "shoulder_width": float(shoulders),
            "jerk": float(jerk)}


MISS_WEIGHT = 4.0


def real_windows(run_dir, split):
    from core.data.dataset import build_motion_windows

    config = json.load(open(os.path.join(run_dir, "config.json")))
    return build_motion_windows(config["data"], split=split, fps=config["fps"], normalisation=config["normalisation"],
                                seed=config["seed"], stride=config["stride"], yaws=tuple(config.get("yaws", (0,))),
                                split_rule=config.get("split", "random"), cache_dir=os.path.join(ROOT, "runs", "cache"))


def real_features(val):
    return {name: features(val.windows[val.styles == s]) for s, name in enumerate(val.style_names)}


def style_judge(run_dir, val, seed=0, max_per_style=1500):
    """The metrics' ST-GCN style classifier trained on (a class-balanced subsample of) the
    training split; its accuracy on the validation split is printed as the ceiling."""
    from core.metrics.stgcn_features import accuracy, train_classifier

    train = real_windows(run_dir, "train")
    rng = np.random.default_rng(seed)
    pick = np.concatenate([rng.permutation(np.nonzero(train.styles == s)[0])[:max_per_style]
                           for s in range(len(train.style_names))])
    model = train_classifier(train.windows[pick], train.styles[pick], len(train.style_names), seed=seed, epochs=8)
    balanced, per_style = accuracy(model, val.windows, val.styles)
    print(f"style judge: trained on {len(pick)} real training windows; on the real validation windows "
          f"balanced accuracy {balanced:.3f} (" + ", ".join(f"{val.style_names[s]} {a:.2f}" for s, a in per_style.items())
          + ")")
    return model


def generated_features(weights, seconds, seeds, judge, style_names):
    """`seeds`: an iterable of seeds."""
    from core.metrics.stgcn_features import predict

    rt = GeneratorRuntime.load(weights)
    out = {}
    for name in rt.style_names:
        clips = [generate_dance(rt, seconds, seed, single_style(seconds, name)).poses for seed in seeds]
        windows = np.concatenate([c[: len(c) // 64 * 64].reshape(-1, 64, 25, 2) for c in clips])
        windows = windows - windows[:, :1, 8:9]  # each window relative to its first mid-hip, like the real ones
        out[name] = features(windows)
        out[name]["style_accuracy"] = float(np.mean(predict(judge, windows) == style_names.index(name)))
    return out


def score(gen, real):
    stats = sum(abs(np.log(max(gen[s][k], 1e-6) / real[s][k])) for s in real for k in real[s])
    return float(stats + MISS_WEIGHT * sum(1.0 - gen[s]["style_accuracy"] for s in real))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir")
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--top", type=int, default=8, help="epochs scored again with --top-seeds (0: no second pass)")
    parser.add_argument("--top-seeds", type=int, default=16)
    parser.add_argument("--reference", choices=["all", "val"], default="all",
                        help="real windows the motion statistics compare with: every split (default) or only the "
                             "held-out validation trials")
    args = parser.parse_args()
    import torch  # noqa: F401  (export needs it)
    from core.cli.export import run as export

    val = real_windows(args.run_dir, "val")
    real = real_features(val if args.reference == "val" else real_windows(args.run_dir, "all"))
    judge = style_judge(args.run_dir, val)
    print(f"real ({'validation split' if args.reference == 'val' else 'all splits'}):", json.dumps(real, indent=None))
    paths = sorted(glob.glob(os.path.join(args.run_dir, "epochs", "ep*.pt")),
                   key=lambda p: int(re.findall(r"\d+", os.path.basename(p))[0]))
    def score_all(paths, seeds, tag=""):
        results = []
        with tempfile.TemporaryDirectory() as tmp:
            for path in paths:
                npz = os.path.join(tmp, "g.npz")
                export(argparse.Namespace(checkpoint=path, out=npz))
                gen = generated_features(npz, args.seconds, seeds, judge, list(val.style_names))
                results.append((score(gen, real), path, gen))
                print(f"{tag}{os.path.basename(path)}: score {results[-1][0]:.2f} "
                      + " ".join(f"{s}: speed {g['speed']:.3f} spread {g['spread']:.3f} jerk {g['jerk']:.4f} "
                                 f"style {g['style_accuracy']:.2f}"
                               for s, g in gen.items()))
        return sorted(results, key=lambda r: r[0])

    results = score_all(paths, range(args.seeds))
    if args.top > 0:
        top = [path for _, path, _ in results[:args.top]]
        print(f"second pass: the best {len(top)} epochs with seeds {args.seeds}..{args.seeds + args.top_seeds - 1}")
        results = score_all(top, range(args.seeds, args.seeds + args.top_seeds), tag="  ")
    best = results[0]
    print(f"best: {best[1]} (score {best[0]:.2f})")


if __name__ == "__main__":
    main()
