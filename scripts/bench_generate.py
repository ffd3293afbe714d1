"""Benchmark of the numpy inference path (issue 2): time to generate the poses of a
3-minute song, split by stage, and peak resident memory for a 10-minute song.

    .venv/bin/python scripts/bench_generate.py [--weights W]
"""

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def timed_generation(weights, seconds, repeats):
    import numpy as np

    from core.motion.generate import generate_dance
    from core.motion.latent import sample_gp_noise
    from core.motion.runtime import FRAMES_PER_STEP, GeneratorRuntime
    from core.motion.smoothing import smooth_poses
    from core.music.timeline import single_style

    rt = GeneratorRuntime.load(weights)
    segments = single_style(seconds, rt.style_names[0])
    steps = int(np.ceil(seconds * rt.fps / FRAMES_PER_STEP))
    best = {}
    for _ in range(repeats):
        t0 = time.perf_counter()
        noise = sample_gp_noise(steps, rt.noise_channels, rng=0)
        t1 = time.perf_counter()
        raw = rt.forward(noise, np.zeros(steps, dtype=np.int64))
        t2 = time.perf_counter()
        smooth_poses(raw, rt.fps)
        t3 = time.perf_counter()
        generate_dance(rt, seconds, 0, segments)
        t4 = time.perf_counter()
        for key, value in (("gp noise", t1 - t0), ("generator", t2 - t1), ("smoothing", t3 - t2),
                           ("total generate_dance", t4 - t3)):
            best[key] = min(best.get(key, float("inf")), value)
    return best, steps * FRAMES_PER_STEP


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--weights", default=None, help="generator .npz (default: shipped, else random)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--peak-only", type=float, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    weights = args.weights or os.path.join(ROOT, "assets", "weights", "generator.npz")
    tmp = None
    if not os.path.isfile(weights):
        from core.train.export import random_generator_weights

        tmp = tempfile.mkdtemp()
        weights = random_generator_weights(os.path.join(tmp, "random.npz"), seed=0)
        print("(no shipped weights: using random paper-size weights)")
    if args.peak_only:
        timed_generation(weights, args.peak_only, 1)
        print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
        return
    best, frames = timed_generation(weights, 180.0, args.repeats)
    print(f"cores: {os.cpu_count()}  numpy runtime, 3-minute song ({frames} frames at 24 fps), best of {args.repeats}")
    for key, value in best.items():
        print(f"  {key:22s} {value:7.3f} s")
    peak = subprocess.run([sys.executable, __file__, "--weights", weights, "--peak-only", "600"],
                          capture_output=True, text=True, check=True).stdout.split()[-1]
    print(f"  peak resident memory, 10-minute song: {float(peak):.0f} MB")


if __name__ == "__main__":
    main()
