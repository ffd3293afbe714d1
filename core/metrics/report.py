"""Write the evaluation report: REPORT_DIR/report.md (tables), metrics.json (every
number) and PNG plots (matplotlib, Agg backend, imported here only)."""

import json
import os

import numpy as np

from ..skeleton import EDGES, JOINT_INDEX as J
from .beats import gaussian_smooth, joint_speed, SMOOTH_SECONDS


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return None if not np.isfinite(obj) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def _fmt(x, digits=3):
    if x is None:
        return "n/a"
    if isinstance(x, str):
        return x
    if isinstance(x, dict) and "mean" in x:
        return f"{x['mean']:.{digits}f} ± {x['std']:.{digits}f}"
    if isinstance(x, dict) and "ratio" in x:
        return f"{x['ratio']:.{digits}f} ({x['skating_frames']}/{x['contact_frames']})"
    return f"{x:.{digits}f}" if isinstance(x, (float, int)) and np.isfinite(x) else "n/a"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_histograms(real, gen, names, fps, path_speed, path_pose):
    plt = _plt()
    fig_s, ax_s = plt.subplots(1, len(names), figsize=(4 * len(names), 3.2), squeeze=False)
    fig_p, ax_p = plt.subplots(2, len(names), figsize=(4 * len(names), 6), squeeze=False)
    for s, name in enumerate(names):
        rw, gw = real["windows"][real["styles"] == s], gen["windows"][gen["styles"] == s]
        for data, label, color in ((rw, "real", "tab:blue"), (gw, "generated", "tab:orange")):
            if len(data) == 0:
                continue
            speed = np.concatenate([joint_speed(w, fps) for w in data])
            ax_s[0, s].hist(speed, bins=40, range=(0, np.percentile(speed, 99.5) * 1.2 + 1e-6), density=True,
                            alpha=0.55, label=label, color=color)
            wrists = np.concatenate([data[:, :, J["LWrist"], 1] - data[:, :, J["Neck"], 1],
                                     data[:, :, J["RWrist"], 1] - data[:, :, J["Neck"], 1]]).ravel()
            spread = np.abs(data[:, :, J["LWrist"], 0] - data[:, :, J["RWrist"], 0]).ravel()
            ax_p[0, s].hist(wrists, bins=40, range=(-2.5, 1.5), density=True, alpha=0.55, label=label, color=color)
            ax_p[1, s].hist(spread, bins=40, range=(0, 3), density=True, alpha=0.55, label=label, color=color)
        ax_s[0, s].set_title(f"{name}: mean joint speed")
        ax_s[0, s].set_xlabel("torso lengths / s")
        ax_p[0, s].set_title(f"{name}: wrist height above neck")
        ax_p[0, s].set_xlabel("torso lengths")
        ax_p[1, s].set_title(f"{name}: distance between wrists")
        ax_p[1, s].set_xlabel("torso lengths")
    ax_s[0, 0].legend()
    ax_p[0, 0].legend()
    for fig, path in ((fig_s, path_speed), (fig_p, path_pose)):
        fig.tight_layout()
        fig.savefig(path, dpi=90)
        plt.close(fig)


def plot_beat_timeline(row, dance, path, seconds=20.0):
    plt = _plt()
    fps = dance["fps"]
    n = min(len(dance["poses"]), int(seconds * fps))
    speed = gaussian_smooth(joint_speed(dance["poses"][:n], fps), SMOOTH_SECONDS * fps)
    t = np.arange(n) / fps
    fig, ax = plt.subplots(figsize=(11, 3))
    ax.plot(t, speed, color="tab:blue", lw=1.2, label="mean joint speed (smoothed)")
    for k, b in enumerate(x for x in row["music_beats"] if x < t[-1]):
        ax.axvline(b, color="tab:red", lw=0.8, alpha=0.6, label="music beat" if k == 0 else None)
    mb = np.array([x for x in row["motion_beats"] if x < t[-1]])
    if len(mb):
        ax.plot(mb, np.interp(mb, t, speed), "o", color="black", ms=4, label="kinematic beat")
    ax.set_xlabel("seconds")
    ax.set_ylabel("torso lengths / s")
    ax.set_title(f"{row['dance']}: beat alignment {row['music_average']:.3f} "
                 f"(chance {row['chance_music_average']:.3f})")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def plot_contact_sheet(real, gen, names, path, frames=6, seed=0):
    plt = _plt()
    rows = [(name, label, data["windows"][data["styles"] == s])
            for s, name in enumerate(names) for label, data in (("real", real), ("generated", gen))]
    rows = [r for r in rows if len(r[2])]
    fig, axes = plt.subplots(len(rows), frames, figsize=(1.6 * frames, 2.2 * len(rows)), squeeze=False)
    rng = np.random.default_rng(seed)
    for r, (name, label, data) in enumerate(rows):
        window = data[rng.integers(len(data))]
        for c, f in enumerate(np.linspace(0, len(window) - 1, frames).astype(int)):
            ax = axes[r, c]
            pose = window[f]
            for a, b in EDGES:
                color = "tab:red" if a in (5, 6, 12, 13, 14) or b in (5, 6, 7, 12, 13, 14, 19, 20, 21) else "tab:blue"
                ax.plot(pose[[a, b], 0], pose[[a, b], 1], color=color, lw=1.5)
            centre = pose[J["MidHip"]]
            ax.set_xlim(centre[0] - 1.6, centre[0] + 1.6)
            ax.set_ylim(centre[1] - 2.4, centre[1] + 1.8)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_ylabel(f"{name}\n{label}", fontsize=8)
            if r == 0:
                ax.set_title(f"frame {f}", fontsize=8)
    fig.suptitle("skeleton contact sheet (red: the dancer's left)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


PAPER_TABLE2 = {  # "Ours" and "Real" columns of the paper's Table 2 (their video dataset, not ours)
    "fid": {"Ballet": "3.18 ± 1.43 (real 2.09 ± 0.58)", "MJ": "8.03 ± 3.55 (real 5.60 ± 1.42)",
            "Salsa": "4.29 ± 2.38 (real 2.40 ± 0.75)", "Average": "5.17 ± 3.33 (real 3.36 ± 1.86)"},
    "gan_train": {"Average": "0.60 ± 0.26 (real 0.63 ± 0.17)"},
    "gan_test": {"Average": "0.74 ± 0.25 (real 0.76 ± 0.15)"},
}


def markdown(results):
    lines = ["# Evaluation report", ""]
    s, c = results["settings"], results["counts"]
    lines += [f"Real data: `{s['real_source']}` at {s['fps']:g} fps, {c['real_windows']} windows of 64 frames "
              f"({', '.join(f'{k} {v}' for k, v in c['real_windows_per_style'].items())}). Generated: "
              f"{c['generated_dances']} dances, {c['generated_windows']} windows "
              f"({', '.join(f'{k} {v}' for k, v in c['generated_windows_per_style'].items())}); "
              f"{c['generated_windows_dropped']} windows of styles the real data lacks were left out. Seed {s['seed']}.",
              ""]
    if "learned" in results:
        L = results["learned"]
        lines += ["## FID, GAN-train, GAN-test (ST-GCN style-classifier features)", "",
                  f"The classifier is trained {L['repeats']} times ({L['epochs']} epochs each, different seeds) on "
                  f"{L['split_windows']['train']} real windows; FID is FID(A, generated) against the real "
                  f"FID(A, B), A and B clip-disjoint real halves ({L['split_windows']['a']} / "
                  f"{L['split_windows']['b']} windows), generated windows subsampled to B's size. "
                  "GAN-test: trained on real, tested on generated; GAN-train: trained on generated, tested on "
                  "real (A + B); the real value of both is train-on-real, test-on-real. Mean ± std over repeats.",
                  "", "| style | FID generated | FID real | GAN-train | GAN-test | real accuracy |",
                  "|---|---|---|---|---|---|"]
        for name, d in list(L["per_style"].items()) + [("average", L["average"])]:
            lines.append(f"| {name} | {_fmt(d['fid'], 2)} | {_fmt(d['fid_real'], 2)} | {_fmt(d['gan_train'], 2)} | "
                         f"{_fmt(d['gan_test'], 2)} | {_fmt(d['real_accuracy'], 2)} |")
        lines += ["", "The paper's Table 2 (its own video dataset of ballet, Michael Jackson and salsa, so not "
                  "comparable number for number): FID " + PAPER_TABLE2["fid"]["Average"] + ", GAN-train "
                  + PAPER_TABLE2["gan_train"]["Average"] + ", GAN-test " + PAPER_TABLE2["gan_test"]["Average"] + ".",
                  ""]
    if "quality" in results:
        q = results["quality"]
        lines += ["## Motion-quality check per style", "",
                  "Bounds: kinetic FID <= 1.5 x the real-vs-real floor (training trials against held-out ones), "
                  "speed 0.85-1.15 x real, jerk 0.6-1.3 x real, 2D foot skating <= max(1.5 x real, real + 0.03), "
                  "recognised >= 0.8 by the independent linear classifier (limb-orientation histograms + kinetic "
                  "features, trained on the training trials; pop: its real ceiling), generated windows no closer to "
                  "the training windows than held-out real ones (copy check).", "",
                  "Against the held-out trials (never trained on):", "", q["held_out"]["table"], "",
                  "Against the training trials (beside it):", "", q["training_trials"]["table"], ""]
    lines += ["## Kinetic FID (training-free)", "", "| style | generated | real | real windows | generated windows |",
              "|---|---|---|---|---|"]
    for name, d in results["kinetic_fid"].items():
        lines.append(f"| {name} | {_fmt(d['generated'], 2)} | {_fmt(d['real'], 2)} | {d['windows_real']} | "
                     f"{d['windows_generated']} |")
    b = results["beat_alignment"]
    lines += ["", "## Beat alignment", ""]
    if "skipped" in b:
        lines.append(f"Skipped: {b['skipped']}.")
    else:
        lines += ["| | over music beats | over kinematic beats |", "|---|---|---|",
                  f"| generated ({b['dances']} dances) | {_fmt(b['music_average'])} | {_fmt(b['motion_average'])} |",
                  f"| chance (circularly shifted music) | {_fmt(b['chance_music_average'])} | "
                  f"{_fmt(b['chance_motion_average'])} |", "", f"Real: {b['real']}. AIST++ reference: ground truth "
                  "0.237, FACT 0.221, Bailando 0.233, EDGE 0.26 (another dataset)."]
    lines += ["", "## Diversity and multimodality", "", "Best close to the real value, not the largest.", "",
              "| features | diversity generated | diversity real | multimodality generated | same-song groups |",
              "|---|---|---|---|---|"]
    for kind, d in results["diversity"].items():
        m = results["multimodality"][kind]
        lines.append(f"| {kind} | {_fmt(d['generated'])} | {_fmt(d['real'])} | {_fmt(m['generated'])} | {m['groups']} |")
    lines += ["", "## Motion quality", "", "2D in body units; 3D after lifting both sets with the same lifter "
              "onto the default skeleton (metres, Z up); skating as skating/contact frames.", "",
              "| metric | generated | real | generated / real |", "|---|---|---|---|"]
    mg, mr = results["motion"]["generated"], results["motion"]["real"]
    for key, label in (("foot_skating_2d", "foot skating 2D"), ("foot_skating_3d", "foot skating 3D (lifted)"),
                       ("foot_sliding_3d", "foot sliding 3D, heel or toe down (lifted)"),
                       ("physical_foot_contact", "physical foot contact (EDGE PFC)"),
                       ("jerk", "mean jerk (torso lengths / s³)"), ("high_frequency_ratio", "power above 8 Hz"),
                       ("bone_length_cv", "bone-length CV (lifted)")):
        g, r = mg.get(key), mr.get(key)
        gv = g["ratio"] if isinstance(g, dict) else g
        rv = r["ratio"] if isinstance(r, dict) else r
        ratio = gv / rv if gv is not None and rv else None
        lines.append(f"| {label} | {_fmt(g)} | {_fmt(r)} | {_fmt(ratio, 2)} |")
    if "real_mocap_3d" in results["motion"]:
        m3 = results["motion"]["real_mocap_3d"]
        lines += ["", f"Motion capture itself (3D truth, no lifting): foot skating {_fmt(m3['foot_skating_3d'])}, "
                  f"sliding {_fmt(m3['foot_sliding_3d'])}, "
                  f"PFC {_fmt(m3['physical_foot_contact'])}, bone-length CV {_fmt(m3['bone_length_cv'], 4)}."]
    lines += ["", "Per style (generated / real):", "", "| style | skating 2D | skating 3D | sliding 3D | jerk | >8 Hz power |",
              "|---|---|---|---|---|---|"]
    for name, d in results["motion_per_style"].items():
        g, r = d["generated"], d["real"]
        lines.append(f"| {name} | {_fmt(g['foot_skating_2d']['ratio'])} / {_fmt(r['foot_skating_2d']['ratio'])} | "
                     f"{_fmt(g['foot_skating_3d']['ratio'])} / {_fmt(r['foot_skating_3d']['ratio'])} | "
                     f"{_fmt(g['foot_sliding_3d']['ratio'])} / {_fmt(r['foot_sliding_3d']['ratio'])} | "
                     f"{_fmt(g['jerk'], 1)} / {_fmt(r['jerk'], 1)} | {_fmt(g['high_frequency_ratio'], 4)} / "
                     f"{_fmt(r['high_frequency_ratio'], 4)} |")
    le = results["lifting_error"]
    lines += ["", "## Lifting error (motion capture projected to 2D by an orthographic front camera)", ""]
    if "skipped" in le:
        lines.append(f"Skipped: {le['skipped']}.")
    else:
        lines += ["| style | MPJPE (root + scale aligned) | PA-MPJPE | depth-flip rate | windows |", "|---|---|---|---|---|"]
        for name, d in le.items():
            lines.append(f"| {name} | {d['mpjpe_m'] * 100:.1f} cm | {d['pa_mpjpe_m'] * 100:.1f} cm | "
                         f"{d['depth_flip_rate']:.3f} | {d['windows']} |")
    lines += ["", "## Plots", ""]
    for png, title in (("speed_histograms.png", "Per-style speed histograms"),
                       ("pose_histograms.png", "Per-style pose histograms"),
                       ("beat_timeline.png", "Beat alignment timeline"), ("contact_sheet.png", "Skeleton contact sheet")):
        if results.get("plots", {}).get(png):
            lines += [f"### {title}", "", f"![{title}]({png})", ""]
    return "\n".join(lines) + "\n"


def write_report(out_dir, results, real, extra, seed=0):
    os.makedirs(out_dir, exist_ok=True)
    gen, names, fps = extra["gen"], results["settings"]["style_names"], results["settings"]["fps"]
    plots = {}
    plot_histograms(real, gen, names, fps, os.path.join(out_dir, "speed_histograms.png"),
                    os.path.join(out_dir, "pose_histograms.png"))
    plots["speed_histograms.png"] = plots["pose_histograms.png"] = True
    if extra["beat_rows"]:
        row = extra["beat_rows"][0]
        dance = next(d for d in extra["dances"] if os.path.basename(d["path"]) == row["dance"])
        plot_beat_timeline(row, dance, os.path.join(out_dir, "beat_timeline.png"))
        plots["beat_timeline.png"] = True
    plot_contact_sheet(real, gen, names, os.path.join(out_dir, "contact_sheet.png"), seed=seed)
    plots["contact_sheet.png"] = True
    results["plots"] = plots
    results["beat_alignment_per_dance"] = [{k: v for k, v in r.items() if k not in ("music_beats", "motion_beats")}
                                           for r in extra["beat_rows"]]
    with open(os.path.join(out_dir, "metrics.json"), "w") as f:
        json.dump(_jsonable(results), f, indent=1, sort_keys=True)
    with open(os.path.join(out_dir, "report.md"), "w") as f:
        f.write(markdown(results))
    return os.path.join(out_dir, "report.md")
