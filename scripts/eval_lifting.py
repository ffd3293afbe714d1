"""Lifting error on CMU motion capture: project the true 3D BODY_25 joints with a known
camera, normalise to body units like generated poses, lift, and compare.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/eval_lifting.py [--data ../shared/data/cmu]
        [--yaws 0,45] [--max-seconds 20] [--fps 30] [--trials 05_01,60_01,...]
        [--option NAME=VALUE ...] [--quiet]

The default trials are the ones the priors (core.lift.lifting.PRIOR_WEIGHTS) were tuned on;
check generalisation on others, e.g.
    --trials 05_02,05_08,05_14,60_02,60_09,61_06,61_10,18_15,90_30,55_25,55_27,90_31

Reports, against a flat (depth 0) baseline: MPJPE (mm) after aligning the mid-hip per
frame and the scale per clip; the share of limb bones (upper/lower arms and legs) whose
depth order is wrong where it is clear (|dz| > 0.3 bone length); frame-to-frame depth
flips per second (sign changes while |dz| > 0.4 length on both frames)."""

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.data import body25, cmu  # noqa: E402
from core.data import camera as cam  # noqa: E402
from core.data.asf_amc import load_asf_amc  # noqa: E402
from core.lift import lifting  # noqa: E402
from core.skeleton import JOINT_INDEX as J  # noqa: E402

LIMBS = (("RHip", "RKnee"), ("RKnee", "RAnkle"), ("LHip", "LKnee"), ("LKnee", "LAnkle"),
         ("RShoulder", "RElbow"), ("RElbow", "RWrist"), ("LShoulder", "LElbow"), ("LElbow", "LWrist"))


def aligned_mpjpe(pred, truth):
    p = pred - pred[:, 8:9]
    t = truth - truth[:, 8:9]
    scale = (p * t).sum() / max((p * p).sum(), 1e-12)
    return float(np.linalg.norm(scale * p - t, axis=-1).mean())


def limb_dz(joints):
    a = [J[x] for x, _ in LIMBS]
    b = [J[y] for _, y in LIMBS]
    return joints[:, b, 1] - joints[:, a, 1], np.linalg.norm(joints[:, b] - joints[:, a], axis=-1)


def flips_per_second(dz, length, fps):
    deep = np.abs(dz) > 0.4 * length
    flips = (np.sign(dz[1:]) != np.sign(dz[:-1])) & deep[1:] & deep[:-1]
    return flips.sum() / dz.shape[1] / (len(dz) / fps)


def evaluate(truth, fps, yaw, options=None):
    centre = truth[:, 8].mean(axis=0)
    camera = cam.Camera(yaw=np.radians(yaw), distance=6.0, target=(centre[0], centre[1], 1.0))
    image = cam.project(truth, camera)
    torso = np.median(np.linalg.norm(image[:, 1] - image[:, 8], axis=-1))
    poses = (image - image[0, 8]) / torso
    # the truth in the camera's frame: x right, y away from the camera, z up
    right, up, forward = camera.axes()
    truth_c = np.stack([truth @ right, truth @ forward, truth @ up], axis=-1)
    lengths = np.median(lifting.bone_lengths(truth), axis=0)
    start = time.perf_counter()
    lifted = lifting.lift(poses, lengths, fps, lifting.LiftOptions(**{"lock_feet": False, **(options or {})}))
    seconds = time.perf_counter() - start
    flat = np.zeros_like(truth_c)
    flat[..., 0], flat[..., 2] = poses[..., 0], poses[..., 1]
    dz_t, length = limb_dz(truth_c)
    dz_p, _ = limb_dz(lifted.joints)
    clear = np.abs(dz_t) > 0.3 * length
    return {
        "mpjpe": 1000 * aligned_mpjpe(lifted.joints, truth_c),
        "mpjpe_flat": 1000 * aligned_mpjpe(flat, truth_c),
        "wrong_order": float(((np.sign(dz_t) != np.sign(dz_p)) & clear).sum() / max(clear.sum(), 1)),
        "wrong_per_limb": ((np.sign(dz_t) != np.sign(dz_p)) & clear).sum(0) / np.maximum(clear.sum(0), 1),
        "clear_per_limb": clear.sum(0),
        "flips": flips_per_second(dz_p, length, fps),
        "flips_true": flips_per_second(dz_t, length, fps),
        "frames": len(truth), "seconds": seconds,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    default_data = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "..", "shared", "data", "cmu")
    ap.add_argument("--data", default=default_data)
    ap.add_argument("--yaws", default="0,45")
    ap.add_argument("--max-seconds", type=float, default=20.0)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--trials", default="05_01,05_05,05_10,60_01,60_05,61_03,143_35,55_12")
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="override a core.lift.lifting.LiftOptions field, e.g. --option prior=2")
    ap.add_argument("--quiet", action="store_true", help="print only the mean")
    args = ap.parse_args()
    options = {}
    for item in args.option:
        name, _, value = item.partition("=")
        if name not in lifting.LiftOptions.__dataclass_fields__:
            ap.error(f"--option {item}: LiftOptions has no field '{name}'")
        options[name] = type(getattr(lifting.LiftOptions(), name))(value)
    wanted = set(args.trials.split(",")) if args.trials else None
    trials, _ = cmu.find_trials(args.data)
    rows = []
    for trial, style, fps, asf, amc in trials:
        if wanted and trial not in wanted:
            continue
        joints = body25.to_body25(load_asf_amc(asf, amc, fps))
        step = max(1, int(round(fps / args.fps)))
        joints = joints[::step][: int(args.max_seconds * args.fps)]
        for yaw in (float(y) for y in args.yaws.split(",")):
            r = evaluate(joints, fps / step, yaw, options)
            rows.append(r)
            if not args.quiet:
                print(f"{trial:7s} {style:6s} yaw {yaw:4.0f}: MPJPE {r['mpjpe']:6.1f} mm (flat {r['mpjpe_flat']:6.1f}), "
                      f"wrong depth order {100 * r['wrong_order']:5.1f} %, flips/s/limb {r['flips']:.3f} "
                      f"(truth {r['flips_true']:.3f}), {r['frames']} frames in {r['seconds']:.2f} s", flush=True)
    if rows:
        mean = lambda k: float(np.mean([r[k] for r in rows]))
        print(f"MEAN over {len(rows)} clips: MPJPE {mean('mpjpe'):.1f} mm vs flat {mean('mpjpe_flat'):.1f} mm; "
              f"wrong depth order {100 * mean('wrong_order'):.1f} % (flat: no depth order, random signs: 50 %); "
              f"flips/s/limb {mean('flips'):.3f} (truth {mean('flips_true'):.3f})")


if __name__ == "__main__":
    main()
