"""The generator's output filter beside the spectrum it was designed from: per style, the
real joint-velocity power spectrum (training windows) and the filter's measured amplitude
response, as a PNG and a table of gains.

    .venv/bin/python scripts/plot_output_filter.py [--weights assets/weights/generator.npz]
        [--data ../shared/data/cmu] [--out assets/models/output_filter.png]
"""

import argparse
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core.data.dataset import build_motion_windows  # noqa: E402
from core.errors import DanceError  # noqa: E402
from core.metrics.real_data import training_split  # noqa: E402
from core.motion.output_filter import amplitude_response, velocity_spectrum  # noqa: E402
from core.motion.runtime import GeneratorRuntime  # noqa: E402
from core.paths import DEFAULT_GENERATOR  # noqa: E402
from core.train.gan import FRONT_YAWS  # noqa: E402

TABLE_HZ = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", default=DEFAULT_GENERATOR)
    ap.add_argument("--data", default=os.path.join(ROOT, "..", "shared", "data", "cmu"))
    ap.add_argument("--cache", default=os.path.join(ROOT, "runs", "cache"))
    ap.add_argument("--out", default=os.path.join(ROOT, "assets", "models", "output_filter.png"))
    args = ap.parse_args(argv)
    runtime = GeneratorRuntime.load(args.weights)
    if runtime.filter_taps is None:
        raise DanceError(f"{args.weights} has no output filter (it was trained without --output-filter)")
    fps = runtime.fps
    train = build_motion_windows(args.data, split="train", fps=fps, seed=0, stride=16, yaws=FRONT_YAWS,
                                 split_rule=training_split(runtime.meta), cache_dir=args.cache)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(runtime.style_names), figsize=(4.2 * len(runtime.style_names), 3.2), squeeze=False)
    dense = np.linspace(0.0, fps / 2.0, 481)
    print("| style | half-amplitude (Hz) | " + " | ".join(f"{f:g} Hz" for f in TABLE_HZ) + " |")
    print("|---|---|" + "---|" * len(TABLE_HZ))
    for s, name in enumerate(runtime.style_names):
        taps = runtime.filter_taps[s].astype(np.float64)
        gain = amplitude_response(taps, dense, fps)
        half = dense[np.argmax(gain < 0.5)]
        mine = train.windows[train.styles == train.style_names.index(name)] if name in train.style_names else None
        ax = axes[0, s]
        if mine is not None and len(mine):
            freqs, power = velocity_spectrum(mine[::4], fps)
            share = np.cumsum(power[1:]) / power[1:].sum()
            ax.semilogy(freqs, power / power.max(), color="tab:gray", label="real velocity power (normalised)")
            ax2 = ax.twinx()
            ax2.plot(freqs[1:], share, color="tab:green", lw=1, ls=":", label="cumulative share")
            ax2.set_ylim(0, 1.02)
            ax2.tick_params(labelsize=7)
        ax.plot(dense, np.maximum(gain, 1e-4), color="tab:red", lw=2, label="filter |H(f)|")
        ax.axvline(half, color="tab:red", lw=0.8, ls="--")
        ax.set_ylim(1e-4, 1.5)
        ax.set_xlim(0, fps / 2.0)
        ax.set_xlabel("Hz", fontsize=8)
        ax.set_title(f"{name}: half amplitude at {half:.1f} Hz", fontsize=9)
        ax.tick_params(labelsize=7)
        if s == 0:
            ax.legend(fontsize=6, loc="lower left")
        row = amplitude_response(taps, TABLE_HZ, fps)
        print(f"| {name} | {half:.2f} | " + " | ".join(f"{g:.3f}" for g in row) + " |")
    fig.suptitle(f"output filter of {os.path.basename(args.weights)} ({runtime.filter_taps.shape[1]} taps, zero phase)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    import _exit

    _exit.run(main)
