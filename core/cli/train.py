"""`python -m core train gan|classifier|lifter|equaliser ...`. Each trainer module provides
`add_train_parser(subparsers)` and imports torch only inside its functions, so the
command line starts fast for everyone else."""

import importlib
import importlib.util

TRAINERS = {
    "gan": "..train.gan",
    "classifier": "..train.classifier",
    "lifter": "..train.lifter",
    "equaliser": "..train.equaliser",
}


def add_parser(sub):
    parser = sub.add_parser("train", help="train a model (needs torch)")
    train_sub = parser.add_subparsers(dest="what", required=True, metavar="MODEL")
    for module_name in TRAINERS.values():
        try:
            module = importlib.import_module(module_name, __package__)
        except ModuleNotFoundError as exc:
            if exc.name != importlib.util.resolve_name(module_name, __package__):
                raise
            continue  # a trainer this build does not include
        module.add_train_parser(train_sub)
