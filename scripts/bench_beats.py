"""Dance on the beat: how often the generated dance's motion beats land on the music's
beats with and without `--beat-sync`, what the sync costs in motion quality and time, and
how well the beat tracker finds tempo, beats and meter.

    .venv/bin/python scripts/bench_beats.py [--seeds 8] [--seconds 20] [--weights W]
        [--real DIR] [--cmu DIR] [--json OUT.json]

Songs: four synthetic ones with a known grid (scripts/_beat_songs.py: 120 BPM 4/4 groove,
90 BPM 3/4 waltz, 180 BPM clave, 100 -> 130 BPM), and the first `--seconds` of the real
validation recordings with the hand-checked annotations in tests/data/beats/. For every
song, style and seed the dance is generated the way `python -m core generate` does it
(beats from core.music.beats.track on the audio), once with the sync off and once on.

On-beat share: motion beats (core.metrics.beats.motion_beats) within +-1 frame of a
reference beat, over the motion beats inside the beats' span; chance: the same share
against the reference beats shifted by half a beat. Quality (pooled over all dances):
mean joint speed, mean jerk, 2D foot skating, kinetic FID against real CMU windows.
Prints Markdown tables; figures, not pass/fail."""

import argparse
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, HERE)

import _beat_songs as songs  # noqa: E402
from core.metrics import beats as mb  # noqa: E402
from core.metrics.feet import foot_skating_2d  # noqa: E402
from core.metrics.kinetic import kinetic_features, kinetic_fid  # noqa: E402
from core.metrics.normalise import windows as cut_windows  # noqa: E402
from core.metrics.smoothness import mean_jerk  # noqa: E402
from core.motion.beat_sync import sync_poses  # noqa: E402
from core.motion.generate import generate_dance  # noqa: E402
from core.motion.runtime import GeneratorRuntime  # noqa: E402
from core.music import beats as tracker  # noqa: E402
from core.music import tempo  # noqa: E402
from core.music.decode import decode_audio  # noqa: E402
from core.music.timeline import single_style  # noqa: E402
from core.paths import DEFAULT_GENERATOR  # noqa: E402

RATE = 16000
FPS = 24.0
SHARED = os.path.join(os.path.dirname(ROOT), "shared", "data")
ANNOTATIONS = os.path.join(ROOT, "tests", "data", "beats")


def in_span(motion, reference):
    """Motion beats inside the reference beats' span (half a beat either side)."""
    if len(reference) < 2:
        return motion[:0]
    lo = reference[0] - 0.5 * (reference[1] - reference[0])
    hi = reference[-1] + 0.5 * (reference[-1] - reference[-2])
    return motion[(motion >= lo) & (motion <= hi)]


def shares(poses, reference):
    motion = in_span(mb.motion_beats(poses, FPS), reference)
    return (mb.on_beat_share(motion, reference, FPS), mb.on_beat_share(motion, mb.half_beat_shifted(reference), FPS),
            len(motion))


def f_measure(estimated, reference, tolerance=0.07):
    est, ref = np.asarray(estimated), np.asarray(reference)
    if len(est) == 0 or len(ref) == 0:
        return 0.0
    precision = np.mean(np.abs(est[:, None] - ref[None]).min(axis=1) <= tolerance)
    recall = np.mean(np.abs(ref[:, None] - est[None]).min(axis=1) <= tolerance)
    return 0.0 if precision + recall == 0 else float(2 * precision * recall / (precision + recall))


def tempo_ok(found, true, octaves=False):
    factors = (1.0, 2.0, 0.5, 3.0, 1.0 / 3.0) if octaves else (1.0,)
    return any(abs(found - true * f) <= 0.04 * true * f for f in factors)


def fixed_tempo_tracker(samples, rate):
    """The tracker before issue 17 (one tempo, prior at 120 BPM), for comparison."""
    env, fps = tempo.onset_envelope(samples, rate)
    bpm, _ = tempo.tempo_from_envelope(env, fps)
    return bpm, tempo.track_beats(env, fps, bpm) / fps


def real_songs(folder, seconds):
    with open(os.path.join(ANNOTATIONS, "decisions.json")) as f:
        decisions = json.load(f)
    out = []
    for name, d in decisions.items():
        path = os.path.join(folder, d["folder"], name + ".flac")
        ann = os.path.join(ANNOTATIONS, name + ".beats")
        if d.get("beats") is False or not os.path.isfile(path) or not os.path.isfile(ann):
            continue
        samples, rate = decode_audio(path, RATE)
        samples = samples[:int(seconds * rate)]
        ref = np.loadtxt(ann, comments="#", ndmin=1)
        group = "GTZAN classical" if "classical" in name else "ballroom" if "ballroom" in name else "GTZAN pop/disco"
        out.append({"name": name, "group": group, "samples": samples, "beats": ref[ref < seconds - 0.05],
                    "all_beats": ref})
    return out


def tempo_report(real, args):
    rows = []
    for bpm in (60, 80, 95, 110, 128, 150, 175, 190, 210):
        for meter in (3, 4):
            x, truth = click(bpm, 20.0, meter)
            song = tracker.track(x, RATE)
            old_bpm, old_beats = fixed_tempo_tracker(x, RATE)
            rows.append({"kind": "click", "name": f"click {bpm} BPM {meter}/4", "true": bpm, "found": song.tempo_bpm,
                         "old": old_bpm, "meter_ok": song.meter == meter, "f": f_measure(song.beat_times, truth),
                         "f_old": f_measure(old_beats, truth)})
    for name, make in songs.SONGS.items():
        x, truth, down = make(args.seconds, 0)
        song = tracker.track(x, RATE)
        old_bpm, old_beats = fixed_tempo_tracker(x, RATE)
        true_bpm = 60.0 / np.median(np.diff(truth))
        meter = 3 if "3/4" in name else 4
        hits = [np.min(np.abs(song.beat_times - d)) < 0.07 for d in down] if len(song.beat_times) else [False]
        down_ok = np.mean([np.min(np.abs(song.downbeats - d)) < 0.07 for d in down]) if len(song.downbeats) else 0.0
        rows.append({"kind": "synthetic", "name": name, "true": true_bpm, "found": song.tempo_bpm, "old": old_bpm,
                     "meter_ok": song.meter == meter, "f": f_measure(song.beat_times, truth),
                     "f_old": f_measure(old_beats, truth), "downbeats": float(down_ok), "beat_hits": float(np.mean(hits))})
    for r in real:
        x = r["samples"]
        song = tracker.track(x, RATE)
        old_bpm, old_beats = fixed_tempo_tracker(x, RATE)
        true_bpm = 60.0 / np.median(np.diff(r["beats"]))
        rows.append({"kind": r["group"], "name": r["name"], "true": true_bpm, "found": song.tempo_bpm, "old": old_bpm,
                     "meter_ok": None, "f": f_measure(song.beat_times, r["beats"]),
                     "f_old": f_measure(old_beats, r["beats"])})
    return rows


def click(bpm, seconds, meter):
    rng = np.random.default_rng(0)
    x = rng.normal(0, 0.003, int(seconds * RATE)).astype(np.float32)
    t = np.arange(int(0.02 * RATE)) / RATE
    times = np.arange(0.5, seconds - 0.1, 60.0 / bpm)
    for k, b in enumerate(times):
        i = int(b * RATE)
        down = k % meter == 0
        seg = (1.0 if down else 0.4) * np.sin(2 * np.pi * (1500 if down else 800) * t) * np.exp(-t * 200)
        x[i:i + len(seg)] += seg[:len(x) - i].astype(np.float32)
    return x, times


def dance_block(runtime, name, samples, reference, seeds, seconds, progress):
    duration = len(samples) / float(RATE)
    found = tracker.track(samples, RATE)
    rows, dances = [], {"off": [], "on": []}
    for style in runtime.style_names:
        for seed in range(seeds):
            seg = single_style(duration, style)
            off = generate_dance(runtime, duration, seed, seg, fps=FPS, beats=found, beat_sync=False)
            on = generate_dance(runtime, duration, seed, seg, fps=FPS, beats=found, beat_sync=True)
            s_off, c_off, n_off = shares(off.poses, reference)
            s_on, c_on, n_on = shares(on.poses, reference)
            rep = on.sync
            rows.append({"song": name, "style": style, "seed": seed, "off": s_off, "off_chance": c_off, "on": s_on,
                         "on_chance": c_on, "motion_beats_off": n_off, "motion_beats_on": n_on,
                         "assigned": rep.assigned if rep else 0, "levels": rep.levels if rep else [],
                         "rate": list(rep.rate_range) if rep else [1.0, 1.0],
                         "rate_step": rep.max_rate_step if rep else 0.0})
            dances["off"].append((style, off.poses))
            dances["on"].append((style, on.poses))
    progress(f"{name}: tracked {found.tempo_bpm:.1f} BPM {found.meter}/4, on-beat "
             f"{np.mean([r['off'] for r in rows]):.2f} -> {np.mean([r['on'] for r in rows]):.2f}")
    return rows, dances


def quality(dances, real):
    names = sorted({s for s, _ in dances})
    out = {}
    poses = [p for _, p in dances]
    speed = float(np.mean([mb.joint_speed(p, FPS).mean() for p in poses]))
    jerk = float(np.mean([mean_jerk(p, FPS) for p in poses]))
    skate = [foot_skating_2d(p, FPS) for p in poses]
    contact = sum(s["contact_frames"] for s in skate)
    skating = float(sum(s["skating_frames"] for s in skate) / contact) if contact else 0.0
    out.update(speed=speed, jerk=jerk, foot_skating_2d=skating)
    if real is not None:
        kr = np.stack([kinetic_features(w, FPS) for w in real["windows"]])
        gen_w, gen_s = [], []
        for style, p in dances:
            w = cut_windows(p, 64, 32)
            gen_w += list(w)
            gen_s += [style] * len(w)
        kg = np.stack([kinetic_features(w, FPS) for w in gen_w])
        out["kinetic_fid"] = float(kinetic_fid(kr, kg))
        per = {}
        for name in names:
            if name in real["style_names"]:
                rs = real["styles"] == real["style_names"].index(name)
                gs = np.array(gen_s) == name
                per[name] = float(kinetic_fid(kr[rs], kg[gs]))
        out["kinetic_fid_per_style"] = per
    return out


def timing(runtime, progress):
    """Seconds for a 3-minute song: beat tracking, and the sync inside generate_dance."""
    x, _, _ = songs.groove(120.0, 180.0, seed=3)
    t_track = []
    for _ in range(3):
        t0 = time.perf_counter()
        found = tracker.track(x, RATE)
        t_track.append(time.perf_counter() - t0)
    seg = single_style(180.0, "pop")
    base = generate_dance(runtime, 180.0, 0, seg, fps=FPS, beats=found, beat_sync=False)
    t_off, t_on = [], []
    for _ in range(3):
        t0 = time.perf_counter()
        generate_dance(runtime, 180.0, 0, seg, fps=FPS, beats=found, beat_sync=False)
        t_off.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        generate_dance(runtime, 180.0, 0, seg, fps=FPS, beats=found, beat_sync=True)
        t_on.append(time.perf_counter() - t0)
    t_sync = []
    for _ in range(3):
        t0 = time.perf_counter()
        sync_poses(base.poses, FPS, len(base.poses), FPS, 180.0, found.beat_times, meter=found.meter,
                   downbeats=found.downbeats)
        t_sync.append(time.perf_counter() - t0)
    out = {"track": float(np.median(t_track)), "generate_off": float(np.median(t_off)),
           "generate_on": float(np.median(t_on)), "sync_alone": float(np.median(t_sync))}
    progress(f"3-minute song: tracking {out['track']:.3f} s, generate {out['generate_off']:.3f} s off / "
             f"{out['generate_on']:.3f} s on, sync alone {out['sync_alone']:.3f} s")
    return out


def print_tables(result):
    print("\n### On-beat share (motion beats within +-1 frame at 24 fps of a beat; chance = music shifted half a beat)\n")
    print("| song | tracked BPM | off | off, chance | on | on, chance | motion beats off / on | dances |")
    print("|---|---|---|---|---|---|---|---|")
    by_song = {}
    for r in result["dances"]:
        by_song.setdefault(r["group"], []).append(r)
    for group, rows in by_song.items():
        m = lambda k: np.mean([r[k] for r in rows])  # noqa: E731
        tracked = sorted({r["tracked_bpm"] for r in rows})
        tracked = f"{tracked[0]:.0f}" if len(tracked) == 1 else f"{min(tracked):.0f}-{max(tracked):.0f}"
        print(f"| {group} | {tracked} | {m('off'):.2f} | {m('off_chance'):.2f} | **{m('on'):.2f}** | {m('on_chance'):.2f} "
              f"| {m('motion_beats_off'):.1f} / {m('motion_beats_on'):.1f} | {len(rows)} |")
    print("\n### Motion quality, all dances pooled (sync off -> on)\n")
    print("| metric | off | on | change |")
    print("|---|---|---|---|")
    q0, q1 = result["quality"]["off"], result["quality"]["on"]
    for key in ("speed", "jerk", "foot_skating_2d", "kinetic_fid"):
        if key in q0:
            print(f"| {key} | {q0[key]:.4g} | {q1[key]:.4g} | {100 * (q1[key] / q0[key] - 1):+.1f}% |")
    for name, v in q0.get("kinetic_fid_per_style", {}).items():
        w = q1["kinetic_fid_per_style"][name]
        print(f"| kinetic_fid {name} | {v:.4g} | {w:.4g} | {100 * (w / v - 1):+.1f}% |")
    rates = [x for r in result["dances"] for x in r["rate"]]
    steps = [r["rate_step"] for r in result["dances"]]
    print(f"\nplayback rate over all synced dances {min(rates):.3f}-{max(rates):.3f}x, "
          f"largest change within one beat {max(steps):.3f}")
    t = result["timing"]
    print(f"\n3-minute song: beat tracking {t['track']:.3f} s; generate_dance {t['generate_off']:.3f} s without sync, "
          f"{t['generate_on']:.3f} s with (sync alone {t['sync_alone']:.3f} s)")
    print("\n### Beat tracker (tempo within 4%; beat F-measure at +-70 ms; before issue 17 in brackets)\n")
    print("| song | true BPM | found BPM | F | meter |")
    print("|---|---|---|---|---|")
    for r in result["tempo"]:
        meter = "" if r["meter_ok"] is None else ("ok" if r["meter_ok"] else "wrong")
        print(f"| {r['name']} | {r['true']:.1f} | {r['found']:.1f} ({r['old']:.1f}) | {r['f']:.2f} ({r['f_old']:.2f}) | {meter} |")
    kinds = {}
    for r in result["tempo"]:
        kinds.setdefault(r["kind"], []).append(r)
    print("\n| set | files | tempo right | (before) | tempo right up to x2, x3 | beat F | (before) |")
    print("|---|---|---|---|---|---|---|")
    for kind, rows in kinds.items():
        acc = np.mean([tempo_ok(r["found"], r["true"]) for r in rows])
        acc_old = np.mean([tempo_ok(r["old"], r["true"]) for r in rows])
        acc2 = np.mean([tempo_ok(r["found"], r["true"], True) for r in rows])
        print(f"| {kind} | {len(rows)} | {acc:.2f} | {acc_old:.2f} | {acc2:.2f} | {np.mean([r['f'] for r in rows]):.2f} "
              f"| {np.mean([r['f_old'] for r in rows]):.2f} |")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--weights", default=DEFAULT_GENERATOR)
    p.add_argument("--real", default=os.path.join(SHARED, "music_real_val"), help="real validation recordings")
    p.add_argument("--cmu", default=os.path.join(SHARED, "cmu"), help="CMU trials for the kinetic FID ('' to skip)")
    p.add_argument("--json", help="write every figure here")
    args = p.parse_args(argv)
    progress = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    runtime = GeneratorRuntime.load(args.weights)
    real = real_songs(args.real, args.seconds) if os.path.isdir(args.real) else []
    if not real:
        progress(f"no annotated recordings under {args.real}: synthetic songs only")
    result = {"dances": [], "quality": {}, "settings": vars(args)}
    pooled = {"off": [], "on": []}
    cases = [(name, *make(args.seconds, 0)[:2]) for name, make in songs.SONGS.items()]
    cases += [(r["name"], r["samples"], r["beats"], r["group"]) for r in real]
    for case in cases:
        name, samples, reference = case[:3]
        group = case[3] if len(case) > 3 else name
        rows, dances = dance_block(runtime, name, samples, reference, args.seeds, args.seconds, progress)
        tracked = tracker.track(samples, RATE).tempo_bpm
        for r in rows:
            r.update(group=group, tracked_bpm=round(float(tracked), 1))
        result["dances"] += rows
        for k in pooled:
            pooled[k] += dances[k]
    real_windows = None
    if args.cmu and os.path.isdir(args.cmu):
        from core.metrics.real_data import load_real

        real_windows = load_real(args.cmu, FPS, progress=progress)
    for k in pooled:
        result["quality"][k] = quality(pooled[k], real_windows)
    result["timing"] = timing(runtime, progress)
    result["tempo"] = tempo_report(real, args)
    print_tables(result)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1, default=float)
    return 0


if __name__ == "__main__":
    sys.exit(main())
