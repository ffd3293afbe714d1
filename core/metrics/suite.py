"""Every metric of the evaluation, for real held-out windows and generated dances, with
the real data's own value beside each generated one. Returns one JSON-ready dict (the
report's source) plus the arrays the plots need."""

import os

import numpy as np

from ..errors import DanceError
from .beats import beat_alignment_report, music_beats_from_audio
from .diversity import diversity, multimodality
from .feet import foot_skating_2d, foot_skating_3d, foot_sliding_3d, physical_foot_contact
from .kinetic import kinetic_features, kinetic_fid
from .learned import split_by_group
from .lifting_error import depth_flip_rate, mpjpe, pa_mpjpe
from .smoothness import bone_length_cv, high_frequency_ratio, mean_jerk

AUDIO_EXTENSIONS = (".wav", ".flac", ".ogg", ".mp3")


def _subsample(idx, count, seed):
    idx = np.asarray(idx)
    if len(idx) <= count:
        return idx
    return np.sort(np.random.default_rng(seed).choice(idx, size=count, replace=False))


def _pooled_skating(results):
    contact = sum(r["contact_frames"] for r in results)
    skating = sum(r["skating_frames"] for r in results)
    return {"ratio": skating / contact if contact else 0.0, "contact_frames": contact, "skating_frames": skating}


def _nanmean(values):
    values = np.asarray(values, dtype=np.float64)
    values = values[np.isfinite(values)]
    return float(values.mean()) if len(values) else None


def motion_statistics(windows, fps, joints3d=None):
    """Per-set summaries of the training-free motion metrics (2D, and 3D if given)."""
    out = {
        "foot_skating_2d": _pooled_skating([foot_skating_2d(w, fps) for w in windows]),
        "jerk": _nanmean([mean_jerk(w, fps) for w in windows]),
        "high_frequency_ratio": _nanmean([high_frequency_ratio(w, fps) for w in windows]),
    }
    if joints3d is not None:
        out["foot_skating_3d"] = _pooled_skating([foot_skating_3d(j, fps) for j in joints3d])
        out["foot_sliding_3d"] = _pooled_skating([foot_sliding_3d(j, fps) for j in joints3d])
        out["physical_foot_contact"] = _nanmean([physical_foot_contact(j, fps) for j in joints3d])
        out["bone_length_cv"] = _nanmean([bone_length_cv(j) for j in joints3d])
    return out


def lift_windows(windows, fps, target_lengths=None, camera="generator"):
    """Lift (M, T, 25, 2) windows; `camera` names the view they were seen by
    (core.lift.perspective): "generator" for generated dances, "level" for the real
    windows, which core.metrics.real_data sees with a level orthographic camera."""
    from ..lift.lifting import DEFAULT_REST_JOINTS, LiftOptions, bone_lengths, lift

    lengths = bone_lengths(DEFAULT_REST_JOINTS) if target_lengths is None else target_lengths
    options = LiftOptions(camera=camera)
    return np.stack([lift(w, lengths if np.ndim(lengths) == 1 else lengths[i], fps, options).joints
                     for i, w in enumerate(windows)])


def lifting_error(windows2d, joints3d, styles, style_names, fps):
    """Lift the real 2D windows (onto the true skeleton's bone lengths) and compare with
    the motion capture they were projected from, turned as their camera saw it
    (real_data.frontal_windows: each window from the dancer's mean facing)."""
    from ..data.body25 import facing_front
    from ..lift.lifting import bone_lengths

    lengths = np.median(bone_lengths(joints3d), axis=1)  # (M, 24) per window
    lifted = lift_windows(windows2d, fps, lengths, camera="level")
    truth = [facing_front(t) for t in joints3d]
    per = [(mpjpe(p, t), pa_mpjpe(p, t), depth_flip_rate(p, t)) for p, t in zip(lifted, truth)]
    per = np.array(per)

    def summary(mask):
        return {"mpjpe_m": float(per[mask, 0].mean()), "pa_mpjpe_m": float(per[mask, 1].mean()),
                "depth_flip_rate": float(per[mask, 2].mean()), "windows": int(mask.sum())}

    result = {"all": summary(np.ones(len(per), bool))}
    for s, name in enumerate(style_names):
        if (styles == s).any():
            result[name] = summary(styles == s)
    return result


def kinetic_block(real, gen, style_names, seed):
    """Kinetic FID per style and overall: FID_k(H1, G) vs the real FID_k(H1, H2), H1/H2
    the two clip-disjoint halves of the real windows, G subsampled to |H2|."""
    kr = np.stack([kinetic_features(w, real["fps"]) for w in real["windows"]])
    kg = np.stack([kinetic_features(w, real["fps"]) for w in gen["windows"]])
    h1, h2 = split_by_group(real["styles"], real.get("groups"), seed, fractions=(0.5, 0.5))
    out = {}
    for s, name in ([(None, "all")] + [(i, n) for i, n in enumerate(style_names)]):
        a = h1 if s is None else h1[real["styles"][h1] == s]
        b = h2 if s is None else h2[real["styles"][h2] == s]
        g = np.arange(len(kg)) if s is None else np.nonzero(gen["styles"] == s)[0]
        if len(a) < 2 or len(b) < 2:
            continue
        g = _subsample(g, len(b), seed)
        out[name] = {"generated": kinetic_fid(kr[a], kg[g]) if len(g) >= 2 else None,
                     "real": kinetic_fid(kr[a], kr[b]), "windows_real": int(len(a) + len(b)),
                     "windows_generated": int(len(g))}
    mean, std = kr.mean(axis=0), np.where(kr.std(axis=0) > 1e-12, kr.std(axis=0), 1.0)
    return out, (kr - mean) / std, (kg - mean) / std


def multimodality_groups(features, gen):
    """Windows at the same position of dances made for the same song (and style) with
    different seeds."""
    keys = {}
    for row, (d, k) in enumerate(zip(gen["dance"], gen["index"])):
        keys.setdefault((gen["music"][d], int(gen["styles"][row]), int(k)), []).append(row)
    return [features[rows] for rows in keys.values() if len(rows) >= 2]


def find_music(music_dir, key):
    if not music_dir:
        return None
    for root, _, files in os.walk(music_dir):
        for f in sorted(files):
            stem, ext = os.path.splitext(f)
            if stem == key and ext.lower() in AUDIO_EXTENSIONS:
                return os.path.join(root, f)
    return None


def beat_block(dances, music_dir, seed, progress=print):
    """BAS per dance against the beats a real tracker finds in its song."""
    if not music_dir:
        return {"skipped": "no --music folder given: beat alignment needs the songs"}, []
    from ..music.decode import decode_audio

    beats_cache, rows = {}, []
    for dance in dances:
        path = find_music(music_dir, dance["music"])
        if path is None:
            continue
        if path not in beats_cache:
            samples, rate = decode_audio(path, 16000)
            beats_cache[path] = music_beats_from_audio(samples, rate)
        report = beat_alignment_report(beats_cache[path], dance["poses"], dance["fps"], seed)
        report.update(dance=os.path.basename(dance["path"]), music=path)
        rows.append(report)
    if not rows:
        return {"skipped": f"no song in {music_dir} matches a dance's name (SONG_seedN.npz needs SONG.wav/.flac/...)"}, []
    keys = ("music_average", "motion_average", "chance_music_average", "chance_motion_average")
    summary = {k: float(np.mean([r[k] for r in rows])) for k in keys}
    summary["dances"] = len(rows)
    summary["real"] = "not available: the motion capture has no music"
    progress(f"beat alignment over {len(rows)} dances: {summary['music_average']:.3f} "
             f"(chance {summary['chance_music_average']:.3f})")
    return summary, rows


def quality_block(training_trials, held_out, gen, names, fps, seed, progress=print):
    """The motion-quality check (core.metrics.quality) against the held-out trials and,
    beside it, against the training trials; style recognition by the independent linear
    classifier (the ST-GCN's is GAN-test above)."""
    from .quality import classifier_recalls, format_report, motion_quality

    recalls = classifier_recalls(training_trials, held_out, gen, names, fps, seed, stgcn=False, progress=progress)
    out = {}
    for reference in ("val", "train"):
        report = motion_quality(training_trials, held_out, gen, names, fps, seed=seed, reference=reference,
                                recalls=recalls, progress=progress)
        report["table"] = format_report(report)
        out["held_out" if reference == "val" else "training_trials"] = report
    return out


def evaluate(real, dances, music_dir=None, repeats=5, epochs=12, seed=0, shrinkage="auto",
             learned=True, progress=print, checkpoint=None, training_trials=None):
    """`real`: the reference windows (by default the held-out trials); `training_trials`:
    the other real trials (those the generator learned from), which train the classifiers
    and give the numbers reported beside the held-out ones."""
    from .dances import dance_windows

    fps, names = real["fps"], real["style_names"]
    gen = dance_windows(dances, fps, names)
    gen["music"] = [d["music"] for d in dances]
    results = {
        "settings": {"fps": fps, "repeats": repeats, "epochs": epochs, "seed": seed, "shrinkage": shrinkage,
                     "real_source": real.get("source"), "style_names": names},
        "counts": {"real_windows": int(len(real["windows"])), "generated_dances": len(dances),
                   "generated_windows": int(len(gen["windows"])), "generated_windows_dropped": gen["dropped"],
                   "real_windows_per_style": {n: int((real["styles"] == i).sum()) for i, n in enumerate(names)},
                   "generated_windows_per_style": {n: int((gen["styles"] == i).sum()) for i, n in enumerate(names)}},
    }
    progress("kinetic features ...")
    results["kinetic_fid"], kin_real, kin_gen = kinetic_block(real, gen, names, seed)
    feature_sets = {"kinetic": (kin_real, kin_gen)}
    extra = {}
    if learned:
        from .learned import learned_metrics

        results["learned"], first = learned_metrics(
            {"windows": real["windows"], "styles": real["styles"], "groups": real.get("groups")},
            {"windows": gen["windows"], "styles": gen["styles"]}, names, repeats=repeats, seed=seed,
            epochs=epochs, shrinkage=shrinkage, progress=progress, checkpoint=checkpoint,
            classifier_set=training_trials)
        feature_sets["learned"] = (first["real"], first["generated"])
    results["diversity"] = {}
    results["multimodality"] = {}
    for kind, (fr, fg) in feature_sets.items():
        n = min(len(fr), len(fg))
        results["diversity"][kind] = {"real": diversity(fr[_subsample(np.arange(len(fr)), n, seed)]),
                                      "generated": diversity(fg[_subsample(np.arange(len(fg)), n, seed)])}
        groups = multimodality_groups(fg, gen)
        results["multimodality"][kind] = {
            "generated": multimodality(groups) if groups else None,
            "real": "not available: no song was danced twice in the real data",
            "groups": len(groups)}

    progress("motion statistics and lifting ...")
    real_lifted = lift_windows(real["windows"], fps, camera="level")
    gen_lifted = lift_windows(gen["windows"], fps)
    results["motion"] = {"real": motion_statistics(real["windows"], fps, real_lifted),
                         "generated": motion_statistics(gen["windows"], fps, gen_lifted)}
    per_style = {}
    for s, name in enumerate(names):
        r, g = real["styles"] == s, gen["styles"] == s
        if r.any() and g.any():
            per_style[name] = {"real": motion_statistics(real["windows"][r], fps, real_lifted[r]),
                               "generated": motion_statistics(gen["windows"][g], fps, gen_lifted[g])}
    results["motion_per_style"] = per_style
    if real.get("joints3d") is not None:
        truth = np.asarray(real["joints3d"])
        results["motion"]["real_mocap_3d"] = {
            "foot_skating_3d": _pooled_skating([foot_skating_3d(j, fps, ground="auto") for j in truth]),
            "foot_sliding_3d": _pooled_skating([foot_sliding_3d(j, fps, ground="auto") for j in truth]),
            "physical_foot_contact": _nanmean([physical_foot_contact(j, fps) for j in truth]),
            "bone_length_cv": _nanmean([bone_length_cv(j) for j in truth])}
        results["lifting_error"] = lifting_error(real["windows"], truth, real["styles"], names, fps)
    else:
        results["lifting_error"] = {"skipped": "the real data has no 3D ground truth (joints3d)"}
    if training_trials is not None:
        progress("motion-quality check (held-out and training trials, independent classifier) ...")
        results["quality"] = quality_block(training_trials, real, gen, names, fps, seed, progress)
    results["beat_alignment"], beat_rows = beat_block(dances, music_dir, seed, progress)
    extra.update(gen=gen, beat_rows=beat_rows, dances=dances)
    return results, extra


def check_styles(real, dances):
    names = set(real["style_names"])
    made = {n for d in dances for n in d["style_names"]}
    if not names & made:
        raise DanceError(f"the generated dances' styles ({', '.join(sorted(made))}) share none with the real data "
                         f"({', '.join(sorted(names))})")
