"""`python -m core <command>`: each command lives in its own module with
`add_parser(subparsers)` and `run(args) -> int`."""

import argparse
import importlib
import sys

from ..errors import DanceError

# command name -> module (relative to core.cli) that implements it
COMMANDS = {
    "generate": ".generate",
    "train": ".train",
    "data": ".data",
    "classify": ".classify",
    "export": ".export",
    "evaluate": ".evaluate",
    "bench": ".bench",
    "merge": ".merge",
    "compare": ".compare",
}


def build_parser():
    parser = argparse.ArgumentParser(prog="python -m core", description="Music to Dance command line")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(module_name, __package__)
        module.add_parser(sub)
    return parser


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except DanceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
