"""Benchmark: rendering speed of the main job (scripts/render_headless.py) at 640x360,
per engine, on this machine. Prints a table: time to the first frame (EEVEE compiles its
shaders then) and frames per second after it.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_render.py [--engines WORKBENCH EEVEE]
        [--frames 48] [--eevee-frames 6] [--resolution 640x360] [--weights GEN.npz]

Without --weights it uses assets/weights/generator.npz, or seeded random weights
(core.train.export.random_generator_weights, needs torch) when that file is absent. Each engine
runs in its own process, on 2 s of the demo song from 10 s.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_render.py --farm [--workers 2]
        [--resolution 960x540] [--seconds S] [--engines WORKBENCH]

--farm measures the README's render-farm recipe on this machine: set the scene up once
(render_headless.py --blend), render its frames in one process and split into --workers
contiguous chunks rendered by that many processes at once (each opens the .blend and renders
its frames, what `blender -b scene.blend -s A -e B -a` does; the bpy module has no command
line), checks that both give the same pixels, and encodes the chunks' frames with the song
(Blender's own encoder, as `encode` below)."""

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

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
    ap.add_argument("--farm", action="store_true", help="time the render-farm recipe instead (see above)")
    ap.add_argument("--workers", type=int, default=2, help="--farm: processes rendering chunks at once (default 2)")
    ap.add_argument("--seconds", type=float, default=None, help="--farm: render only this much of the song (default all)")
    args = ap.parse_args()
    if args.farm and args.resolution == "640x360":
        args.resolution = "960x540"  # the main job's default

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
        if args.farm:
            return _farm(args, env, work, weights)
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


# One farm node's job: open the set-up scene and render frames A..B as PNGs into a folder
# (blender -b scene.blend -o DIR/frame_ -s A -e B -a).
CHUNK = r"""
import os, sys, tempfile
os.environ["HOME"] = tempfile.mkdtemp()
import bpy
blend, first, last, folder = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
bpy.ops.wm.open_mainfile(filepath=blend)
scene = bpy.context.scene
scene.frame_start, scene.frame_end = first, last
scene.render.filepath = os.path.join(folder, "frame_")
assert "FINISHED" in bpy.ops.render.render(animation=True, scene=scene.name)
"""

# Frames plus the song into an MP4 with Blender's encoder (ffmpeg does the same on a farm).
ENCODE = r"""
import glob, os, sys, tempfile
os.environ["HOME"] = tempfile.mkdtemp()
sys.path.insert(0, os.path.join(sys.argv[4], "scripts"))
import bpy
import _render_scene as rs
blend, folder, song, out = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[5]
bpy.ops.wm.open_mainfile(filepath=blend)
scene = bpy.context.scene
frames = [os.path.join(folder, f"frame_{f:04d}.png") for f in range(scene.frame_start, scene.frame_end + 1)]
rs.encode_movie(scene, frames, song, 1, out)
"""


def _chunks(first, last, workers):
    bounds = [first + round(i * (last - first + 1) / workers) for i in range(workers + 1)]
    return [(bounds[i], bounds[i + 1] - 1) for i in range(workers)]


def _timed(commands, env):
    """Run the commands at once; wall seconds until the last one ends."""
    start = time.perf_counter()
    procs = [subprocess.Popen(c, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
             for c in commands]
    for proc in procs:
        _, err = proc.communicate()
        if proc.returncode != 0:
            raise SystemExit(f"failed (exit {proc.returncode}): {err[-1500:]}")
    return time.perf_counter() - start


def _same_pixels(a, b, env):
    code = ("import sys, os, tempfile; os.environ['HOME'] = tempfile.mkdtemp(); import bpy, numpy as np\n"
            "def px(p):\n im = bpy.data.images.load(p); a = np.empty(len(im.pixels), np.float32)\n"
            " im.pixels.foreach_get(a); bpy.data.images.remove(im); return a\n"
            "names = sorted(os.listdir(sys.argv[1]))\n"
            "assert names == sorted(os.listdir(sys.argv[2])), 'different frames'\n"
            "print(max(float(np.abs(px(os.path.join(sys.argv[1], n)) - px(os.path.join(sys.argv[2], n))).max()) for n in names))")
    out = subprocess.run([sys.executable, "-c", code, a, b], cwd=REPO, env=env, capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def _farm(args, env, work, weights):
    blend = os.path.join(work, "scene.blend")
    setup = [sys.executable, SCRIPT, "--audio", SONG, "--blend", blend, "--resolution", args.resolution,
             "--fps", str(args.fps), "--engine", args.engines[0], "--style", args.style, "--weights", weights]
    if args.seconds:
        setup += ["--seconds", str(args.seconds)]
    t_setup = _timed([setup], env)
    info = subprocess.run([sys.executable, "-c", "import os, sys, tempfile; os.environ['HOME'] = tempfile.mkdtemp(); "
                           "import bpy; bpy.ops.wm.open_mainfile(filepath=sys.argv[1]); s = bpy.context.scene; "
                           "print(s.frame_start, s.frame_end)", blend], cwd=REPO, env=env, capture_output=True,
                          text=True, check=True)
    first, last = (int(v) for v in info.stdout.split()[-2:])
    one, split = os.path.join(work, "one"), os.path.join(work, "split")
    chunk = lambda a, b, folder: [sys.executable, "-c", CHUNK, blend, str(a), str(b), folder]
    t_one = _timed([chunk(first, last, one)], env)
    chunks = _chunks(first, last, args.workers)
    t_split = _timed([chunk(a, b, split) for a, b in chunks], env)
    diff = _same_pixels(one, split, env)
    movie = os.path.join(work, "dance.mp4")
    t_encode = _timed([[sys.executable, "-c", ENCODE, blend, split, SONG, REPO, movie]], env)
    n = last - first + 1
    print(f"\nrender farm recipe: {n} frames at {args.resolution} ({args.engines[0]}), {os.cpu_count()} CPU cores, "
          f"load average {os.getloadavg()[0]:.1f} at the end")
    print("| step | wall seconds |")
    print("|---|---|")
    print(f"| set up once (render_headless.py --blend) | {t_setup:.1f} |")
    print(f"| render, 1 process | {t_one:.1f} |")
    print(f"| render, {args.workers} processes at once ({', '.join(f'{a}-{b}' for a, b in chunks)}) | {t_split:.1f} |")
    print(f"| encode with the song (Blender's encoder) | {t_encode:.1f} |")
    print(f"speed-up of the split render: {t_one / t_split:.2f}x; largest pixel difference between the two: {diff:g}")


if __name__ == "__main__":
    main()
