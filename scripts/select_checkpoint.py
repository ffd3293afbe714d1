"""Pick the training epoch to ship, on the validation split (never on training data).

GAN losses say little about quality, and epochs differ a lot; this scores each saved
checkpoint (RUN/epochs/epN.pt, copied while training) by how close its generated dances
come to the held-out real windows, per style: mean joint speed, pose spread across clips,
wrist height spread and shoulder width, each as |log(generated / real)|. Lower is better.

    .venv/bin/python scripts/select_checkpoint.py runs/gan_default [--seconds 8] [--seeds 4]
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

from core.generate import generate_dance  # noqa: E402
from core.runtime import GeneratorRuntime  # noqa: E402
from core.timeline import single_style  # noqa: E402


def features(clips):
    """clips (N, T, 25, 2) in body units -> the compared statistics."""
    speed = np.linalg.norm(np.diff(clips, axis=1), axis=-1).mean()
    spread = clips.std(axis=0).mean()
    wrist = clips[:, :, [4, 7], 1].std(axis=1).mean()
    shoulders = np.abs(clips[:, :, 5, 0] - clips[:, :, 2, 0]).mean()
    return {"speed": float(speed), "spread": float(spread), "wrist_y_std": float(wrist), "shoulder_width": float(shoulders)}


def real_features(run_dir):
    from core.data.dataset import build_motion_windows

    config = json.load(open(os.path.join(run_dir, "config.json")))
    val = build_motion_windows(config["data"], split="val", fps=config["fps"], normalisation=config["normalisation"],
                               seed=config["seed"], stride=config["stride"], yaws=tuple(config.get("yaws", (0,))),
                               cache_dir=os.path.join(ROOT, "runs", "cache"))
    return {name: features(val.windows[val.styles == s]) for s, name in enumerate(val.style_names)}


def generated_features(weights, seconds, seeds):
    rt = GeneratorRuntime.load(weights)
    out = {}
    for name in rt.style_names:
        clips = [generate_dance(rt, seconds, seed, single_style(seconds, name)).poses for seed in range(seeds)]
        windows = np.concatenate([c[: len(c) // 64 * 64].reshape(-1, 64, 25, 2) for c in clips])
        windows = windows - windows[:, :1, 8:9]  # each window relative to its first mid-hip, like the real ones
        out[name] = features(windows)
    return out


def score(gen, real):
    return float(sum(abs(np.log(max(gen[s][k], 1e-6) / real[s][k])) for s in real for k in real[s]))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir")
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--seeds", type=int, default=4)
    args = parser.parse_args()
    import torch  # noqa: F401  (export needs it)
    from core.cmd_export import run as export

    real = real_features(args.run_dir)
    print("real (validation):", json.dumps(real, indent=None))
    paths = sorted(glob.glob(os.path.join(args.run_dir, "epochs", "ep*.pt")),
                   key=lambda p: int(re.findall(r"\d+", os.path.basename(p))[0]))
    results = []
    with tempfile.TemporaryDirectory() as tmp:
        for path in paths:
            npz = os.path.join(tmp, "g.npz")
            export(argparse.Namespace(checkpoint=path, out=npz))
            gen = generated_features(npz, args.seconds, args.seeds)
            results.append((score(gen, real), path, gen))
            print(f"{os.path.basename(path)}: score {results[-1][0]:.2f} "
                  + " ".join(f"{s}: speed {g['speed']:.3f} spread {g['spread']:.3f}" for s, g in gen.items()))
    best = min(results)
    print(f"best: {best[1]} (score {best[0]:.2f})")


if __name__ == "__main__":
    main()
