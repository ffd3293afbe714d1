"""`python -m core evaluate --real DATA --generated DIR | --weights W [--music DIR] [--out REPORT_DIR]`

Computes the paper's metrics (learned-feature FID, GAN-train, GAN-test) and the field's
(kinetic FID, beat alignment, diversity, multimodality, foot skating, jerk, high-
frequency power, bone-length variation, lifting error), each beside the real data's
own value, and writes report.md, metrics.json and PNG plots to the output folder."""

import os
import time

from ..errors import DanceError
from ..paths import ROOT

DEFAULT_OUT = os.path.join(ROOT, "runs", "evaluation")


def add_parser(sub):
    p = sub.add_parser("evaluate", help="evaluate generated dances against real data (report with tables and plots)")
    p.add_argument("--real", required=True,
                   help="real held-out data: a folder of CMU .asf/.amc dance trials, or a windows .npz "
                        "(windows (M,64,25,2), styles, style_names, fps; optional groups, joints3d)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--generated", help="folder of dances written by `python -m core generate` (SONG_seedN.npz)")
    src.add_argument("--weights", help="generator weights: generate the dances here (see --music, --seeds)")
    p.add_argument("--music", default=None, help="folder of the songs (SONG.wav/.flac/...): beat alignment, and "
                   "the music --weights dances to")
    p.add_argument("--reference", choices=["auto", "val", "train", "all"], default="auto",
                   help="with a CMU --real folder: compare with the trials the GAN trainer holds out (val: never "
                        "trained on), with its training trials, or with all; the other trials train the classifiers "
                        "and give the numbers reported beside. auto (default): val for a CMU folder, all for a "
                        "windows .npz (it has no trial split)")
    p.add_argument("--split", choices=["auto", "matched", "random"], default="auto",
                   help="with --reference val/train: the split rule whose held-out trials are meant (core.data."
                        "dataset.SPLIT_RULES). auto (default): the one --weights was trained with (its metadata); "
                        "with --generated, the trainer's default, matched")
    p.add_argument("--out", default=DEFAULT_OUT, help=f"report folder (default {DEFAULT_OUT})")
    p.add_argument("--fps", type=float, default=24.0, help="frame rate all sequences are compared at")
    p.add_argument("--repeats", type=int, default=5, help="times the ST-GCN feature classifier is trained (paper: 50)")
    p.add_argument("--epochs", type=int, default=12, help="epochs of each classifier training")
    p.add_argument("--seed", type=int, default=0, help="seed of splits, subsampling and classifier training")
    p.add_argument("--shrinkage", default="auto", help="covariance shrinkage for FID: 'auto' (Ledoit-Wolf) or 0..1")
    p.add_argument("--no-learned", action="store_true", help="skip the classifier-based metrics (no torch needed)")
    p.add_argument("--seeds", type=int, default=2, help="with --weights: dances per song and style (multimodality)")
    p.add_argument("--max-songs", type=int, default=8, help="with --weights: songs taken from --music")
    p.add_argument("--duration", type=float, default=30.0, help="with --weights and no --music: seconds per dance")
    p.add_argument("--threads", type=int, default=1, help="torch threads")
    p.set_defaults(run=run)


def _shrinkage(text):
    if text == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.0 <= value <= 1.0:
        raise DanceError(f"--shrinkage must be 'auto' or a number from 0 to 1, got {text}")
    return value


def _songs(music_dir, limit):
    from ..metrics.suite import AUDIO_EXTENSIONS

    if not os.path.isdir(music_dir):
        raise DanceError(f"--music {music_dir} is not a folder")
    found = sorted(os.path.join(r, f) for r, _, files in os.walk(music_dir) for f in files
                   if f.lower().endswith(AUDIO_EXTENSIONS))
    if not found:
        raise DanceError(f"--music {music_dir} holds no .wav/.flac/.ogg/.mp3 songs")
    # spread the picks over sub-folders (one per genre, typically) instead of taking the first folder's
    step = max(1, len(found) / float(limit))
    return [found[int(i * step)] for i in range(min(limit, len(found)))]


def generate_dances(args, style_names, folder, progress=print):
    """Dances of the model in each style the real data has, --seeds seeds each, for each
    song (or for --duration seconds of silence without --music), saved as npz; synchronised
    to each song's beats like `python -m core generate`."""
    from ..motion.generate import generate_dance
    from ..music.beats import track
    from ..music.decode import decode_audio
    from ..music.timeline import single_style
    from .generate import load_generator

    runtime = load_generator(args.weights)
    styles = [s for s in runtime.style_names if s in style_names]
    if not styles:
        raise DanceError(f"{args.weights} knows the styles {', '.join(runtime.style_names)}, none of which the real "
                         f"data has ({', '.join(style_names)})")
    songs = _songs(args.music, args.max_songs) if args.music else [None]
    os.makedirs(folder, exist_ok=True)
    paths = []
    for song in songs:
        if song is None:
            name, duration, beats = "no_music", args.duration, None
        else:
            name = os.path.splitext(os.path.basename(song))[0]
            samples, rate = decode_audio(song, 16000)
            duration = len(samples) / float(rate)
            beats = track(samples, rate)  # on the beat, as `python -m core generate` dances by default
        for style in styles:
            for seed in range(args.seeds):
                dance = generate_dance(runtime, duration, seed, single_style(duration, style), fps=args.fps,
                                       beats=beats)
                path = os.path.join(folder, f"{name}__{style}_seed{seed}.npz")
                dance.save(path)
                paths.append(path)
        progress(f"generated {name}: {len(styles)} styles x {args.seeds} seeds, {duration:.0f} s each")
    return paths


def reference_split(real, source, reference, split_rule="matched"):
    """(reference windows, the other trials or None) for --reference; the held-out trials
    are those of `split_rule`."""
    from ..metrics.real_data import gan_validation_groups, select_groups

    if reference == "auto":
        reference = "val" if os.path.isdir(source) else "all"
    if reference == "all":
        return real, None
    if not os.path.isdir(source):
        raise DanceError(f"--reference {reference} needs --real to be the CMU folder the generator was trained on "
                         f"(to know its held-out trials); {source} is a file: pass --reference all")
    held_out = gan_validation_groups(source, split_rule=split_rule)
    val, train = select_groups(real, held_out, keep=True), select_groups(real, held_out, keep=False)
    if not len(val["windows"]) or not len(train["windows"]):
        raise DanceError(f"{source}: the held-out trials ({', '.join(sorted(held_out))}) leave no real windows on one "
                         "side: pass --reference all")
    print(f"reference: {'held-out' if reference == 'val' else 'training'} trials ({len(val['windows'])} held-out, "
          f"{len(train['windows'])} training windows)")
    return (val, train) if reference == "val" else (train, val)


def split_rule_of(args):
    """--split, with auto resolved: the rule --weights was trained with, else the trainer's default."""
    from ..metrics.real_data import training_split
    from .generate import load_generator

    if args.split != "auto":
        return args.split
    if args.weights:
        return training_split(load_generator(args.weights).meta)
    return "matched"


def run(args):
    from ..metrics.dances import load_dance_folder
    from ..metrics.real_data import load_real
    from ..metrics.report import write_report
    from ..metrics.suite import check_styles, evaluate

    shrinkage = _shrinkage(args.shrinkage)
    if args.repeats < 1 or args.epochs < 1:
        raise DanceError("--repeats and --epochs must be at least 1")
    if not args.no_learned:
        import torch

        torch.set_num_threads(max(1, args.threads))
    start = time.time()
    real = load_real(args.real, args.fps)
    print(f"real data: {len(real['windows'])} windows ({', '.join(real['style_names'])}) in {time.time() - start:.0f} s")
    real, training_trials = reference_split(real, args.real, args.reference, split_rule_of(args))
    generated = args.generated
    if args.weights:
        generated = os.path.join(args.out, "generated")
        generate_dances(args, real["style_names"], generated)
    dances = load_dance_folder(generated)
    check_styles(real, dances)
    results, extra = evaluate(real, dances, music_dir=args.music, repeats=args.repeats, epochs=args.epochs,
                              seed=args.seed, shrinkage=shrinkage, learned=not args.no_learned,
                              checkpoint=os.path.join(args.out, "learned_checkpoint"), training_trials=training_trials)
    results["settings"]["reference"] = args.reference if args.reference != "auto" else (
        "val" if os.path.isdir(args.real) else "all")
    results["settings"]["generated"] = os.path.abspath(generated)
    results["settings"]["seconds"] = round(time.time() - start, 1)
    path = write_report(args.out, results, real, extra, seed=args.seed)
    print(f"wrote {path} and metrics.json in {time.time() - start:.0f} s")
    return 0
