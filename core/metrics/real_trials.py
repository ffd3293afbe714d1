"""How the motion-quality check scores real dances it has never seen: each training trial
of a style in turn plays the generator, scored against the same held-out trials, with the
style's other training trials as its training set (leave one trial out).

A bound that real, unseen performances of a style fail is a bound on how much like the
held-out trials a dance is, not on whether it passes for motion capture: this is the check's
calibration, per bound. The classifier bounds are left out (a classifier trained without the
trial would be needed for each one)."""

import itertools

import numpy as np

from .copying import copy_check, nearest_distances
from .independent import mirror_windows
from .quality import passes, style_row

MIN_WINDOWS = 2  # a kinetic FID needs a covariance
MAX_CHOICES = 5000  # held-out choices scored per style (every one below this)


def score_real_trials(train, val, style_names, fps, styles=None, seed=0):
    """train: real windows dict (windows, styles, groups) of the training trials; val: (windows,
    styles) of the held-out ones. Returns {style: [row per trial]}, each row the check's
    classifier-free numbers for that trial's windows with `trial`, `passes` (per bound) and
    the copy check against the style's other training trials (and their mirrors). Trials
    with fewer than MIN_WINDOWS windows, or a style with a single trial, are skipped."""
    groups = np.asarray(train["groups"]).astype(str)
    out = {}
    for s, name in enumerate(style_names):
        if styles is not None and name not in styles:
            continue
        mine = np.asarray(train["styles"]) == s
        t, g = np.asarray(train["windows"])[mine], groups[mine]
        v = np.asarray(val["windows"])[np.asarray(val["styles"]) == s]
        if len(v) < MIN_WINDOWS or len(np.unique(g)) < 2:
            continue
        rows = []
        for trial in np.unique(g):
            own, rest = t[g == trial], t[g != trial]
            if len(own) < MIN_WINDOWS or len(rest) < MIN_WINDOWS:
                continue
            row = style_row(rest, v, own, fps, seed)
            row["copy_check"] = copy_check(own, v, np.concatenate([rest, mirror_windows(rest)]))
            row["passes"] = {**passes(row, {}, name), "copy_check": row["copy_check"]["passes"]}
            row["trial"] = str(trial)
            rows.append(row)
        out[name] = rows
    return out


def pass_rates(rows):
    """{bound: share of the rows (trials) that pass it}, plus "all"."""
    if not rows:
        return {}
    bounds = list(rows[0]["passes"])
    rates = {b: float(np.mean([r["passes"][b] for r in rows])) for b in bounds}
    rates["all"] = float(np.mean([all(r["passes"].values()) for r in rows]))
    return rates


def format_real_trials(scored):
    """A markdown table: one row per real trial scored as if generated, then each style's pass rates."""
    lines = [("| style | trial (windows) | kinetic FID / floor | speed / real | jerk / real | foot skating (bound) |"
              " copy check NN median, 5th pct. trial / held-out | fails |"),
             "|---|---|---|---|---|---|---|---|"]
    for name, rows in scored.items():
        for r in rows:
            cc = r["copy_check"]
            failed = [k for k, ok in r["passes"].items() if not ok]
            lines.append(
                f"| {name} | {r['trial']} ({r['windows_generated']}) | {r['kinetic_fid_over_floor']:.2f} "
                f"| {r['speed']:.2f} | {r['jerk']:.2f} | {r['skating_generated']:.3f} ({r['skating_bound']:.3f}) "
                f"| {cc['generated_median']:.3f}, {cc['generated_p5']:.3f} / {cc['heldout_median']:.3f}, "
                f"{cc['heldout_p5']:.3f} | {', '.join(failed) or 'none'} |")
    lines.append("")
    for name, rows in scored.items():
        rates = pass_rates(rows)
        lines.append(f"{name}: real trials passing, of {len(rows)}: "
                     + ", ".join(f"{b} {rate:.0%}" for b, rate in rates.items()))
    return "\n".join(lines)


def held_out_choices(windows, groups, count, seed=0):
    """The copy check's held-out reference under every other choice of `count` trials held
    out (of the trials in `groups`; a seeded sample of MAX_CHOICES if there are more): per
    choice, the median and 5th percentile of its windows' nearest-neighbour distance to the
    other trials' windows and their mirrors. Returns a list of dicts (trials, windows,
    median, p5), sorted by median. How far the split in use sits in this spread says how much
    of the copy bar is the split's."""
    windows, groups = np.asarray(windows), np.asarray(groups).astype(str)
    trials = sorted(set(groups))
    if not 0 < count < len(trials):
        return []
    choices = list(itertools.combinations(trials, count))
    if len(choices) > MAX_CHOICES:
        rng = np.random.default_rng(seed)
        choices = [choices[i] for i in sorted(rng.choice(len(choices), MAX_CHOICES, replace=False))]
    out = []
    for choice in choices:
        held = np.isin(groups, choice)
        rest = windows[~held]
        d = nearest_distances(windows[held], np.concatenate([rest, mirror_windows(rest)]))
        out.append({"trials": list(choice), "windows": int(held.sum()), "median": float(np.median(d)),
                    "p5": float(np.percentile(d, 5))})
    return sorted(out, key=lambda r: r["median"])


def format_held_out_choices(name, choices, held_out):
    """One line per style: where the split's own held-out reference sits among the others."""
    if not choices:
        return f"{name}: no other choice of held-out trials"
    mine = next((c for c in choices if set(c["trials"]) == set(held_out)), None)
    medians = np.array([c["median"] for c in choices])
    p5s = np.array([c["p5"] for c in choices])
    text = (f"{name}: {len(choices)} choices of {len(choices[0]['trials'])} held-out trials; copy-check reference "
            f"median {np.percentile(medians, 25):.3f}-{np.percentile(medians, 75):.3f} (quartiles), 5th pct. "
            f"{np.percentile(p5s, 25):.3f}-{np.percentile(p5s, 75):.3f}")
    if mine is not None:
        text += (f"; this split's ({', '.join(mine['trials'])}): median {mine['median']:.3f} (above "
                 f"{np.mean(medians < mine['median']):.0%} of the choices), 5th pct. {mine['p5']:.3f} (above "
                 f"{np.mean(p5s < mine['p5']):.0%})")
    return text
