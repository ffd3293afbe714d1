"""The paper's learned-feature protocol (Table 2): an ST-GCN style classifier trained on
real windows gives the features for FID and the accuracies for GAN-train / GAN-test;
everything is repeated R times with different seeds and reported as mean +- std.

Real windows are split by clip (so overlapping windows of one clip never sit on both
sides) into: TRAIN (the feature extractor), and two reference halves A and B. FID of the
generated set is FID(A, G) with G subsampled to B's size per style, and the real data's
own value beside it is FID(A, B): both have the same sample sizes, so the same bias."""

import os

import numpy as np

from ..atomic import write_atomically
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


def _signature(r_win, g_win, seed, epochs, shrinkage, max_generated):
    """Identifies the inputs and settings a checkpoint belongs to."""
    import hashlib

    h = hashlib.sha1()
    for arr in (r_win, g_win):
        h.update(str(arr.shape).encode())
        h.update(np.ascontiguousarray(arr[:: max(1, len(arr) // 50)], dtype=np.float32).tobytes())
    h.update(f"{seed}|{epochs}|{shrinkage}|{max_generated}".encode())
    return h.hexdigest()


def _load_checkpoint(path, signature):
    import json

    if not path or not os.path.isfile(path + ".json"):
        return [], None
    with open(path + ".json") as f:
        saved = json.load(f)
    if saved.get("signature") != signature or not os.path.isfile(path + ".npz"):
        return [], None
    with np.load(path + ".npz", allow_pickle=False) as data:
        first = {k: data[k] for k in data.files}
    return saved["records"], first


def _save_checkpoint(path, signature, records, first):
    import json

    if not path:
        return
    write_atomically(path + ".npz", lambda tmp: np.savez(tmp, **first))

    def write_json(tmp):
        with open(tmp, "w") as f:
            json.dump({"signature": signature, "records": records}, f)

    write_atomically(path + ".json", write_json)


def learned_metrics(real, generated, style_names, repeats=5, seed=0, epochs=12, shrinkage="auto",
                    max_generated=800, progress=print, checkpoint=None, classifier_set=None):
    """`real`: dict windows (M, 64, 25, 2), styles (M,), groups (M,) clip ids or None.
    `generated`: dict windows, styles (ids into `style_names`). Returns a dict of
    mean/std summaries per style and overall, plus the first repeat's features.
    `classifier_set` (windows, styles of other real trials, e.g. the generator's training
    trials): the classifier learns on it and all of `real` is split into the halves A and
    B; without it a third of `real` trains the classifier.
    With `checkpoint` (a path without extension) finished repeats are saved and a rerun
    on the same inputs and settings resumes after them."""
    from .stgcn_features import accuracy, extract_features, train_classifier

    num_styles = len(style_names)
    r_win, r_sty = np.asarray(real["windows"]), np.asarray(real["styles"])
    g_win, g_sty = np.asarray(generated["windows"]), np.asarray(generated["styles"])
    if len(g_win) < 4:
        raise DanceError(f"the generated dances give only {len(g_win)} windows of 64 frames; "
                         "generate longer or more dances (at least 4 windows)")
    if classifier_set is None:
        train, part_a, part_b = split_by_group(r_sty, real.get("groups"), seed)
        c_win, c_sty = r_win[train], r_sty[train]
    else:
        part_a, part_b = split_by_group(r_sty, real.get("groups"), seed, fractions=(0.5, 0.5))
        c_win, c_sty = np.asarray(classifier_set["windows"]), np.asarray(classifier_set["styles"])
        train = np.arange(len(c_sty))
    evaluation = np.concatenate([part_a, part_b])
    g_keep = _subsample(np.arange(len(g_win)), max_generated, np.random.default_rng(seed))
    styles = [s for s in range(num_styles) if (r_sty[part_a] == s).sum() >= 2 and (r_sty[part_b] == s).sum() >= 2]
    signature = _signature(r_win, g_win, seed, epochs, shrinkage, max_generated)
    if classifier_set is not None:
        signature += f"|classifier_set:{len(c_win)}:{float(np.asarray(c_win).sum()):.6e}"
    records, first = _load_checkpoint(checkpoint, signature)
    if records:
        progress(f"learned features: resuming after {len(records)} finished repeats ({checkpoint}.json)")

    for r in range(len(records), repeats):
        progress(f"learned features: repeat {r + 1}/{repeats}: training the style classifier on "
                 f"{len(train)} real windows")
        model = train_classifier(c_win, c_sty, num_styles, seed + r, epochs=epochs)
        f_a = extract_features(model, r_win[part_a])
        f_b = extract_features(model, r_win[part_b])
        f_g = extract_features(model, g_win)
        real_acc, real_per = accuracy(model, r_win[evaluation], r_sty[evaluation])
        gan_test, gan_test_per = accuracy(model, g_win, g_sty)
        progress(f"  real accuracy {real_acc:.2f}, GAN-test {gan_test:.2f}; training on "
                 f"{len(g_keep)} generated windows for GAN-train")
        g_model = train_classifier(g_win[g_keep], g_sty[g_keep], num_styles, seed + 1000 + r, epochs=epochs)
        gan_train, gan_train_per = accuracy(g_model, r_win[evaluation], r_sty[evaluation])

        record = {"per_style": {}}
        for s in styles:
            a, b, g = f_a[r_sty[part_a] == s], f_b[r_sty[part_b] == s], np.nonzero(g_sty == s)[0]
            g = _subsample(g, len(b), np.random.default_rng(seed + r))
            record["per_style"][style_names[s]] = {
                "fid": fid(a, f_g[g], shrinkage) if len(g) >= 2 else None,
                "fid_real": fid(a, b, shrinkage),
                "gan_test": gan_test_per.get(s), "gan_train": gan_train_per.get(s), "real_accuracy": real_per.get(s)}
        fids = [d["fid"] for d in record["per_style"].values() if d["fid"] is not None]
        record.update(fid=float(np.mean(fids)) if fids else None,
                      fid_real=float(np.mean([d["fid_real"] for d in record["per_style"].values()])),
                      gan_test=gan_test, gan_train=gan_train, real_accuracy=real_acc)
        records.append(record)
        if first is None:
            first = {"real": np.concatenate([f_a, f_b]), "real_styles": np.concatenate([r_sty[part_a], r_sty[part_b]]),
                     "generated": f_g}
        _save_checkpoint(checkpoint, signature, records, first)
        fid_text = "n/a" if record["fid"] is None else f"{record['fid']:.2f}"
        progress(f"  FID {fid_text} (real {record['fid_real']:.2f}), GAN-train {gan_train:.2f}")

    records = records[:repeats]
    keys = ("fid", "fid_real", "gan_test", "gan_train", "real_accuracy")
    result = {
        "average": {key: _mean_std([rec[key] for rec in records]) for key in keys},
        "per_style": {style_names[s]: {key: _mean_std([rec["per_style"][style_names[s]][key] for rec in records])
                                       for key in keys} for s in styles},
        "per_repeat": records,
        "repeats": repeats,
        "epochs": epochs,
        "split_windows": {"train": int(len(train)), "a": int(len(part_a)), "b": int(len(part_b))},
        "generated_windows": int(len(g_win)),
        "diversity": {"real": diversity(first["real"]), "generated": diversity(first["generated"])},
    }
    return result, first
