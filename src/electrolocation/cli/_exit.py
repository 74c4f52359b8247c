"""The exit statuses of the ``electrolocation`` command: the one table.

Every handler returns one of :class:`ExitStatus`; :func:`electrolocation.cli.main` maps
exceptions onto them (:func:`status_for`). The ``--help`` epilog (:func:`epilog`) and the table
in ``README.md`` are written from :data:`TABLE` (``tests/cli/test_exit_codes.py`` checks the
README against it).
"""

from __future__ import annotations

import enum

from ..errors import (
    CalibrationError,
    DriverMissingError,
    ElectrolocationError,
    HardwareError,
    interruption,
)

__all__ = ["TABLE", "ExitStatus", "epilog", "markdown_table", "result_status", "status_for"]


class ExitStatus(enum.IntEnum):
    """What the process's exit status means."""

    #: Done; every trajectory (or trial) met its goal.
    OK = 0
    #: The run worked but its own result failed: a trajectory collided or did not converge.
    FAILED = 1
    #: Usage or input error: bad arguments, scenario, configuration or ``--out``.
    USAGE = 2
    #: A device fault (the rig held the stage and cut the motors first).
    DEVICE = 3
    #: An unexpected internal error (a bug): one line on stderr and the traceback's path.
    INTERNAL = 70
    #: Interrupted by SIGINT (Ctrl-C); a rig was made safe first.
    INTERRUPTED = 130
    #: Terminated by SIGTERM (systemd, docker, CI); a rig was made safe first.
    TERMINATED = 143


#: (status, meaning) rows, in order: the source of ``--help`` and of the README's table.
TABLE: tuple[tuple[ExitStatus, str], ...] = (
    (ExitStatus.OK, "success"),
    (ExitStatus.FAILED, "the run's own result failed (a trajectory collided or did not "
     "converge)"),
    (ExitStatus.USAGE, "usage or input error (arguments, scenario, configuration, --out); "
     "no traceback"),
    (ExitStatus.DEVICE, "device fault (the rig held the stage and cut the motors first)"),
    (ExitStatus.INTERNAL, "internal error (a bug): one line, and the path of the full "
     "traceback (in the results folder, else a temporary file)"),
    (ExitStatus.INTERRUPTED, "interrupted by SIGINT (Ctrl-C); a rig is made safe first"),
    (ExitStatus.TERMINATED, "terminated by SIGTERM; a rig is made safe first"),
)


def epilog() -> str:
    """The exit-status section of ``electrolocation --help``.

    Returns
    -------
    str
        One line per status.
    """
    lines = ["exit status:"]
    lines += [f"  {int(status):<4} {meaning}" for status, meaning in TABLE]
    return "\n".join(lines)


def markdown_table() -> str:
    """The exit-status table as Markdown (as the README shows it).

    Returns
    -------
    str
        A two-column table, status and meaning.
    """
    lines = ["| status | meaning |", "|---|---|"]
    lines += [f"| {int(status)} | {meaning} |" for status, meaning in TABLE]
    return "\n".join(lines)


def status_for(error: BaseException) -> ExitStatus | None:
    """The exit status an exception stands for, or None for an unexpected one.

    Parameters
    ----------
    error : BaseException
        The exception that ended the command.

    Returns
    -------
    ExitStatus or None
        ``INTERRUPTED``/``TERMINATED`` for an interrupt (also one wrapped in a
        ``SystemError`` by compiled code), ``DEVICE`` for a
        :class:`~electrolocation.errors.HardwareError` (a missing driver or calibration
        file is ``USAGE``: the set-up, not a device, is wrong), ``USAGE`` for any other error
        of the package, None otherwise (a bug: ``INTERNAL``).
    """
    interrupt = interruption(error)
    if interrupt is not None:
        code = getattr(interrupt, "exit_status", int(ExitStatus.INTERRUPTED))
        return ExitStatus(code) if code in ExitStatus._value2member_map_ else \
            ExitStatus.INTERRUPTED
    if isinstance(error, (CalibrationError, DriverMissingError)):
        return ExitStatus.USAGE
    if isinstance(error, HardwareError):
        return ExitStatus.DEVICE
    if isinstance(error, ElectrolocationError):
        return ExitStatus.USAGE
    return None


def result_status(summary: dict) -> ExitStatus:
    """The exit status of a finished run from its ``summary.json`` payload.

    Parameters
    ----------
    summary : dict
        The run's summary (``any_collided``, ``all_converged``).

    Returns
    -------
    ExitStatus
        ``FAILED`` when a trajectory collided or did not converge (``all_converged`` is
        False; a scenario without a reference has None and is judged on collisions only),
        else ``OK``.
    """
    if summary.get("any_collided") or summary.get("all_converged") is False:
        return ExitStatus.FAILED
    return ExitStatus.OK
