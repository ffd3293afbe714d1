"""Learned vs heuristic lifting on held-out CMU trials, and on generated dances.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/eval_lifting.py [--data /work/shared/data/cmu]
        [--cache ~/runs/lifter/cache] [--weights assets/weights/lifter.npz] [--split val]
        [--views front,yaw+30,yaw-45,ortho] [--methods learned,heuristic] [--trials 05_03,...]
        [--dance /tmp/d.npz ...] [--sheet assets/models/lifter_contact_sheet.png] [--yaw-plot PNG]
        [--option NAME=VALUE ...] [--bench 180] [--json OUT.json]
        [--floor-styles ballet,pop,salsa [--floor-seeds 4] [--floor-seconds 20]] [--no-mocap]

Held-out trials (default: the GAN's validation split, never trained on): each whole trial
at 24 fps, seen by each view (perspective 5 m at 5 deg elevation, yaw 0 / +30 / -45 from
where the dancer faces in its first second, and an orthographic front view), put in body
units like generated poses (core.data.normalise) and lifted by `lift(poses, lengths, fps)`
with the true skeleton's median bone lengths and the default options (feet locked), as the
add-on does. Per style and overall, pooled over trials and views by frames:
MPJPE (mm, root-relative; "scaled": also a per-frame scale, core.metrics), PA-MPJPE (mm),
wrong limb depth order (upper/lower arms and legs whose true depth difference is over 0.2 of
their length, core.metrics.lifting_error.depth_flip_rate), depth flips per limb per second,
bone-length CV, 3D foot skating as the speed of the feet the mocap has planted
(core.lift.quality.planted_foot_speed, torso lengths per second, the mocap's own beside it)
and as core.metrics.feet's skating ratio (its contact test rarely fires on mocap, whose
soles float; the lifted feet stand on z = 0), torso yaw error and jitter (degrees, per
frame; the mocap's own jitter beside it). A second table says how the lifted feet meet the
floor: the share of low heel-or-toe foot-frames that slide (core.metrics.feet.foot_sliding_3d;
the mocap on its own floor), the hip's vertical jerk (the mocap's and its 2D mid-hip's beside
it), frames with no foot within 1 cm of the floor and the lowest foot's 99th percentile.
--floor-styles measures the same on generated dances (--floor-seeds x --floor-seconds per style).

Generated dances (--dance, `python -m core generate` output): torso yaw over the song
(percentiles; share of frames facing the camera), agreement with the facing the 2D shows,
NaN check, bone-length CV, yaw jitter and depth flips, per method. --sheet draws lifted 3D
skeletons, front and side views, for one held-out trial per style (truth grey, learned
blue, heuristic orange) and, with --dance-styles, generated dances per style."""

import argparse
import json
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.data.camera import Camera  # noqa: E402
from core.lift import lifting, quality, views  # noqa: E402
from core.lift.mocap import load_mocap  # noqa: E402
from core.metrics.feet import foot_skating_3d, foot_sliding_3d  # noqa: E402
from core.metrics.lifting_error import depth_flip_rate, mpjpe, pa_mpjpe  # noqa: E402
from core.metrics.smoothness import bone_length_cv  # noqa: E402
from core.skeleton import EDGES, MID_HIP  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# name -> (kind, yaw from the dancer's facing (deg), elevation (deg), distance (m))
EVAL_VIEWS = {
    "front": ("gan", 0.0, 5.0, 5.0),
    "yaw+30": ("gan", 30.0, 5.0, 5.0),
    "yaw-45": ("gan", -45.0, 5.0, 5.0),
    "ortho": ("orthographic", 0.0, 0.0, 10.0),
}
METRICS = ("mpjpe_mm", "mpjpe_scaled_mm", "pa_mpjpe_mm", "wrong_depth_order", "flips_per_s", "bone_cv",
           "planted_speed", "foot_skating", "yaw_error_deg", "yaw_jitter_deg", "foot_pitch_deg",
           "foot_sliding", "low_foot_travel", "hip_height_jerk", "off_floor", "off_floor_p99_cm")
TRUTH_METRICS = ("planted_speed", "foot_skating", "yaw_jitter_deg", "flips_per_s", "bone_cv", "foot_pitch_deg",
                 "foot_sliding", "low_foot_travel", "hip_height_jerk", "root_2d_jerk")
SLIDING_BANDS = (0.05, 0.12)  # torso lengths: core.metrics' contact band, and one above the step's arcs


def eval_view(name, joints):
    kind, yaw, elevation, distance = EVAL_VIEWS[name]
    head = joints[: max(1, int(24))]
    centre = joints[:, MID_HIP].mean(axis=0)
    camera = Camera(yaw=views.dancer_facing(head) + np.radians(yaw), elevation=np.radians(elevation),
                    distance=distance, target=(float(centre[0]), float(centre[1]), 1.2))
    return views.View(kind=kind, camera=camera, mirror=False)


def lift_with(method, poses, lengths, fps, options, weights):
    opts = lifting.LiftOptions(method=method, weights=weights, **options)
    start = time.perf_counter()
    lifted = lifting.lift(poses, lengths, fps, opts)
    return lifted, time.perf_counter() - start


def measure(pred, truth, fps, planted):
    p1 = np.linalg.norm((pred - pred[:, MID_HIP:MID_HIP + 1]) - (truth - truth[:, MID_HIP:MID_HIP + 1]), axis=-1)
    return {
        "mpjpe_mm": 1000 * float(p1.mean()),
        "mpjpe_scaled_mm": 1000 * mpjpe(pred, truth),
        "pa_mpjpe_mm": 1000 * pa_mpjpe(pred, truth),
        "wrong_depth_order": depth_flip_rate(pred, truth),
        "flips_per_s": quality.depth_flips_per_second(pred, fps),
        "bone_cv": bone_length_cv(pred),
        "planted_speed": quality.planted_foot_speed(pred, planted, fps),
        "foot_skating": foot_skating_3d(pred, fps)["ratio"],
        "yaw_error_deg": quality.yaw_error(pred, truth),
        "yaw_jitter_deg": quality.yaw_jitter(pred),
        "foot_pitch_deg": float(np.median(quality.foot_pitch(pred))),
        **floor_measures(pred, fps),
    }


def floor_measures(joints, fps):
    """How a lifted dancer meets the floor (z = 0): the share of low heel-or-toe foot-frames that
    slide (core.metrics.feet.foot_sliding_3d) and how far the low feet travel a second, the hip's
    vertical jerk (torso lengths / s^3), the share of frames with no foot within 1 cm of the floor
    and the lowest foot's 99th percentile."""
    found = foot_sliding_3d(joints, fps)
    share, p99 = quality.off_floor(joints)
    return {"foot_sliding": found["ratio"], "foot_sliding_contacts": found["contact_frames"],
            "low_foot_travel": per_second(found["travel"], joints, fps),
            "hip_height_jerk": quality.hip_height_jerk(joints, fps), "off_floor": share, "off_floor_p99_cm": 100 * p99}


def sliding(joints, fps, height=SLIDING_BANDS[0], key="foot_sliding", ground=0.0):
    found = foot_sliding_3d(joints, fps, height=height, ground=ground)
    return {key: found["ratio"], key + "_contacts": found["contact_frames"]}


def per_second(amount, joints, fps):
    """`amount` over the sequence's duration. Low-foot travel (foot_sliding_3d's "travel", torso
    lengths the down feet moved) per second: unlike the sliding share it cannot fall by a foot
    held still and then rushed (a lock that cannot reach)."""
    return amount / ((len(joints) - 1) / fps) if len(joints) > 1 else 0.0


def truth_measures(truth, fps, planted, poses):
    return {"planted_speed": quality.planted_foot_speed(truth, planted, fps),
            "foot_skating": foot_skating_3d(truth, fps, ground="auto")["ratio"],
            "yaw_jitter_deg": quality.yaw_jitter(truth), "flips_per_s": quality.depth_flips_per_second(truth, fps),
            "bone_cv": bone_length_cv(truth), "foot_pitch_deg": float(np.median(quality.foot_pitch(truth))),
            # the capture on its own floor (its markers float), and its 2D mid-hip's bob in the view
            **sliding(truth, fps, ground="auto"),
            "low_foot_travel": per_second(foot_sliding_3d(quality.on_own_floor(truth), fps)["travel"], truth, fps),
            "hip_height_jerk": quality.hip_height_jerk(truth, fps),
            "root_2d_jerk": quality.height_jerk(poses[:, MID_HIP, 1], fps)}


# what a pooled figure is weighted by, where not by frames: a ratio by its own denominator
WEIGHTED_BY = {"planted_speed": "planted", "foot_sliding": "foot_sliding_contacts",
               "foot_sliding_wide": "foot_sliding_wide_contacts"}


def pooled(rows, keys):
    """Frame-weighted means (planted-foot speeds weighted by planted frames, sliding shares by
    low foot-frames; nan skipped)."""
    out = {}
    for k in keys:
        values = np.array([r[k] for r in rows], dtype=np.float64)
        weights = np.array([r[WEIGHTED_BY.get(k, "frames")] for r in rows], dtype=np.float64)
        keep = np.isfinite(values) & (weights > 0)
        out[k] = float(np.average(values[keep], weights=weights[keep])) if keep.any() else float("nan")
    return out


def evaluate_mocap(args, options):
    mocap = load_mocap(args.data, args.cache)
    indices = mocap.split(args.split)
    if args.trials:
        wanted = set(args.trials.split(","))
        indices = [i for i in range(len(mocap.trials)) if mocap.trials[i] in wanted]
    methods = args.methods.split(",")
    rows, seconds = [], {m: 0.0 for m in methods}
    examples = {}
    for i in indices:
        joints = mocap.sequences[i].astype(np.float64)
        for view_name in args.views.split(","):
            image, truth = views.render(joints, eval_view(view_name, joints))
            poses = views.body_units(image)
            lengths = np.median(lifting.bone_lengths(truth), axis=0)
            planted = quality.planted_feet(truth, mocap.fps)
            row = {"trial": mocap.trials[i], "style": mocap.styles[i], "view": view_name, "frames": len(truth),
                   "planted": int(planted.sum()), "truth": truth_measures(truth, mocap.fps, planted, poses)}
            example = {"trial": mocap.trials[i], "truth": truth}
            # a level orthographic view is no camera looking down: nothing to take out
            view_options = {**options, "camera": "level"} if EVAL_VIEWS[view_name][0] == "orthographic" else options
            for method in methods:
                lifted, took = lift_with(method, poses, lengths, mocap.fps, view_options, args.weights)
                seconds[method] += took
                row[method] = measure(lifted.joints, truth, mocap.fps, planted)
                example[method] = lifted.joints
            # the sheet shows each style's longest held-out trial, seen from the front
            style = mocap.styles[i]
            if view_name == "front" and len(truth) > len(examples.get(style, {}).get("truth", ())):
                examples[style] = example
            rows.append(row)
            if not args.quiet:
                text = "  ".join(f"{m} MPJPE {row[m]['mpjpe_mm']:5.1f} PA {row[m]['pa_mpjpe_mm']:5.1f} "
                                 f"order {100 * row[m]['wrong_depth_order']:4.1f}%" for m in methods)
                print(f"{row['trial']:7s} {row['style']:6s} {view_name:7s} {row['frames']:5d} fr  {text}", flush=True)
    summary = {}
    for group in sorted({r["style"] for r in rows}) + ["all"]:
        sel = [r for r in rows if group in ("all", r["style"])]
        summary[group] = {"frames": int(sum(r["frames"] for r in sel)),
                          "truth": pooled([{**r["truth"], "frames": r["frames"], "planted": r["planted"]} for r in sel],
                                          TRUTH_METRICS)}
        for m in methods:
            summary[group][m] = pooled([{**r[m], "frames": r["frames"], "planted": r["planted"]} for r in sel], METRICS)
    frames = sum(r["frames"] for r in rows)
    speed = {m: {"seconds": round(s, 3), "frames": frames} for m, s in seconds.items()}
    return rows, summary, speed, examples


def print_header(header):
    print("\n| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))


def print_summary(summary, methods):
    header = ("group", "method", "MPJPE", "scaled", "PA-MPJPE", "wrong order", "flips/s", "bone CV",
              "planted foot speed", "foot skate", "yaw err", "yaw jitter", "foot pitch")
    print_header(header)
    for group, s in summary.items():
        for m in methods:
            r = s[m]
            print(f"| {group} ({s['frames']} fr) | {m} | {r['mpjpe_mm']:.1f} | {r['mpjpe_scaled_mm']:.1f} | "
                  f"{r['pa_mpjpe_mm']:.1f} | {100 * r['wrong_depth_order']:.1f} % | {r['flips_per_s']:.4f} | "
                  f"{r['bone_cv']:.1e} | {r['planted_speed']:.3f} | {r['foot_skating']:.3f} | {r['yaw_error_deg']:.1f} | "
                  f"{r['yaw_jitter_deg']:.2f} | {r['foot_pitch_deg']:.1f} |")
        t = s["truth"]
        print(f"| {group} | mocap | - | - | - | - | {t['flips_per_s']:.4f} | {t['bone_cv']:.1e} | "
              f"{t['planted_speed']:.3f} | {t['foot_skating']:.3f} | - | {t['yaw_jitter_deg']:.2f} | "
              f"{t['foot_pitch_deg']:.1f} |")
    header = ("group", "method", "foot sliding", "low-foot travel", "hip height jerk", "frames off the floor (> 1 cm)",
              "lowest foot p99")
    print("\nOn the floor (sliding: low heel-or-toe foot-frames that slide; jerk: torso lengths / s^3; the mocap on "
          "its own floor, the 2D mid-hip's jerk in brackets)")
    print_header(header)
    for group, s in summary.items():
        for m in methods:
            r = s[m]
            print(f"| {group} | {m} | {r['foot_sliding']:.3f} | {r['low_foot_travel']:.3f} | {r['hip_height_jerk']:.0f} | "
                  f"{100 * r['off_floor']:.1f} % | {r['off_floor_p99_cm']:.1f} cm |")
        t = s["truth"]
        # no off-floor figure for the capture: its markers hold the soles 1-8 cm over its lowest 5 % on most frames
        print(f"| {group} | mocap | {t['foot_sliding']:.3f} | {t['low_foot_travel']:.3f} | {t['hip_height_jerk']:.0f} "
              f"({t['root_2d_jerk']:.0f}) | - | - |")


def evaluate_dance(path, methods, options, weights):
    with np.load(path, allow_pickle=False) as data:
        poses = data["poses"].astype(np.float64)
        fps = float(data["fps"])
    lengths = lifting.bone_lengths(lifting.DEFAULT_REST_JOINTS)
    out = {"file": path, "frames": len(poses), "fps": fps}
    for m in methods:
        lifted, took = lift_with(m, poses, lengths, fps, options, weights)
        yaw = quality.torso_yaw(lifted.joints)
        out[m] = {
            "finite": bool(np.isfinite(lifted.joints).all()),
            "yaw_percentiles_deg": [round(float(v), 1) for v in np.percentile(yaw, [5, 25, 50, 75, 95])],
            "facing_camera": float((np.abs(yaw) < 90).mean()),
            "within_60_deg": float((np.abs(yaw) < 60).mean()),
            "agrees_with_2d": quality.facing_agreement(poses, lifted.joints),
            "yaw_jitter_deg": quality.yaw_jitter(lifted.joints),
            "flips_per_s": quality.depth_flips_per_second(lifted.joints, fps),
            "bone_cv": bone_length_cv(lifted.joints),
            "foot_pitch_deg": float(np.median(quality.foot_pitch(lifted.joints))),
            "seconds": round(took, 3),
        }
        out[m]["joints"] = lifted.joints
    seen = quality.facing_in_2d(poses)
    out["2d_front"], out["2d_back"] = float((seen > 0).mean()), float((seen < 0).mean())
    return out, poses


def print_dance(result, methods):
    print(f"\n{result['file']}: {result['frames']} frames at {result['fps']:g} fps; the 2D shows the front in "
          f"{100 * result['2d_front']:.0f} % of frames, the back in {100 * result['2d_back']:.0f} %")
    for m in methods:
        r = result[m]
        print(f"  {m:9s}: torso yaw 5/25/50/75/95 % {r['yaw_percentiles_deg']} deg, faces the camera "
              f"{100 * r['facing_camera']:.0f} % (within 60 deg {100 * r['within_60_deg']:.0f} %), agrees with the 2D "
              f"{100 * r['agrees_with_2d']:.1f} %, yaw jitter {r['yaw_jitter_deg']:.2f} deg/frame, flips/s "
              f"{r['flips_per_s']:.4f}, bone CV {r['bone_cv']:.1e}, feet {r['foot_pitch_deg']:.1f} deg below level "
              f"(median), finite {r['finite']}, {r['seconds']:.2f} s")


# ---------------------------------------------------------------- contact sheet

def _draw(ax, joints, axes, style, **kw):
    for a, b in EDGES:
        ax.plot(joints[[a, b], axes[0]], joints[[a, b], axes[1]], style, **kw)


def contact_sheet(path, examples, methods, generated=None, frames_per_row=6):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"learned": "tab:blue", "heuristic": "tab:orange"}
    rows = []
    for style, ex in sorted(examples.items()):
        rows += [(f"{style} {ex['trial']} (held out), front", ex, (0, 2)), (f"{style} {ex['trial']}, side", ex, (1, 2))]
    for style, gen in sorted((generated or {}).items()):
        rows += [(f"generated {style}, front", gen, (0, 2)), (f"generated {style}, side", gen, (1, 2))]
    fig, grid = plt.subplots(len(rows), frames_per_row, figsize=(2.0 * frames_per_row, 2.4 * len(rows)), squeeze=False)
    for r, (title, ex, axes) in enumerate(rows):
        n = len(ex[methods[0]])
        picks = np.linspace(0.1 * n, 0.9 * n, frames_per_row).astype(int)
        for c, t in enumerate(picks):
            ax = grid[r, c]
            centre = ex[methods[0]][t, MID_HIP]
            if "truth" in ex:
                truth = ex["truth"][t] - ex["truth"][t, MID_HIP] + centre
                truth = truth - np.array([0, 0, truth[:, 2].min() - ex[methods[0]][t, :, 2].min()])
                _draw(ax, truth, axes, "-", color="0.6", lw=3, alpha=0.7)
            for m in methods:
                _draw(ax, ex[m][t], axes, "-" if m == "learned" else "--", color=colours.get(m, "k"), lw=1.3)
            ax.set_aspect("equal")
            ax.set_xlim(centre[axes[0]] - 1.0, centre[axes[0]] + 1.0)
            ax.set_ylim(-0.1, 1.95)
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_ylabel(title, fontsize=7)
            ax.set_title(f"frame {t}", fontsize=7)
    fig.suptitle("Lifted 3D skeletons: mocap truth grey, learned blue, heuristic orange dashed "
                 "(front: X-Z seen from the camera; side: Y-Z, the camera on the left)", fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=90)
    print(f"wrote {path}")


def yaw_plot(path, result, poses, methods):
    """Torso yaw over a generated dance, per method, with the frames whose 2D shows the back."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.arange(result["frames"]) / result["fps"]
    fig, ax = plt.subplots(figsize=(10, 3))
    back = quality.facing_in_2d(poses) < 0
    ax.fill_between(t, -180, 180, where=back, color="0.85", step="mid", label="2D shows the back")
    for m, colour in zip(methods, ("tab:blue", "tab:orange")):
        ax.plot(t, quality.torso_yaw(result[m]["joints"]), color=colour, lw=1, label=m)
    ax.set_ylim(-180, 180)
    ax.set_yticks([-180, -90, 0, 90, 180])
    ax.set_xlabel("seconds")
    ax.set_ylabel("torso yaw (deg, 0 = camera)")
    ax.set_title(f"{os.path.basename(result['file'])}: lifted torso yaw", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    print(f"wrote {path}")


def generated_by_style(styles, seconds, seed, methods, options, weights):
    from core.cli.generate import load_generator
    from core.motion.generate import generate_dance
    from core.music.timeline import Segment

    runtime = load_generator()
    out = {}
    lengths = lifting.bone_lengths(lifting.DEFAULT_REST_JOINTS)
    for style in styles:
        dance = generate_dance(runtime, seconds, seed, [Segment(0.0, seconds, style)])
        out[style] = {m: lift_with(m, dance.poses, lengths, dance.fps, options, weights)[0].joints for m in methods}
    return out


def generated_floor(styles, seeds, seconds, methods, options, weights):
    """floor_measures of generated dances lifted whole (the shipped generator, `seconds` per
    style and seed, no music: one style throughout), pooled by frames over seeds per style; with
    the sliding at the wider band and the 2D mid-hip's jerk beside the lifted hip's."""
    from core.cli.generate import load_generator
    from core.motion.generate import generate_dance
    from core.music.timeline import Segment

    runtime = load_generator()
    lengths = lifting.bone_lengths(lifting.DEFAULT_REST_JOINTS)
    out = {}
    for style in styles:
        rows = []
        for seed in range(seeds):
            dance = generate_dance(runtime, seconds, seed, [Segment(0.0, seconds, style)])
            row = {"frames": len(dance.poses), "root_2d_jerk": quality.height_jerk(dance.poses[:, MID_HIP, 1], dance.fps)}
            for m in methods:
                joints = lift_with(m, dance.poses, lengths, dance.fps, options, weights)[0].joints
                row[m] = {**floor_measures(joints, dance.fps),
                          **sliding(joints, dance.fps, SLIDING_BANDS[1], "foot_sliding_wide")}
            rows.append(row)
        out[style] = {"frames": sum(r["frames"] for r in rows), "seeds": seeds,
                      "root_2d_jerk": pooled(rows, ("root_2d_jerk",))["root_2d_jerk"]}
        for m in methods:
            out[style][m] = pooled([{**r[m], "frames": r["frames"]} for r in rows],
                                   ("foot_sliding", "foot_sliding_wide", "low_foot_travel", "hip_height_jerk", "off_floor",
                                    "off_floor_p99_cm"))
            for key in ("foot_sliding_contacts", "foot_sliding_wide_contacts"):
                out[style][m][key] = int(sum(r[m][key] for r in rows))
    return out


def print_generated_floor(result, methods, seconds):
    print(f"\nGenerated dances on the floor ({seconds:g} s per style and seed, lifted whole; sliding at the "
          f"{SLIDING_BANDS[0]} and {SLIDING_BANDS[1]} torso-length bands; jerk in torso lengths / s^3)")
    header = ("style", "method", "foot sliding", f"sliding, {SLIDING_BANDS[1]} band", "low-foot travel",
              "hip height jerk (2D mid-hip)",
              "frames off the floor (> 1 cm)", "lowest foot p99")
    print_header(header)
    for style, s in result.items():
        for m in methods:
            r = s[m]
            print(f"| {style} ({s['seeds']} seeds) | {m} | {r['foot_sliding']:.3f} | {r['foot_sliding_wide']:.3f} | "
                  f"{r['low_foot_travel']:.3f} | "
                  f"{r['hip_height_jerk']:.0f} ({s['root_2d_jerk']:.0f}) | {100 * r['off_floor']:.1f} % | "
                  f"{r['off_floor_p99_cm']:.1f} cm |")


def benchmark(seconds, methods, options, weights, repeats=5):
    """Median wall time of lifting a generated `seconds`-long dance (24 fps, shipped
    generator, seed 0), the weights already loaded (the add-on keeps them)."""
    from core.cli.generate import load_generator
    from core.motion.generate import generate_dance
    from core.music.timeline import Segment

    dance = generate_dance(load_generator(), seconds, 0, [Segment(0.0, seconds, "salsa")])
    lengths = lifting.bone_lengths(lifting.DEFAULT_REST_JOINTS)
    print(f"\nbenchmark: a {seconds:g} s generated dance, {len(dance.poses)} frames at {dance.fps:g} fps, "
          f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}")
    out = {}
    for m in methods:
        lift_with(m, dance.poses[:100], lengths, dance.fps, options, weights)  # load the weights once
        times = sorted(lift_with(m, dance.poses, lengths, dance.fps, options, weights)[1] for _ in range(repeats))
        out[m] = {"median_s": round(times[len(times) // 2], 3), "min_s": round(times[0], 3)}
        print(f"  {m:9s}: median {out[m]['median_s']:.3f} s, best {out[m]['min_s']:.3f} s of {repeats}")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default="/work/shared/data/cmu")
    ap.add_argument("--cache", default=os.path.expanduser("~/runs/lifter/cache"))
    ap.add_argument("--weights", default=None, help="learned lifter .npz (default the shipped one)")
    ap.add_argument("--split", default="val", choices=("val", "train"))
    ap.add_argument("--trials", default=None, help="comma-separated trials instead of the split")
    ap.add_argument("--views", default=",".join(EVAL_VIEWS))
    ap.add_argument("--methods", default="learned,heuristic")
    ap.add_argument("--dance", action="append", default=[], help="a generated dance .npz to lift too")
    ap.add_argument("--no-mocap", action="store_true", help="only the generated dances")
    ap.add_argument("--sheet", default=None, help="write a contact sheet PNG")
    ap.add_argument("--yaw-plot", default=None, help="write a PNG of the first --dance's torso yaw over time")
    ap.add_argument("--dance-styles", default=None, help="for the sheet: generate 20 s per style (comma-separated)")
    ap.add_argument("--floor-styles", default=None,
                    help="also generate these styles (comma-separated) and measure how the lifted feet meet the floor")
    ap.add_argument("--floor-seeds", type=int, default=4, help="seeds per style for --floor-styles (default 4)")
    ap.add_argument("--floor-seconds", type=float, default=20.0, help="seconds per dance for --floor-styles")
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="override a core.lift.lifting.LiftOptions field, e.g. --option direction_smoothing=0")
    ap.add_argument("--bench", type=float, default=None, metavar="SECONDS",
                    help="also time lifting a generated dance this long (e.g. 180)")
    ap.add_argument("--json", default=None, help="write all figures as JSON")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    for name in args.views.split(","):
        if name not in EVAL_VIEWS:
            ap.error(f"--views: unknown view '{name}' (known: {', '.join(EVAL_VIEWS)})")
    methods = args.methods.split(",")
    options = {}
    for item in args.option:
        name, _, value = item.partition("=")
        if name not in lifting.LiftOptions.__dataclass_fields__ or name in ("method", "weights"):
            ap.error(f"--option {item}: LiftOptions has no numeric field '{name}'")
        default = getattr(lifting.LiftOptions(), name)
        if isinstance(default, bool):
            options[name] = value.lower() in ("1", "true", "yes")
        else:
            options[name] = float(value) if default is None else type(default)(value)
    report = {"options": options, "methods": methods}
    examples = {}
    if not args.no_mocap:
        rows, summary, speed, examples = evaluate_mocap(args, options)
        print_summary(summary, methods)
        for m, s in speed.items():
            print(f"{m}: {s['frames']} frames lifted in {s['seconds']:.2f} s")
        report.update({"rows": rows, "summary": summary, "speed": speed})
    dances = []
    for k, path in enumerate(args.dance):
        result, poses = evaluate_dance(path, methods, options, args.weights)
        print_dance(result, methods)
        if args.yaw_plot and k == 0:
            yaw_plot(args.yaw_plot, result, poses, methods)
        dances.append({k: v if not isinstance(v, dict) else {kk: vv for kk, vv in v.items() if kk != "joints"}
                       for k, v in result.items()})
    report["dances"] = dances
    if args.floor_styles:
        report["generated_floor"] = generated_floor(args.floor_styles.split(","), args.floor_seeds, args.floor_seconds,
                                                    methods, options, args.weights)
        print_generated_floor(report["generated_floor"], methods, args.floor_seconds)
    if args.bench:
        report["benchmark"] = benchmark(args.bench, methods, options, args.weights)
    if args.sheet:
        generated = None
        if args.dance_styles:
            generated = generated_by_style(args.dance_styles.split(","), 20.0, 0, methods, options, args.weights)
        contact_sheet(args.sheet, examples, methods, generated)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=1)


if __name__ == "__main__":
    main()
