"""`python -m core train equaliser`: fit the joint-angle band gains (core.motion.equaliser)
of an exported generator to real motion of each style, and write a copy of the weights
that carries them. numpy only: a few minutes on one core, no GAN training.

Per style: the frontal 2D windows of the GAN's training trials (the same split the GAN
trained on, so the held-out trials stay unseen) against `--seeds` dances of `--seconds`
s generated with planted feet and without the equaliser or beat sync (the equaliser acts
before both; the feet are planted in the check too). Three curves per style: one for the
driven angles, a cut-only one for everything else, one for the mid-hip path (core.motion.equaliser).
`--iterations` refits on the equalised dances and multiplies the gains: the angle
signals are not exactly linear in the joints' speed."""

import json
import math
import os
import time

import numpy as np

from ..errors import DanceError
from ..metrics.normalise import windows as cut_windows
from ..motion import equaliser
from ..motion.generate import generate_dance
from ..motion.runtime import GeneratorRuntime, equaliser_array
from ..music.timeline import single_style
from ..weights import save_weights

FIRST_SEED = 1000  # calibration dances use seeds the quality check (0-7) does not


def add_train_parser(sub):
    p = sub.add_parser("equaliser", help="fit a generator's joint-angle band gains to real motion (numpy, minutes)")
    p.add_argument("--weights", required=True, help="exported generator .npz to calibrate")
    p.add_argument("--data", required=True, help="the CMU motion-capture folder the generator was trained on")
    p.add_argument("--out", required=True, help="where to write the calibrated generator .npz (not --weights)")
    p.add_argument("--seeds", type=int, default=12, help="generated dances per style")
    p.add_argument("--seconds", type=float, default=20.0, help="length of each generated dance")
    p.add_argument("--iterations", type=int, default=2)
    p.add_argument("--seed", type=int, default=0, help="the GAN's data split seed")
    p.add_argument("--cache", default=None, help="folder for the prepared motion windows")
    p.set_defaults(run=run)
    return p


def _generated_windows(runtime, style, seeds, seconds):
    out = []
    for k in range(seeds):
        dance = generate_dance(runtime, seconds, FIRST_SEED + k, single_style(seconds, style), fps=runtime.fps,
                               foot_lock=True, beat_sync=False)
        out.append(cut_windows(dance.poses.astype(np.float64), equaliser.WINDOW, equaliser.WINDOW // 2))
    return np.concatenate(out)


def fit(runtime, real_windows, real_styles, seeds=12, seconds=20.0, iterations=2, log=print):
    """({part: taps (S, K) float32} for core.motion.equaliser.PARTS, report dict) for
    `runtime` (its own equaliser, if any, is ignored) from real frontal windows (M, 64, 25, 2)
    with style ids in runtime order. Each iteration fits every curve on the dances the
    curves so far give."""
    if iterations < 1 or seeds < 1 or not math.isfinite(seconds) or seconds < 2 * equaliser.WINDOW / runtime.fps:
        raise DanceError("the equaliser needs --iterations and --seeds of at least 1 and --seconds of at least "
                         f"{2 * equaliser.WINDOW / runtime.fps:.1f}")
    styles = runtime.style_names
    gains = {part: [None] * len(styles) for part in equaliser.PARTS}
    identity = np.zeros((len(styles), 2 * equaliser.HALF_WIDTH + 1))
    identity[:, equaliser.HALF_WIDTH] = 1.0
    taps = {part: identity.copy() for part in equaliser.PARTS}
    freqs = None
    for iteration in range(iterations):
        runtime.equaliser_taps = taps["driven"].astype(np.float32) if iteration else None
        runtime.equaliser_rest_taps = taps["rest"].astype(np.float32) if iteration else None
        runtime.equaliser_root_taps = taps["root"].astype(np.float32) if iteration else None
        for s, style in enumerate(styles):
            real = real_windows[real_styles == s]
            if not len(real):
                raise DanceError(f"no real windows of style '{style}' in the data: the equaliser needs each style")
            generated = _generated_windows(runtime, style, seeds, seconds)
            for part in equaliser.PARTS:
                freqs, step = equaliser.fit_gains(real, generated, runtime.fps, part=part)
                old = gains[part][s]
                gains[part][s] = step if old is None else equaliser.clip_gains(freqs, old * step, part)
                taps[part][s] = equaliser.gain_taps(freqs, gains[part][s], runtime.fps)
                bands = ", ".join(f"{lo:g}-{hi:g} Hz {np.mean(gains[part][s][(freqs >= lo) & (freqs < hi)]):.2f}"
                                  for lo, hi in ((0, 1), (1, 3), (3, 6), (6, 12.1)))
                log(f"iteration {iteration + 1}: {style} {part}: gains {bands}")
    runtime.equaliser_taps = runtime.equaliser_rest_taps = runtime.equaliser_root_taps = None
    report = {"freqs": [round(float(f), 4) for f in freqs],
              "gains": {style: [round(float(g), 4) for g in gains["driven"][s]] for s, style in enumerate(styles)},
              "rest_gains": {style: [round(float(g), 4) for g in gains["rest"][s]] for s, style in enumerate(styles)},
              "root_gains": {style: [round(float(g), 4) for g in gains["root"][s]] for s, style in enumerate(styles)},
              "parts": list(equaliser.PARTS), "seeds": int(seeds), "seconds": float(seconds),
              "iterations": int(iterations), "taps": int(identity.shape[1])}
    return {part: taps[part].astype(np.float32) for part in equaliser.PARTS}, report


def run(args):
    if os.path.abspath(args.out) == os.path.abspath(args.weights):
        raise DanceError(f"--out {args.out} is the input weights file: write the calibrated copy elsewhere")
    from ..data.dataset import build_motion_windows
    from ..metrics.real_data import training_split
    from ..motion.runtime import KIND, SUPPORTED_VERSIONS
    from ..weights import load_weights

    start = time.time()
    runtime = GeneratorRuntime.load(args.weights)
    rule = training_split(runtime.meta)
    real = build_motion_windows(args.data, styles=runtime.style_names, fps=runtime.fps, split="train",
                                seed=args.seed, stride=16, yaws=(0.0,), split_rule=rule, cache_dir=args.cache)
    print(f"{len(real)} frontal training windows ({', '.join(real.style_names)}; {rule} split, the generator's)",
          flush=True)
    order = [real.style_names.index(name) for name in runtime.style_names]
    real_styles = np.array([order.index(s) for s in real.styles])
    taps, report = fit(runtime, real.windows, real_styles, args.seeds, args.seconds, args.iterations,
                       log=lambda line: print(line, flush=True))
    arrays, meta = load_weights(args.weights, KIND, SUPPORTED_VERSIONS)
    for part in equaliser.PARTS:
        arrays[equaliser_array(part)] = taps[part]
    meta = dict(meta, equaliser=dict(report, data=os.path.basename(os.path.normpath(args.data)),
                                     split_seed=int(args.seed), split=rule))
    save_weights(args.out, arrays, meta)
    GeneratorRuntime.load(args.out)  # what we wrote loads
    print(f"wrote {args.out} ({time.time() - start:.0f} s); gains in its metadata: "
          f"{json.dumps({k: len(v) for k, v in report['gains'].items()})} bins per style", flush=True)
    return 0
