"""The ``electrolocation`` command.

Each sub-command lives in its own module exposing ``register(subparsers)``; handlers import the
heavy parts (matplotlib, the engine) lazily so that ``--help`` stays fast. Errors raised on purpose
by the package are printed as one line on stderr with exit status 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .. import __version__
from ..errors import ElectrolocationError
from . import design, figures, image, rig, robust, run, scene

__all__ = ["build_parser", "main"]

_COMMANDS = (run, design, image, figures, rig, robust, scene)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``electrolocation`` command."""
    parser = argparse.ArgumentParser(
        prog="electrolocation",
        description="Electric images, wide-field integration and electrolocation navigation.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for module in _COMMANDS:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except ElectrolocationError as error:
        print(f"electrolocation {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"electrolocation {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
