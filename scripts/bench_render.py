"""Benchmark: rendering speed of the main job (scripts/render_headless.py) at 640x360,
per engine, on this machine. Prints a table: time to the first frame (EEVEE compiles its
shaders then) and frames per second after it.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_render.py [--engines WORKBENCH EEVEE]
        [--frames 48] [--eevee-frames 6] [--resolution 640x360] [--weights GEN.npz]

Without --weights it uses assets/weights/generator.npz, or seeded random weights
(core.train.export.random_generator_weights, needs torch) when that file is absent. Each engine
runs in its own process, on 2 s of the demo song from 10 s."""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCRIPT = os.path.join(REPO, "scripts", "render_headless.py")
SONG = os.path.join(REPO, "assets", "demo", "demo_song.ogg")
SUMMARY = re.compile(r"render: (\d+) frames in ([\d.]+) s \(first frame ([\d.]+) s(?:, then ([\d.]+) frames/s)?\)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--engines", nargs="+", default=["WORKBENCH", "EEVEE"])
    ap.add_argument("--frames", type=int, default=48, help="frames per engine (default 48)")
    ap.add_argument("--eevee-frames", type=int, default=6, help="frames for EEVEE, slow on a CPU (default 6)")
    ap.add_argument("--resolution", default="640x360")
    ap.add_argument("--fps", type=int, default=24)
    ap.add_argument("--weights", default=None)
    ap.add_argument("--style", default="salsa")
    args = ap.parse_args()

    env = dict(os.environ, OMP_NUM_THREADS=os.environ.get("OMP_NUM_THREADS", "1"),
               OMP_WAIT_POLICY="PASSIVE", PYTHONPATH=REPO)
    work = tempfile.mkdtemp(prefix="m2d_bench_render_")
    weights = args.weights or os.path.join(REPO, "assets", "weights", "generator.npz")
    if not os.path.isfile(weights):
        weights = os.path.join(work, "generator.npz")
        subprocess.run([sys.executable, "-c", "import sys; from core.train.export import random_generator_weights; "
                        "random_generator_weights(sys.argv[1], seed=0, width=0.5)", weights],
                       check=True, cwd=REPO, env=env)
        print(f"weights: random (seeded) {weights}")
    rows = []
    try:
        _bench(args, env, work, weights, rows)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"\nrendering at {args.resolution}, {os.cpu_count()} CPU cores (machine load: {os.getloadavg()[0]:.1f})")
    print("| engine | frames | first frame (s) | frames/s after the first | frames/s overall |")
    print("|---|---|---|---|---|")
    for engine, n, first, rate, overall in rows:
        print(f"| {engine} | {n} | {first:.1f} | {rate:.2f} | {overall:.2f} |")


def _bench(args, env, work, weights, rows):
    for engine in args.engines:
        frames = args.eevee_frames if engine.upper() == "EEVEE" else args.frames
        out = os.path.join(work, f"{engine.lower()}.mp4")
        cmd = [sys.executable, SCRIPT, "--audio", SONG, "--out", out, "--start", "10",
               "--seconds", str(frames / args.fps), "--fps", str(args.fps), "--resolution", args.resolution,
               "--engine", engine, "--style", args.style, "--weights", weights]
        proc = subprocess.run(cmd, cwd=REPO, env=env, capture_output=True, text=True)
        match = SUMMARY.search(proc.stdout)
        if proc.returncode != 0 or not match:
            print(f"{engine}: failed (exit {proc.returncode})\n{proc.stdout[-1500:]}{proc.stderr[-1500:]}")
            continue
        n, total, first, rate = match.groups()
        rows.append((engine, int(n), float(first), float(rate) if rate else float("nan"), int(n) / float(total)))
        print(f"{engine}: {match.group(0)}", flush=True)


if __name__ == "__main__":
    main()
