"""The paper's learned-feature protocol (Table 2): an ST-GCN style classifier trained on
real windows gives the features for FID and the accuracies for GAN-train / GAN-test;
everything is repeated R times with different seeds and reported as mean +- std.

Real windows are split by clip (so overlapping windows of one clip never sit on both
sides) into: TRAIN (the feature extractor), and two reference halves A and B. FID of the
generated set is FID(A, G) with G subsampled to B's size per style, and the real data's
own value beside it is FID(A, B): both have the same sample sizes, so the same bias."""

import numpy as np

from ..errors import DanceError
from .diversity import diversity
from .frechet import fid

SPLIT = (0.5, 0.25, 0.25)  # train, A, B


def split_by_group(styles, groups, seed, fractions=SPLIT):
    """Index arrays, one per fraction. Per style, whole groups (clips) are dealt to the
    part furthest below its share of windows; a style with fewer groups than parts is
    cut into contiguous runs of windows instead."""
    styles = np.asarray(styles)
    groups = np.asarray(groups) if groups is not None else np.zeros(len(styles), dtype=np.int64)
    rng = np.random.default_rng(seed)
    parts = [[] for _ in fractions]
    fractions = np.asarray(fractions, dtype=np.float64) / np.sum(fractions)
    for style in np.unique(styles):
        idx = np.nonzero(styles == style)[0]
        names = np.unique(groups[idx])
        if len(names) >= len(fractions):
            units = [idx[groups[idx] == g] for g in rng.permutation(names)]
        else:
            units = np.array_split(idx, 8 * len(fractions))
            units = [units[i] for i in rng.permutation(len(units)) if len(units[i])]
        counts = np.zeros(len(fractions))
        for k, unit in enumerate(sorted(units, key=len, reverse=True)):
            # the first units go one to each part, so every part sees every style
            target = k if k < len(fractions) else int(np.argmin(counts / (fractions * len(idx))))
            parts[target].extend(unit.tolist())
            counts[target] += len(unit)
    return [np.sort(np.array(p, dtype=np.int64)) for p in parts]


def _mean_std(values):
    values = [v for v in values if v is not None and np.isfinite(v)]
    if not values:
        return None
    return {"mean": float(np.mean(values)), "std": float(np.std(values)), "n": len(values)}


def _subsample(idx, count, rng):
    if len(idx) <= count:
        return idx
    return np.sort(rng.choice(idx, size=count, replace=False))


def learned_metrics(real, generated, style_names, repeats=5, seed=0, epochs=12, shrinkage="auto",
                    max_generated=800, progress=print):
    """`real`: dict windows (M, 64, 25, 2), styles (M,), groups (M,) clip ids or None.
    `generated`: dict windows, styles (ids into `style_names`). Returns a dict of
    mean/std summaries per style and overall, plus the first repeat's features."""
    from .stgcn_features import accuracy, extract_features, train_classifier

    num_styles = len(style_names)
    r_win, r_sty = np.asarray(real["windows"]), np.asarray(real["styles"])
    g_win, g_sty = np.asarray(generated["windows"]), np.asarray(generated["styles"])
    if len(g_win) < 4:
        raise DanceError(f"the generated dances give only {len(g_win)} windows of 64 frames; "
                         "generate longer or more dances (at least 4 windows)")
    train, part_a, part_b = split_by_group(r_sty, real.get("groups"), seed)
    evaluation = np.concatenate([part_a, part_b])
    rng = np.random.default_rng(seed)
    g_keep = _subsample(np.arange(len(g_win)), max_generated, rng)
    styles = [s for s in range(num_styles) if (r_sty[part_a] == s).sum() >= 2 and (r_sty[part_b] == s).sum() >= 2]

    runs = {key: [] for key in ("fid", "fid_real", "gan_test", "gan_train", "real_accuracy")}
    per_style = {name: {key: [] for key in runs} for name in (style_names[s] for s in styles)}
    first = None
    for r in range(repeats):
        progress(f"learned features: repeat {r + 1}/{repeats}: training the style classifier on "
                 f"{len(train)} real windows")
        model = train_classifier(r_win[train], r_sty[train], num_styles, seed + r, epochs=epochs)
        f_a = extract_features(model, r_win[part_a])
        f_b = extract_features(model, r_win[part_b])
        f_g = extract_features(model, g_win)
        real_acc, real_per = accuracy(model, r_win[evaluation], r_sty[evaluation])
        gan_test, gan_test_per = accuracy(model, g_win, g_sty)
        progress(f"  real accuracy {real_acc:.2f}, GAN-test {gan_test:.2f}; training on "
                 f"{len(g_keep)} generated windows for GAN-train")
        g_model = train_classifier(g_win[g_keep], g_sty[g_keep], num_styles, seed + 1000 + r, epochs=epochs)
        gan_train, gan_train_per = accuracy(g_model, r_win[evaluation], r_sty[evaluation])

        fids, fids_real = [], []
        for s in styles:
            name = style_names[s]
            a, b, g = f_a[r_sty[part_a] == s], f_b[r_sty[part_b] == s], np.nonzero(g_sty == s)[0]
            g = _subsample(g, len(b), np.random.default_rng(seed + r))
            value = fid(a, f_g[g], shrinkage) if len(g) >= 2 else None
            value_real = fid(a, b, shrinkage)
            fids.append(value)
            fids_real.append(value_real)
            per_style[name]["fid"].append(value)
            per_style[name]["fid_real"].append(value_real)
            per_style[name]["gan_test"].append(gan_test_per.get(s))
            per_style[name]["gan_train"].append(gan_train_per.get(s))
            per_style[name]["real_accuracy"].append(real_per.get(s))
        runs["fid"].append(np.mean([v for v in fids if v is not None]) if any(v is not None for v in fids) else None)
        runs["fid_real"].append(float(np.mean(fids_real)))
        runs["gan_test"].append(gan_test)
        runs["gan_train"].append(gan_train)
        runs["real_accuracy"].append(real_acc)
        progress(f"  FID {runs['fid'][-1]:.2f} (real {runs['fid_real'][-1]:.2f}), GAN-train {gan_train:.2f}")
        if first is None:
            first = {"real": np.concatenate([f_a, f_b]), "real_styles": np.concatenate([r_sty[part_a], r_sty[part_b]]),
                     "generated": f_g}
    result = {
        "average": {key: _mean_std(v) for key, v in runs.items()},
        "per_style": {name: {key: _mean_std(v) for key, v in d.items()} for name, d in per_style.items()},
        "repeats": repeats,
        "epochs": epochs,
        "split_windows": {"train": int(len(train)), "a": int(len(part_a)), "b": int(len(part_b))},
        "generated_windows": int(len(g_win)),
        "diversity": {"real": diversity(first["real"]), "generated": diversity(first["generated"])},
    }
    return result, first
