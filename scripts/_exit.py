"""How the scripts end: main()'s return value is the exit status, and bad input (a
DanceError) is one line on stderr and status 2, never a traceback. Import it after the
script has put the repository root on sys.path."""

import sys

from core.errors import DanceError


def run(main):
    try:
        sys.exit(main())
    except DanceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
