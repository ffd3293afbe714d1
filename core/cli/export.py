"""`python -m core export RUN_DIR/checkpoint --out assets/weights/generator.npz`"""

from ..errors import DanceError


def add_parser(sub):
    p = sub.add_parser("export", help="export a trained generator checkpoint to .npz (numpy runtime)")
    p.add_argument("checkpoint", help="run folder, RUN/checkpoint or RUN/checkpoint.pt")
    p.add_argument("--out", required=True, help="output .npz")
    p.set_defaults(run=run)


def run(args):
    from ..motion.models import Generator, architecture_of, filter_taps_of
    from ..train.export import export_generator, filter_description
    from ..train.gan import load_checkpoint

    if not args.out.endswith(".npz"):
        raise DanceError(f"--out must end in .npz: {args.out}")
    state = load_checkpoint(args.checkpoint)
    config = state["config"]
    taps = filter_taps_of(state["G"])
    generator = Generator(len(state["style_names"]), width=config["width"], version=architecture_of(state["G"]),
                          filter_taps=taps)
    generator.load_state_dict(state["G"])
    generator.eval()
    extra = {"trained": True, "epochs": int(state["epoch"]), "training": {k: config[k] for k in
             ("seed", "batch_size", "windows_per_epoch", "stride") if k in config}}
    if taps is not None:
        extra["output_filter"] = filter_description(taps, config["fps"], config.get("output_filter_share"))
    export_generator(generator, args.out, state["style_names"], fps=config["fps"],
                     normalisation={"method": config["normalisation"]}, extra=extra)
    print(f"wrote {args.out} ({', '.join(state['style_names'])}, epoch {state['epoch']})")
    return 0
