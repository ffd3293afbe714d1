"""Screen a GAN run's kept epochs on the motion-quality check, as the run writes them:

    .venv/bin/python scripts/screen_run.py RUN_DIR --out SCREEN_DIR [--every 2] [--from E]
        [--seeds 8] [--equaliser-seeds 12] [--watch [--idle-minutes 15]]

For each kept epoch (RUN_DIR/epochs/epN.pt, every --every-th from --from) that SCREEN_DIR does not
hold yet: export it (`python -m core export`), fit its own equaliser (`python -m core train
equaliser`, as every shipped file is), run `scripts/check_motion_quality.py` (held-out reference,
no ST-GCN) and add one line per style to SCREEN_DIR/screens.md; each epoch's weights, report and
JSON stay beside it. Rerun it to go on where it stopped (screens are kept, never redone);
`--watch` goes on looking for new epochs until the run has written none for --idle-minutes.
Keep SCREEN_DIR outside the work tree, beside the run. Every child runs on one thread."""

import argparse
import json
import os
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core.errors import DanceError  # noqa: E402

SETTLED_SECONDS = 30  # a kept epoch is copied after its checkpoint: older than this, it is whole
TABLE_HEAD = ("| epoch | style | kinetic FID / floor | speed | jerk | skating (bound) | linear (ceiling) | "
              "copy median, 5th pct. gen / held-out | body furthest | fails |\n|---|---|---|---|---|---|---|---|---|---|\n")


def kept_epochs(run_dir):
    folder = os.path.join(run_dir, "epochs")
    if not os.path.isdir(folder):
        return []
    names = (n for n in os.listdir(folder) if n.startswith("ep") and n.endswith(".pt") and n[2:-3].isdigit())
    return sorted(int(n[2:-3]) for n in names)


def pending_epochs(run_dir, screen_dir, every, first, now=None):
    """Kept epochs on the --every grid from --from that are whole (a later epoch exists, or the
    file has settled) and not yet screened."""
    now = time.time() if now is None else now
    kept = kept_epochs(run_dir)
    out = []
    for e in kept:
        if e < first or (e - first) % every or os.path.isfile(os.path.join(screen_dir, f"ep{e}.json")):
            continue
        path = os.path.join(run_dir, "epochs", f"ep{e}.pt")
        if e < kept[-1] or now - os.path.getmtime(path) > SETTLED_SECONDS:
            out.append(e)
    return out


def table_rows(epoch, report):
    """screens.md lines of one epoch's check report (check_motion_quality.py --json)."""
    (entry,) = report.values()
    rows = []
    for style, r in sorted(entry["styles"].items()):
        copy = r["copy_check"]
        linear = entry["classifiers"].get("linear", {}).get("generated", {}).get(style)
        ceiling = entry["classifiers"].get("linear", {}).get("real", {}).get(style)
        fails = ", ".join(k for k, ok in r["passes"].items() if not ok) or "none"
        rows.append(
            f"| {epoch} | {style} | {r['kinetic_fid_over_floor']:.2f} | {r['speed']:.2f} | {r['jerk']:.2f} | "
            f"{r['skating_generated']:.3f} ({r['skating_bound']:.3f}) | "
            f"{'-' if linear is None else f'{linear:.2f}'} ({'-' if ceiling is None else f'{ceiling:.2f}'}) | "
            f"{copy['generated_median']:.3f}, {copy['generated_p5']:.3f} / {copy['heldout_median']:.3f}, "
            f"{copy['heldout_p5']:.3f} | {r['body_furthest']} {r['body'][r['body_furthest']]:.2f} | {fails} |\n")
    return rows


def _child(args, log):
    env = dict(os.environ, OMP_NUM_THREADS="1", OMP_WAIT_POLICY="PASSIVE", PYTHONPATH=ROOT)
    with open(log, "a") as out:
        r = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, stdout=out, stderr=subprocess.STDOUT,
                           check=False)
    if r.returncode != 0:
        raise DanceError(f"{' '.join(args[:3])} failed (exit {r.returncode}): see {log}")


def screen_epoch(run_dir, screen_dir, epoch, data, seeds, equaliser_seeds):
    base = os.path.join(screen_dir, f"ep{epoch}")
    log = base + ".log"
    _child(["-m", "core", "export", os.path.join(run_dir, "epochs", f"ep{epoch}.pt"), "--out", base + ".raw.npz"], log)
    _child(["-m", "core", "train", "equaliser", "--weights", base + ".raw.npz", "--data", data, "--out",
            base + ".npz", "--seeds", str(equaliser_seeds)], log)
    os.remove(base + ".raw.npz")
    _child([os.path.join(ROOT, "scripts", "check_motion_quality.py"), "--weights", base + ".npz", "--data", data,
            "--seeds", str(seeds), "--no-stgcn", "--reference", "val", "--json", base + ".json.tmp"], log)
    with open(base + ".json.tmp") as f:
        rows = table_rows(epoch, json.load(f))
    table = os.path.join(screen_dir, "screens.md")
    with open(table, "a") as f:
        if f.tell() == 0:
            f.write(TABLE_HEAD)
        f.writelines(rows)
    os.replace(base + ".json.tmp", base + ".json")  # last: an epoch counts as screened once its rows are in
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="the run folder (its epochs/epN.pt, from --keep-every 1)")
    ap.add_argument("--out", required=True, help="screen folder: screens.md, and each epoch's weights and reports")
    ap.add_argument("--every", type=int, default=2)
    ap.add_argument("--from", dest="first", type=int, default=0, help="first epoch to screen")
    ap.add_argument("--seeds", type=int, default=8, help="dance seeds per style in the check")
    ap.add_argument("--equaliser-seeds", type=int, default=12, help="dance seeds per style the equaliser is fitted on")
    ap.add_argument("--data", default=None, help="the CMU folder (default: the run's own, from its config.json)")
    ap.add_argument("--watch", action="store_true", help="wait for new epochs while the run writes them")
    ap.add_argument("--idle-minutes", type=float, default=15.0)
    args = ap.parse_args(argv)
    if args.every < 1 or args.seeds < 1 or args.equaliser_seeds < 1:
        raise DanceError("--every, --seeds and --equaliser-seeds must be 1 or more")
    config_path = os.path.join(args.run, "config.json")
    started = time.time()
    while args.watch and not os.path.isfile(config_path) and time.time() - started < args.idle_minutes * 60:
        time.sleep(min(10.0, args.idle_minutes * 6))  # a new run writes its config.json once its data is ready
    if not os.path.isfile(config_path):
        raise DanceError(f"{args.run} is not a GAN run folder (no config.json): give the --out of `train gan`")
    with open(config_path) as f:
        data = args.data or json.load(f)["data"]
    os.makedirs(args.out, exist_ok=True)
    last_new = time.time()
    while True:
        pending = pending_epochs(args.run, args.out, args.every, args.first)
        for epoch in pending:
            for row in screen_epoch(args.run, args.out, epoch, data, args.seeds, args.equaliser_seeds):
                print(row, end="", flush=True)
            last_new = time.time()
        if not args.watch:
            return 0
        if not pending:
            if time.time() - last_new > args.idle_minutes * 60:
                print(f"no new epoch for {args.idle_minutes:g} minutes: done", file=sys.stderr)
                return 0
            time.sleep(30)


if __name__ == "__main__":
    import _exit

    _exit.run(main)
