"""How the keyed avatar's feet meet the floor in Blender: the scene render_headless.py sets up
(the add-on's own Load Music, Add Avatar and Generate), measured on the keyed armature.

    .venv/bin/python scripts/keyed_feet.py [--audio assets/demo/demo_song.ogg] [--seconds 10]
        [--styles ballet,pop,salsa] [--seed 0] [--out-dir DIR]

For each style (forced, from the song's start) it saves a scene with `render_headless.py
--blend`, opens it and, frame by frame, takes each foot's ball and toe tip (the built-in
avatar's Foot and Toe bones' tails, world space). A foot is down where its lower point is
within 3 cm of the floor (z = 0) on two frames running; it slides where it moved over 1 cm
between them (24 cm/s at 24 fps). Prints, per style, the down and sliding foot-frames, the
metres the feet travelled while down, the frames where no foot is within 1 cm of the floor,
and the lowest foot's 99th percentile."""

import argparse
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DOWN_M = 0.03
SLIDE_M_PER_FRAME = 0.01
OFF_FLOOR_M = 0.01


def foot_points(bpy, path):
    """(frames, 2 feet, 2 points (ball, toe tip), 3) world positions of the avatar's feet and the fps."""
    bpy.ops.wm.open_mainfile(filepath=path)
    scene = bpy.context.scene
    rigs = [o for o in scene.objects if o.type == "ARMATURE" and o.animation_data and o.animation_data.action]
    if len(rigs) != 1:
        raise SystemExit(f"error: {path} has {len(rigs)} keyed armatures; expected the avatar alone")
    rig = rigs[0]
    names = [("Foot.L", "Toe.L"), ("Foot.R", "Toe.R")]
    missing = [n for pair in names for n in pair if n not in rig.pose.bones]
    if missing:
        raise SystemExit(f"error: the armature in {path} has no bones {missing}: keyed_feet measures the built-in avatar")
    out = []
    for frame in range(scene.frame_start, scene.frame_end + 1):
        scene.frame_set(frame)
        m = rig.matrix_world
        out.append([[tuple(m @ rig.pose.bones[n].tail) for n in pair] for pair in names])
    return np.array(out, dtype=np.float64), scene.render.fps / scene.render.fps_base


def measure(points):
    low = points[..., 2].min(axis=2)  # (frames, feet)
    centre = points[..., :2].mean(axis=2)
    step = np.linalg.norm(np.diff(centre, axis=0), axis=-1)  # (frames - 1, feet)
    down = (low[1:] <= DOWN_M) & (low[:-1] <= DOWN_M)
    sliding = down & (step > SLIDE_M_PER_FRAME)
    lowest = low.min(axis=1)
    return {"frames": len(points), "down": int(down.sum()), "sliding": int(sliding.sum()),
            "travel_down_m": float(step[down].sum()), "off_floor": float((lowest > OFF_FLOOR_M).mean()),
            "lowest_p99_cm": float(100 * np.percentile(lowest, 99))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--audio", default=os.path.join(REPO, "assets", "demo", "demo_song.ogg"))
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--styles", default="ballet,pop,salsa")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out-dir", default=None, help="keep the scenes here (default: a temporary folder)")
    args = ap.parse_args(argv)
    if not os.path.isfile(args.audio):
        raise SystemExit(f"error: {args.audio} is not a file: pass --audio SONG")
    import bpy  # the bpy module of .venv

    folder = args.out_dir or tempfile.mkdtemp(prefix="keyed_feet_")
    os.makedirs(folder, exist_ok=True)
    print(f"| style | foot-frames down | sliding | travel while down (m) | frames off the floor (> 1 cm) | lowest foot p99 |")
    print("|---|---|---|---|---|---|")
    for style in args.styles.split(","):
        blend = os.path.join(folder, f"{style}_seed{args.seed}.blend")
        cmd = [sys.executable, os.path.join(HERE, "render_headless.py"), "--audio", args.audio, "--blend", blend,
               "--seconds", str(args.seconds), "--style", style, "--seed", str(args.seed), "--no-pack"]
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"error: setting up the {style} scene failed:\n{done.stderr.strip()[-2000:]}")
        points, fps = foot_points(bpy, blend)
        r = measure(points)
        print(f"| {style} ({r['frames']} frames at {fps:g} fps) | {r['down']} | {r['sliding']} | {r['travel_down_m']:.2f} | "
              f"{100 * r['off_floor']:.1f} % | {r['lowest_p99_cm']:.1f} cm |", flush=True)


if __name__ == "__main__":
    sys.exit(main())
