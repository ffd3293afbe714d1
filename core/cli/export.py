"""`python -m core export RUN_DIR/checkpoint [MORE_CHECKPOINTS ...] --out assets/weights/generator.npz
[--recalibrate]`"""

from ..errors import DanceError


def add_parser(sub):
    p = sub.add_parser("export", help="export a trained generator checkpoint to .npz (numpy runtime)")
    p.add_argument("checkpoint", nargs="+",
                   help="run folder, RUN/checkpoint or RUN/checkpoint.pt; several (e.g. RUN/epochs/ep50.pt ... "
                        "ep59.pt) export the average of their generators' weights, with batch-norm statistics "
                        "measured afresh on it (core/train/average.py); a --tune-style run's epochs keep their "
                        "parent's, which the tune leaves alone")
    p.add_argument("--out", required=True, help="output .npz")
    p.add_argument("--recalibrate", action="store_true",
                   help="measure the batch-norm statistics afresh (dropout off) also for a single checkpoint")
    p.add_argument("--seed", type=int, default=0, help="seed of the recalibration noise")
    p.set_defaults(run=run)


def run(args):
    from ..motion.models import (
        Generator,
        architecture_of,
        filter_taps_of,
        has_style_norms,
    )
    from ..train.average import average_states, recalibrate_generator
    from ..train.export import export_generator, filter_description
    from ..train.gan import SETTINGS_BEFORE_THEY_EXISTED, load_checkpoint

    if not args.out.endswith(".npz"):
        raise DanceError(f"--out must end in .npz: {args.out}")
    states = [load_checkpoint(path) for path in args.checkpoint]
    state = states[-1]
    config = state["config"]
    for path, other in zip(args.checkpoint, states):
        if other["style_names"] != state["style_names"] or architecture_of(other["G"]) != architecture_of(state["G"]) \
                or other["config"].get("width") != config.get("width") \
                or has_style_norms(other["G"]) != has_style_norms(state["G"]):
            raise DanceError(f"{path} holds a different generator than {args.checkpoint[-1]} (styles, width, "
                             "architecture or style norms): average checkpoints of one run only")
    taps = filter_taps_of(state["G"])
    generator = Generator(len(state["style_names"]), width=config["width"], version=architecture_of(state["G"]),
                          filter_taps=taps, style_norms=has_style_norms(state["G"]))
    try:
        generator.load_state_dict(average_states([s["G"] for s in states]) if len(states) > 1 else state["G"])
    except ValueError as exc:
        raise DanceError(f"cannot average these checkpoints: {exc}") from None
    # a --tune-style run trains with batch norm frozen: every epoch holds its parent's statistics,
    # and measuring them again on the average would change the styles the tune left alone
    recalibrate = args.recalibrate or (len(states) > 1 and not config.get("tune_style"))
    if recalibrate:
        recalibrate_generator(generator, seed=args.seed)
    generator.eval()
    epochs = sorted(int(s["epoch"]) for s in states)
    extra = {"trained": True, "epochs": epochs[-1], "training": {k: config[k] for k in
             ("seed", "batch_size", "windows_per_epoch", "stride") if k in config}}
    # which trials it never saw: evaluations and the equaliser's fit read this
    extra["training"]["split"] = config.get("split", SETTINGS_BEFORE_THEY_EXISTED["split"])
    if config.get("tune_style") and config.get("anchor_weight"):  # every weight moved: a whole network
        extra["training"]["anchored_tune"] = {"style": config["tune_style"], "anchor_weight": config["anchor_weight"],
                                              **({"anchor_from": config["anchor_from"]} if config.get("anchor_from") else {})}
    elif config.get("tune_style"):  # only this style's embedding (and style norms) moved from the parent
        extra["training"]["tuned_style"] = config["tune_style"]
    if len(states) > 1:
        extra["averaged_epochs"] = epochs
    if recalibrate:
        extra["batch_norm"] = "recalibrated (dropout off)"
    if taps is not None:
        extra["output_filter"] = filter_description(taps, config["fps"], config.get("output_filter_share"))
    export_generator(generator, args.out, state["style_names"], fps=config["fps"],
                     normalisation={"method": config["normalisation"]}, extra=extra)
    what = f"epoch {epochs[0]}" if len(epochs) == 1 else f"average of epochs {', '.join(map(str, epochs))}"
    print(f"wrote {args.out} ({', '.join(state['style_names'])}, {what})")
    return 0
