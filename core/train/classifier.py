"""`python -m core train classifier`: train the music style classifier on a rendered
music set (core/music/musicset.py), with grouped k-fold cross-validation, held-out splits and
an optional real-music validation folder (evaluated, never trained on).

Seeded, per-epoch progress and checkpoints (`--resume` continues a stopped run), CUDA
when available. torch is imported inside the functions."""

import hashlib
import json
import os
import time
import zlib

import numpy as np

from ..errors import DanceError
from ..music import classifier_runtime as cr

STYLES = ("ballet", "salsa", "pop")
FEATURE_VERSION = 2
AUDIO_EXTS = (".wav", ".flac", ".ogg", ".mp3")


def add_train_parser(sub):
    p = sub.add_parser("classifier", help="train the music style classifier")
    p.add_argument("--data", default="runs/music", help="rendered music set (scripts/build_music_set.py)")
    p.add_argument("--real-val", default=None,
                   help="folder of real recordings in <style>/ subfolders: evaluated every run, never trained on")
    p.add_argument("--front-end", choices=cr.FRONT_ENDS, default="mel")
    p.add_argument("--head", choices=cr.MEL_HEADS, default="linear", help="mel front end head")
    p.add_argument("--hidden", type=int, default=64, help="hidden units of the mlp head")
    p.add_argument("--features", default=None,
                   help="comma-separated feature groups of the mel front end (default all: "
                        + ",".join(cr.FEATURE_GROUPS) + ")")
    p.add_argument("--eq-augment", type=float, default=0.0,
                   help="strength of random mastering-EQ augmentation (tilt, low and high shelves) of the "
                        "spectral-shape features, 0 = off, 1 = up to +-6 dB tilt, +12 dB shelves")
    p.add_argument("--epochs", type=int, default=60)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--lr", type=float, default=3e-3)
    p.add_argument("--weight-decay", type=float, default=1e-3)
    p.add_argument("--stride", type=float, default=cr.WINDOW_SECONDS / 2,
                   help="seconds between training windows of a clip")
    p.add_argument("--folds", type=int, default=10, help="cross-validation folds (0: skip)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="assets/weights/classifier.npz")
    p.add_argument("--run-dir", default="runs/classifier", help="checkpoints, feature cache and metrics.json")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoints in --run-dir")
    p.add_argument("--device", default=None, help="cpu or cuda (default: cuda when available)")
    p.set_defaults(run=run)
    return p


# ---------------------------------------------------------------- data

def _decode(path):
    from ..music.decode import decode_audio

    samples, _ = decode_audio(path, cr.RATE)
    return samples


def clip_inputs(path, front_end, stride, cache_dir):
    """Windows of one audio file: dict with 'starts' and either 'stats'+'patches' (mel)
    or 'samples' (soundnet: windows are cut when batches are built). Mel features are
    cached under cache_dir, keyed by file, size, mtime and feature version."""
    samples = None
    if front_end == "soundnet":
        samples = _decode(path)
        duration = len(samples) / cr.RATE
        return {"starts": _starts(duration, stride), "samples": samples}
    st = os.stat(path)
    key = hashlib.sha1(f"{os.path.abspath(path)}|{st.st_size}|{st.st_mtime_ns}|{FEATURE_VERSION}|{stride}".encode()).hexdigest()[:16]
    cache = os.path.join(cache_dir, key + ".npz")
    if os.path.isfile(cache):
        with np.load(cache) as d:
            return {k: d[k] for k in d.files}
    samples = _decode(path)
    analysis = cr.SongAnalysis(samples)
    starts = _starts(analysis.duration, stride)
    stats, patches = cr.mel_inputs(analysis, starts)
    out = {"starts": starts, "stats": stats, "patches": patches.astype(np.float16)}
    os.makedirs(cache_dir, exist_ok=True)
    np.savez(cache, **out)
    return out


def _starts(duration, stride):
    last = max(0.0, duration - cr.WINDOW_SECONDS)
    return np.arange(0.0, last + 1e-6, stride, dtype=np.float64)


def real_val_items(folder):
    if not os.path.isdir(folder):
        raise DanceError(f"--real-val folder not found: {folder}")
    items = []
    for style in STYLES:
        sub = os.path.join(folder, style)
        if os.path.isdir(sub):
            for name in sorted(os.listdir(sub)):
                if name.lower().endswith(AUDIO_EXTS):
                    items.append({"path": os.path.join(sub, name), "style": style, "group": name, "split": "real"})
    if not items:
        raise DanceError(f"{folder} has no audio files in ballet/, salsa/ or pop/ subfolders")
    return items


def load_split(items, front_end, stride, cache_dir, log):
    data = []
    t0 = time.time()
    for i, item in enumerate(items):
        d = clip_inputs(item["path"], front_end, stride, cache_dir)
        d["label"] = STYLES.index(item["style"])
        d["item"] = item
        data.append(d)
        if (i + 1) % 50 == 0 or i + 1 == len(items):
            log(f"  features {i + 1}/{len(items)} ({time.time() - t0:.0f} s)")
    return data


def stack(data, front_end, mask=None):
    """Flatten clips into window arrays: inputs, labels, clip index of each window."""
    labels = np.concatenate([np.full(len(d["starts"]), d["label"]) for d in data])
    owner = np.concatenate([np.full(len(d["starts"]), i) for i, d in enumerate(data)])
    if front_end == "soundnet":
        return {"data": data}, labels, owner
    stats = np.concatenate([d["stats"] for d in data]).astype(np.float32)
    if mask is not None:
        stats = stats[:, mask]
    patches = np.concatenate([d["patches"] for d in data]).astype(np.float32)
    return {"stats": stats, "patches": patches}, labels, owner


def _soundnet_batch(data, owner, index, starts_of, rng=None):
    from ..music.features import mu_law_encode

    waves = []
    for j in index:
        d = data[owner[j]]
        start = starts_of[j]
        if rng is not None:  # random sub-window offset: the waveform model needs shift variety
            start = start + rng.uniform(-0.5, 0.5)
        seg = cr._slice_padded(d["samples"], int(round(max(0.0, start) * cr.RATE)), cr.WINDOW_SAMPLES)
        waves.append(mu_law_encode(seg)[None])
    return np.stack(waves).astype(np.float32)


# ---------------------------------------------------------------- training

def eq_augment(stats, shape_columns, strength, rng):
    """Add a random mastering EQ to the spectral-shape features. Rendered MIDI is duller
    and thinner in the bass than produced records; band means in dB shift additively
    under an EQ, so the curve is added in feature space (then re-centred, as the
    features are level-free)."""
    if strength <= 0 or len(shape_columns) == 0:
        return stats
    n, k = len(stats), len(shape_columns)
    pos = np.linspace(-1.0, 1.0, k)
    tilt = rng.uniform(-6, 6, (n, 1)) * pos[None] * strength
    high = rng.uniform(0, 12, (n, 1)) * strength / (1 + np.exp(-(pos[None] - 0.4) * 8))
    low = rng.uniform(0, 12, (n, 1)) * strength / (1 + np.exp((pos[None] + 0.7) * 10))
    curve = tilt + high + low
    out = stats.copy()
    shape = out[:, shape_columns] + curve
    out[:, shape_columns] = shape - shape.mean(axis=1, keepdims=True)
    return out


def shape_columns(groups):
    """Columns of the 'shape' group inside the selected statistics vector."""
    mask = cr.feature_mask(groups)
    shape = cr.feature_mask(["shape"])
    return np.flatnonzero(shape[mask])

def _meta(args):
    return {"kind": cr.KIND, "architecture_version": 1, "front_end": args.front_end,
            "head": args.head, "hidden": args.hidden, "style_names": list(STYLES),
            "window_seconds": cr.WINDOW_SECONDS, "rate": cr.RATE, "fallback_style": "ballet",
            "feature_groups": args.features.split(",") if args.features else list(cr.FEATURE_GROUPS)}


def train_one(args, meta, inputs, labels, owner, data, ckpt_path, log, device):
    import torch

    from ..music.classifier import build_model

    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    model = build_model(meta)
    if args.front_end == "mel":
        # standardise over EQ-augmented copies so augmented shapes are in range
        std_rng = np.random.default_rng(args.seed + 1)
        eq_cols0 = shape_columns(meta["feature_groups"])
        model.set_standardisation(np.concatenate(
            [inputs["stats"], eq_augment(inputs["stats"], eq_cols0, getattr(args, "eq_augment", 0.0), std_rng)]))
    model.to(device)
    opt = torch.optim.Adam(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    start_epoch = 0
    if args.resume and os.path.isfile(ckpt_path):
        ck = torch.load(ckpt_path, map_location=device, weights_only=False)
        model.load_state_dict(ck["model"])
        opt.load_state_dict(ck["optim"])
        start_epoch = ck["epoch"]
        rng.bit_generator.state = ck["np_rng"]
        torch.set_rng_state(ck["torch_rng"])
        log(f"  resumed {os.path.basename(ckpt_path)} at epoch {start_epoch}")
    counts = np.bincount(labels, minlength=len(STYLES)).astype(np.float64)
    class_w = torch.tensor(counts.sum() / np.maximum(counts, 1) / len(STYLES), dtype=torch.float32, device=device)
    loss_fn = torch.nn.CrossEntropyLoss(weight=class_w)
    starts_of = np.concatenate([d["starts"] for d in data]) if args.front_end == "soundnet" else None
    eq_cols = shape_columns(meta["feature_groups"]) if args.front_end == "mel" else []
    eq_strength = getattr(args, "eq_augment", 0.0)
    n = len(labels)
    for epoch in range(start_epoch, args.epochs):
        t0 = time.time()
        model.train()
        order = rng.permutation(n)
        total, correct, seen = 0.0, 0, 0
        for b in range(0, n, args.batch):
            idx = order[b:b + args.batch]
            if len(idx) < 2:
                continue
            y = torch.as_tensor(labels[idx], device=device)
            if args.front_end == "soundnet":
                logits = model(torch.as_tensor(_soundnet_batch(data, owner, idx, starts_of, rng), device=device))
            else:
                stats = torch.as_tensor(eq_augment(inputs["stats"][idx], eq_cols, eq_strength, rng), device=device)
                patches = torch.as_tensor(inputs["patches"][idx], device=device) if args.head == "cnn" else None
                logits = model(stats, patches)
            loss = loss_fn(logits, y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
            correct += int((logits.argmax(1) == y).sum())
            seen += len(idx)
        done = epoch + 1
        bar = "#" * int(20 * done / args.epochs)
        if done % max(1, args.epochs // 10) == 0 or done == args.epochs or args.front_end == "soundnet":
            log(f"  [{bar:<20}] epoch {done}/{args.epochs} loss {total / max(seen, 1):.3f} "
                f"train acc {correct / max(seen, 1):.3f} ({time.time() - t0:.1f} s)")
        torch.save({"model": model.state_dict(), "optim": opt.state_dict(), "epoch": done,
                    "np_rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state()}, ckpt_path)
    model.eval()
    return model.cpu()


def predict(model, meta, inputs, data, owner, batch=64):
    """Window probabilities with the numpy runtime (what users run)."""
    from ..music.classifier import export_arrays

    rt = cr.ClassifierRuntime(export_arrays(model), meta)
    probs = []
    n = len(owner)
    starts_of = np.concatenate([d["starts"] for d in data])
    for b in range(0, n, batch):
        idx = np.arange(b, min(n, b + batch))
        if meta["front_end"] == "soundnet":
            logits = rt.soundnet_logits(_soundnet_batch(data, owner, idx, starts_of))
        else:
            logits = rt.mel_logits(inputs["stats"][idx], inputs["patches"][idx] if meta["head"] == "cnn" else None)
        probs.append(cr.softmax(logits.astype(np.float64)))
    return np.concatenate(probs)


def evaluate(probs, labels, owner):
    """Window- and file-level accuracy (file: mean window probability), per-class file
    accuracy and file confusion matrix (rows: truth, columns: prediction)."""
    k = len(STYLES)
    win_pred = probs.argmax(1)
    files = np.unique(owner)
    file_true = np.array([labels[owner == f][0] for f in files])
    file_pred = np.array([probs[owner == f].mean(0).argmax() for f in files])
    conf = np.zeros((k, k), dtype=int)
    for t, p in zip(file_true, file_pred):
        conf[t, p] += 1
    win_conf = np.zeros((k, k), dtype=int)
    for t, p in zip(labels, win_pred):
        win_conf[t, p] += 1
    per_class = {STYLES[c]: (float(conf[c, c] / conf[c].sum()) if conf[c].sum() else None) for c in range(k)}
    return {"window_acc": float((win_pred == labels).mean()), "file_acc": float((file_pred == file_true).mean()),
            "file_per_class": per_class, "file_confusion": conf.tolist(), "window_confusion": win_conf.tolist(),
            "files": int(len(files)), "windows": int(len(labels))}


def _subset(data, keep):
    return [d for d, k in zip(data, keep) if k]


def _fold_of(group, folds):
    return zlib.crc32(group.encode()) % folds


def run(args):
    import torch

    from ..music.classifier import export_arrays
    from ..music.musicset import load_index
    from ..weights import save_weights

    log = lambda m: print(m, flush=True)  # noqa: E731
    device = args.device or ("cuda" if torch.cuda.is_available() else "cpu")
    torch.set_num_threads(max(1, int(os.environ.get("OMP_NUM_THREADS", "1"))))
    os.makedirs(args.run_dir, exist_ok=True)
    cache_dir = os.path.join(args.run_dir, "cache")
    meta = _meta(args)
    mask = cr.feature_mask(meta["feature_groups"])
    tag = f"{args.front_end}-{args.head}" if args.front_end == "mel" else "soundnet"
    if args.features:
        tag += "-" + args.features.replace(",", "+")
    if args.eq_augment:
        tag += f"-eq{args.eq_augment:g}"
    t_start = time.time()
    items = load_index(args.data)
    by_split = {s: [it for it in items if it["split"] == s] for s in ("train", "heldout_group", "heldout_soundfont")}
    if not by_split["train"]:
        raise DanceError(f"{args.data} has no clips of the 'train' split: rebuild it with scripts/build_music_set.py")
    log(f"classifier {tag} on {device}: " + ", ".join(f"{k} {len(v)} clips" for k, v in by_split.items()))
    sets = {name: load_split(v, args.front_end, args.stride, cache_dir, log) for name, v in by_split.items() if v}
    if args.real_val:
        sets["real"] = load_split(real_val_items(args.real_val), args.front_end, cr.WINDOW_SECONDS, cache_dir, log)
    metrics_path = os.path.join(args.run_dir, f"metrics-{tag}.json")
    report = {"tag": tag, "args": {k: v for k, v in vars(args).items() if k != "run"}, "cv": []}
    if args.resume and os.path.isfile(metrics_path):
        with open(metrics_path) as f:
            report["cv"] = json.load(f).get("cv", [])

    train = sets["train"]
    groups = [d["item"]["group"] for d in train]
    for fold in range(args.folds):
        if any(r["fold"] == fold for r in report["cv"]):
            continue
        test_mask = [_fold_of(g, args.folds) == fold for g in groups]
        if not any(test_mask) or all(test_mask):
            continue
        tr = _subset(train, [not m for m in test_mask])
        te = _subset(train, test_mask)
        x, y, o = stack(tr, args.front_end, mask)
        model = train_one(args, meta, x, y, o, tr, os.path.join(args.run_dir, f"{tag}-fold{fold}.pt"), log, device)
        xt, yt, ot = stack(te, args.front_end, mask)
        res = evaluate(predict(model, meta, xt, te, ot), yt, ot)
        res["fold"] = fold
        report["cv"].append(res)
        log(f"fold {fold + 1}/{args.folds}: window acc {res['window_acc']:.3f}, file acc {res['file_acc']:.3f} "
            f"({res['files']} clips)")
        with open(metrics_path, "w") as f:
            json.dump(report, f, indent=1)
    if report["cv"]:
        accs = [r["window_acc"] for r in report["cv"]]
        report["cv_window_acc_mean"] = float(np.mean(accs))
        report["cv_window_acc_std"] = float(np.std(accs))
        log(f"cross-validation: window acc {np.mean(accs):.3f} +- {np.std(accs):.3f} over {len(accs)} folds")

    x, y, o = stack(train, args.front_end, mask)
    model = train_one(args, meta, x, y, o, train, os.path.join(args.run_dir, f"{tag}-final.pt"), log, device)
    for name in ("train", "heldout_group", "heldout_soundfont", "real"):
        if name in sets:
            xs, ys, os_ = stack(sets[name], args.front_end, mask)
            res = evaluate(predict(model, meta, xs, sets[name], os_), ys, os_)
            report[name] = res
            log(f"{name:18s} window acc {res['window_acc']:.3f}  file acc {res['file_acc']:.3f}  "
                f"per class {json.dumps(res['file_per_class'])}  confusion {res['file_confusion']}")
    report["wall_seconds"] = time.time() - t_start
    meta["metrics"] = {k: report[k] for k in ("heldout_group", "heldout_soundfont", "real") if k in report}
    meta["metrics"]["cv_window_acc_mean"] = report.get("cv_window_acc_mean")
    save_weights(args.out, export_arrays(model), meta)
    with open(metrics_path, "w") as f:
        json.dump(report, f, indent=1)
    log(f"wrote {args.out} ({report['wall_seconds']:.0f} s); metrics in {metrics_path}")
    return 0

