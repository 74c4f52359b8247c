"""The ``electrolocation`` command.

Each sub-command lives in its own module exposing ``register(subparsers)``; handlers import the
heavy parts (matplotlib, the engine) lazily so that ``--help`` stays fast.

:func:`main` installs the SIGINT and SIGTERM handlers (:class:`._signals.SignalGuard`) before
anything else and maps every way a command can end onto the exit statuses of
:mod:`._exit` (the one table, shown by ``--help``): errors raised on purpose by the package are
printed as one line on stderr, never as a traceback; an unexpected exception prints one line
and the path of its full traceback (``traceback.txt`` in the results folder when the command
got that far, else a temporary file).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import traceback
from collections.abc import Sequence
from pathlib import Path

from .. import __version__
from ..errors import HardwareError, interruption
from . import design, evaluate, figures, image, rig, robust, run, scene, study, sweep
from ._exit import ExitStatus, epilog, status_for
from ._signals import SignalGuard

__all__ = ["build_parser", "main"]

_COMMANDS = (run, design, image, figures, rig, robust, scene, study, sweep, evaluate)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``electrolocation`` command."""
    parser = argparse.ArgumentParser(
        prog="electrolocation",
        description="Electric images, wide-field integration and electrolocation navigation.",
        epilog=epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    subparsers.required = True
    for module in _COMMANDS:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (see ``electrolocation --help``).
    """
    # The command owns its process: numba's OpenMP workers, which by default spin after every
    # parallel region and take a core from the serial BLAS calls and solver threads that
    # follow, sleep instead (a warm `run field-conductive`: 13.9 s instead of 15.3 s, 2 cores).
    # Read when numba first runs a parallel kernel, so it is set before any command; a policy
    # the user set is kept.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    with SignalGuard() as guard:
        args = argparse.Namespace(command=None)
        try:
            args = build_parser().parse_args(argv)
            args.signals = guard
            status = int(args.handler(args) or 0)
            guard.settle()  # from here on a signal does not turn a finished run into an error
        except (Exception, KeyboardInterrupt) as error:
            guard.settle()
            status = _report(args, error)
        return status


def _report(args: argparse.Namespace, error: BaseException) -> int:
    """Print one line (or the device's check) for ``error``; return its exit status."""
    name = "electrolocation" + "".join(
        f" {part}" for part in (args.command, getattr(args, "rig_command", None),
                                getattr(args, "action", None)) if isinstance(part, str))
    status = status_for(error)
    if status in (ExitStatus.INTERRUPTED, ExitStatus.TERMINATED):
        interrupt = interruption(error)
        what = getattr(interrupt, "signal_name", "SIGINT")
        print(f"{name}: interrupted ({what}); stopped", file=sys.stderr)
        return int(status)
    if status is ExitStatus.DEVICE:
        check = getattr(error, "check", "")
        print(f"{name}: device fault: {error}" + (f"\n  check: {check}" if check else ""),
              file=sys.stderr)
        return int(status)
    if status is not None:
        message = str(error)
        if isinstance(error, HardwareError) and error.check and error.check not in message:
            message += f"; {error.check}"
        print(f"{name}: error: {message}", file=sys.stderr)
        return int(status)
    path = _save_traceback(getattr(args, "results", None), error)
    print(f"{name}: internal error: {type(error).__name__}: {error} (a bug; please report "
          f"it); full traceback in {path}", file=sys.stderr)
    return int(ExitStatus.INTERNAL)


def _save_traceback(folder: Path | None, error: BaseException) -> str:
    """Write the traceback to ``folder/traceback.txt`` (or a temporary file); return its path."""
    text = "".join(traceback.format_exception(error))
    if folder is not None:
        try:
            from ..results.folder import atomic_write_text

            return str(atomic_write_text(Path(folder) / "traceback.txt", text))
        except OSError:
            pass
    fd, name = tempfile.mkstemp(prefix="electrolocation-traceback-", suffix=".txt")
    with os.fdopen(fd, "w", encoding="utf-8") as stream:
        stream.write(text)
    return name


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
