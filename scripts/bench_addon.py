"""Benchmark: a 3-minute song to a keyed armature inside Blender (bpy module), after
Blender has started. Prints the split: decode, classify, generate, lift, retarget, key.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/bench_addon.py [--seconds 180] [--fps 24]
        [--weights GEN.npz] [--style salsa|AUTO] [--repeat 3]

Without --weights it uses assets/weights/generator.npz, or makes seeded random weights
(core.train.export.random_generator_weights, needs torch) when that file is absent."""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODULE = "m2d_bench"
ADDON = f"bl_ext.{MODULE}.music_to_dance"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--fps", type=int, default=24)
    ap.add_argument("--weights", default=None)
    ap.add_argument("--style", default=None, help="default: AUTO when a classifier is installed, else the first style")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    root = tempfile.mkdtemp(prefix="m2d_bench_")
    os.environ["HOME"] = root
    weights = args.weights or os.path.join(REPO, "assets", "weights", "generator.npz")
    if not os.path.isfile(weights):
        weights = os.path.join(root, "generator.npz")
        subprocess.run([sys.executable, "-c", "import sys; from core.train.export import random_generator_weights; "
                        "random_generator_weights(sys.argv[1], seed=0)", weights],
                       check=True, cwd=REPO, env=dict(os.environ, PYTHONPATH=REPO))
        print(f"weights: random (seeded) {weights}")
    else:
        print(f"weights: {weights}")
    song = os.path.join(root, "song.wav")
    import soundfile

    rate = 44100
    t = np.arange(int(args.seconds * rate)) / rate
    audio = 0.3 * np.sin(2 * np.pi * 220 * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 2 * t))
    soundfile.write(song, np.stack([audio, audio], 1).astype(np.float32), rate)

    t0 = time.perf_counter()
    import bpy  # first: addon_utils is importable only once bpy is
    import addon_utils  # noqa: I001

    ext_dir = os.path.join(root, "extensions")
    os.makedirs(ext_dir)
    os.symlink(REPO, os.path.join(ext_dir, "music_to_dance"))
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.context.preferences.extensions.repos.new(name="bench", module=MODULE, custom_directory=ext_dir, source="USER")
    addon_utils.enable(ADDON, default_set=True)
    print(f"blender start + enable: {time.perf_counter() - t0:.2f} s")
    prefs = bpy.context.preferences.addons[ADDON].preferences
    prefs.generator_weights = weights
    pipeline = sys.modules[ADDON + ".dance_addon.pipeline"]
    runtime = pipeline.load_runtime(weights)
    style = args.style
    if style is None:
        has_auto = os.path.isfile(os.path.join(REPO, "core", "style_timeline.py")) and \
            os.path.isfile(os.path.join(REPO, "assets", "weights", "classifier.npz"))
        style = "AUTO" if has_auto else runtime.style_names[0]

    totals = []
    for i in range(args.repeat):
        bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
        prefs = bpy.context.preferences.addons[ADDON].preferences
        prefs.generator_weights = weights
        scene = bpy.context.scene
        scene.render.fps = args.fps
        bpy.ops.dance.load_music(filepath=song)
        bpy.ops.dance.add_avatar()
        request = pipeline.Request(seed=i, style=style, generator_path=weights)
        start = time.perf_counter()
        result = pipeline.run_job(bpy.context, request)
        total = time.perf_counter() - start
        totals.append(total)
        split = ", ".join(f"{k} {v:.3f}" for k, v in result.timings.items())
        print(f"run {i}: {result.frames} frames ({args.seconds:.0f} s at {args.fps} fps), style {style}: "
              f"total {total:.2f} s  [{split}]")
    print(f"median total: {np.median(totals):.2f} s (target < 5 s)")


if __name__ == "__main__":
    main()
