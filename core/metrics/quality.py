"""Does generated dance pass for motion capture? Per style, against real held-out trials:
kinetic FID over the real-vs-real floor, mean joint speed, jerk, 2D foot skating, style
recognition by two independent classifiers of real motion, and the copy check.

The bounds are the motion-quality issue's "done when": kinetic FID <= 1.5 x floor, speed
0.85-1.15 x real, jerk 0.6-1.3 x real, foot skating <= max(1.5 x real, real + 0.03),
style recognised >= 0.8 (pop: at least its real ceiling), no copying. The floor is the
kinetic FID of the training trials' windows against the held-out ones (real vs real,
different trials); both FIDs are medians over KFID_DRAWS same-size subsamples. The two
classifiers: the evaluation's ST-GCN (core.metrics stgcn_features) and a linear model on
limb-orientation histograms (core.metrics.independent), both trained on the training
trials only. Beside the copy
check, "replicas": the share of generated windows closer to a training window than the
closest 1% of pairs of windows from two different real trials are (memorisation); and the
body: each 2D bone's mean length over the real one's. Two bounds beyond the issue's keep a
broken dance from passing (BODY_FACTOR, MIN_CONTACT_SHARE): the body within a factor 2 of real,
bone by bone, and foot skating only with planted-foot frames where the real dancing has them."""

import numpy as np

from .copying import copy_check, replica_share
from .feet import foot_skating_2d
from .independent import LinearStyleClassifier, mirror_windows, recall_per_style
from .kinetic import kinetic_features, kinetic_fid
from .smoothness import mean_jerk

BOUNDS = {"kinetic_fid_over_floor": 1.5, "speed": (0.85, 1.15), "jerk": (0.6, 1.3), "recognised": 0.8}
# subsample draws behind each kinetic FID (style_row). With 20, the held-out salsa ratio of one
# model read 1.05-2.18 across check seeds (median 1.33 at seed 0); with 200 it reads 1.52-1.74
KFID_DRAWS = 200
# 2D bones of the body figure beside the bounds (pairs of BODY_25 joints; left and right pooled).
# The kinetic FID does not see the body: a pop with shoulders 0.6 x real once read 1.7 x floor.
# Beside the bounds, two that keep a broken dance from passing: every bone of the body
# figure within BODY_FACTOR of real (a run whose ballet tied its arms in knots, forearms 2.15 x
# real, passed every other bound), and planted-foot frames where real dancing has them: at least
# MIN_CONTACT_SHARE of the count the real windows' rate gives for as many windows, once that count
# is MIN_EXPECTED_CONTACT or more (0 contact frames make the skating ratio 0, a pass with the
# feet never on the floor; a few real windows can have none: the Macarena's 7 have 0).
BODY_FACTOR = 2.0
MIN_CONTACT_SHARE = 0.1
MIN_EXPECTED_CONTACT = 200
BODY_FIGURE_BONES = {"torso": ((1, 8),), "shoulders": ((2, 5),), "hips": ((9, 12),),
                     "upper arms": ((2, 3), (5, 6)), "forearms": ((3, 4), (6, 7)),
                     "thighs": ((9, 10), (12, 13)), "shins": ((10, 11), (13, 14))}


def mean_speed(windows):
    """Mean joint speed, torso lengths per frame."""
    return float(np.mean(np.linalg.norm(np.diff(np.asarray(windows), axis=1), axis=-1)))


def pooled_skating(windows, fps):
    """(skating frames / contact frames, contact frames) over all windows: a ratio of a handful
    of contact frames says little, so the count travels with it."""
    counts = [foot_skating_2d(w, fps) for w in windows]
    contact = sum(c["contact_frames"] for c in counts)
    return (sum(c["skating_frames"] for c in counts) / contact if contact else 0.0), int(contact)


def body_ratios(gen_w, real_w):
    """{bone: mean 2D length in the generated windows / in the real ones} for BODY_FIGURE_BONES
    (2D lengths: a dancer turned side-on has narrow shoulders in real data too)."""
    def mean_length(windows, pairs):
        w = np.asarray(windows)
        return float(np.mean([np.linalg.norm(w[:, :, a] - w[:, :, b], axis=-1).mean() for a, b in pairs]))

    return {bone: mean_length(gen_w, pairs) / max(mean_length(real_w, pairs), 1e-12)
            for bone, pairs in BODY_FIGURE_BONES.items()}


def _subsample(count, size, seed, draw):
    """`size` of `count` indices; every (seed, draw) pair draws independently (seed + draw
    would make check seed 1's draws nearly check seed 0's)."""
    idx = np.arange(count)
    if count <= size:
        return idx
    return np.sort(np.random.default_rng([seed, draw]).choice(count, size=size, replace=False))


def _kinetic(windows, fps):
    return np.stack([kinetic_features(w, fps) for w in windows])


def style_row(other_w, val_w, gen_w, fps, seed=0, draws=KFID_DRAWS):
    """The per-style numbers that need no classifier: generated windows against the
    reference windows `val_w`; the kinetic-FID floor is `other_w` (real, other trials)
    against the same reference. Both FIDs compare as many windows as the reference has
    (FID grows as samples shrink), drawn `draws` times: the row has the medians of the
    two FIDs and of their ratio (with a dozen held-out windows, one draw's ratio ranged
    0.6-2.0 for one model, 10th to 90th percentile; the median of 20 draws still moved
    by 0.5-1.1 with the seed)."""
    kv, kt, kg = _kinetic(val_w, fps), _kinetic(other_w, fps), _kinetic(gen_w, fps)
    size = len(kv)
    floors, gens = [], []
    for k in range(int(draws)):
        floors.append(kinetic_fid(kv, kt[_subsample(len(kt), size, seed, k)]))
        gens.append(kinetic_fid(kv, kg[_subsample(len(kg), size, seed, k)]))
    floor, generated = float(np.median(floors)), float(np.median(gens))
    ratio = float(np.median(np.array(gens) / np.maximum(floors, 1e-9)))
    speed_real, speed_gen = mean_speed(val_w), mean_speed(gen_w)
    jerk_real = float(np.mean([mean_jerk(w, fps) for w in val_w]))
    jerk_gen = float(np.mean([mean_jerk(w, fps) for w in gen_w]))
    (skate_real, contact_real), (skate_gen, contact_gen) = pooled_skating(val_w, fps), pooled_skating(gen_w, fps)
    body = body_ratios(gen_w, val_w)
    return {
        "body": body, "body_furthest": max(body, key=lambda bone: abs(np.log(body[bone]))),
        "kinetic_fid": generated, "kinetic_fid_floor": floor, "kinetic_fid_over_floor": ratio,
        "speed_generated": speed_gen, "speed_real": speed_real, "speed": speed_gen / max(speed_real, 1e-12),
        "jerk_generated": jerk_gen, "jerk_real": jerk_real, "jerk": jerk_gen / max(jerk_real, 1e-12),
        "skating_generated": skate_gen, "skating_real": skate_real,
        "contact_frames_generated": contact_gen, "contact_frames_real": contact_real,
        "skating_bound": max(1.5 * skate_real, skate_real + 0.03),
        "windows_generated": int(len(gen_w)), "windows_real": int(len(val_w)),
    }


def classifier_recalls(train, val, gen, style_names, fps, seed=0, stgcn=True, epochs=12, progress=print):
    """{classifier: {"real": recall per style on held-out real, "generated": ...}}."""
    out = {}
    progress("independent linear classifier (limb-orientation histograms + kinetic features) ...")
    linear = LinearStyleClassifier(len(style_names), fps).fit(train["windows"], train["styles"])
    out["linear"] = {"real": recall_per_style(linear.predict(val["windows"]), val["styles"], style_names),
                     "generated": recall_per_style(linear.predict(gen["windows"]), gen["styles"], style_names)}
    if stgcn:
        from .stgcn_features import accuracy, train_classifier

        progress(f"ST-GCN classifier on {len(train['windows'])} real training windows ...")
        model = train_classifier(np.asarray(train["windows"]), np.asarray(train["styles"]), len(style_names),
                                 seed, epochs=epochs)
        named = lambda per: {style_names[s]: float(v) for s, v in per.items()}  # noqa: E731
        out["stgcn"] = {"real": named(accuracy(model, val["windows"], val["styles"])[1]),
                        "generated": named(accuracy(model, gen["windows"], gen["styles"])[1])}
    return out


def passes(row, recalls, name):
    """Which bounds a style meets: {criterion: bool}."""
    lo_s, hi_s = BOUNDS["speed"]
    lo_j, hi_j = BOUNDS["jerk"]
    expected = row["contact_frames_real"] * row["windows_generated"] / max(row["windows_real"], 1)
    planted = expected < MIN_EXPECTED_CONTACT or row["contact_frames_generated"] >= MIN_CONTACT_SHARE * expected
    result = {
        "kinetic_fid": row["kinetic_fid_over_floor"] <= BOUNDS["kinetic_fid_over_floor"],
        "speed": lo_s <= row["speed"] <= hi_s,
        "jerk": lo_j <= row["jerk"] <= hi_j,
        "foot_skating": row["skating_generated"] <= row["skating_bound"] and planted,
        "body": all(1.0 / BODY_FACTOR <= ratio <= BODY_FACTOR for ratio in row["body"].values()),
    }
    for clf, rec in recalls.items():
        got, ceiling = rec["generated"].get(name), rec["real"].get(name)
        if got is None:
            continue
        need = min(BOUNDS["recognised"], ceiling) if name == "pop" else BOUNDS["recognised"]
        result[f"recognised_{clf}"] = got >= need
    return result


def motion_quality(train, val, gen, style_names, fps, seed=0, stgcn=True, reference="val", recalls=None,
                   progress=print):
    """train / val: real windows dicts (windows, styles) of the training and held-out
    trials; gen: generated windows (windows, styles). `reference`: which real trials the
    motion statistics compare with ("val", the default: never seen in training; or
    "train"). Classifiers are trained, and the copy check measured, on the training
    trials either way (`recalls`: classifier_recalls() already computed). Returns the full
    report dict."""
    if recalls is None:
        recalls = classifier_recalls(train, val, gen, style_names, fps, seed, stgcn, progress=progress)
    report = {"styles": {}, "classifiers": recalls, "reference": reference}
    for s, name in enumerate(style_names):
        t, v, g = (np.asarray(d["windows"])[np.asarray(d["styles"]) == s] for d in (train, val, gen))
        if len(v) < 2 or len(g) < 2 or len(t) < 2:
            continue
        row = style_row(t, v, g, fps, seed) if reference == "val" else style_row(v, t, g, fps, seed)
        row["copy_check"] = copy_check(g, v, np.concatenate([t, mirror_windows(t)]))
        if train.get("groups") is not None:
            groups = np.asarray(train["groups"])[np.asarray(train["styles"]) == s]
            row["copy_check"]["replicas"] = replica_share(g, t, groups)
        row["passes"] = passes(row, recalls, name)
        row["passes"]["copy_check"] = row["copy_check"]["passes"]
        report["styles"][name] = row
    return report


def format_report(report):
    """A markdown table, one row per style."""
    lines = [("| style | kinetic FID / floor | speed / real | jerk / real |"
              " foot skating gen / real [contact frames] (bound) |"
              " recognised (linear, ST-GCN; real ceiling) | copy check NN median gen / held-out | replicas |"
              " body: furthest 2D bone / real | passes |"),
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, row in report["styles"].items():
        rec = []
        for clf in ("linear", "stgcn"):
            if clf in report["classifiers"]:
                r = report["classifiers"][clf]
                rec.append(f"{r['generated'].get(name, float('nan')):.2f} ({r['real'].get(name, float('nan')):.2f})")
        cc = row["copy_check"]
        replicas = cc.get("replicas", {}).get("share")
        failed = [k for k, ok in row["passes"].items() if not ok]
        lines.append(
            f"| {name} | {row['kinetic_fid']:.2f} / {row['kinetic_fid_floor']:.2f} = {row['kinetic_fid_over_floor']:.2f} "
            f"| {row['speed']:.2f} | {row['jerk']:.2f} | {row['skating_generated']:.3f} "
            f"[{row['contact_frames_generated']} fr] / {row['skating_real']:.3f} "
            f"[{row['contact_frames_real']} fr] ({row['skating_bound']:.3f}) | {', '.join(rec)} "
            f"| {cc['generated_median']:.3f} / {cc['heldout_median']:.3f} "
            f"| {'-' if replicas is None else f'{replicas:.3f}'} "
            f"| {row['body_furthest']} {row['body'][row['body_furthest']]:.2f} "
            f"| {'all' if not failed else 'fails ' + ', '.join(failed)} |")
    return "\n".join(lines)
