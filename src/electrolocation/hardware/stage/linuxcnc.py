"""LinuxCNC through its Python module (``import linuxcnc``), as on the dissertation's rig.

The module ships with LinuxCNC (not on PyPI) and only imports on a machine running it; here the
adapter raises :class:`~electrolocation.errors.DriverMissingError` at construction instead.

Moves are MDI blocks (``G90 G21 G93 G1 X… Y… A… F…``, see :mod:`.grbl` for the inverse-time
feed), then the status channel is polled until the interpreter is idle and the motion is in
position; the error channel is read for operator and NML errors. :meth:`LinuxCncStage.stop`
aborts the motion through a command channel of its own (thread-safe).
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import numpy as np

from ..._validation import check_positive
from ...errors import DriverMissingError, ParameterError, StageError, TargetNotReachedError
from .base import check_move

__all__ = ["LinuxCncStage"]

logger = logging.getLogger(__name__)

_AXES = "XYZABCUVW"


def _import_linuxcnc() -> Any:
    try:
        import linuxcnc
    except ImportError:
        raise DriverMissingError(
            "the LinuxCNC stage needs the 'linuxcnc' Python module, which comes with LinuxCNC "
            "itself (not from PyPI)", device="stage",
            check="run on the LinuxCNC machine with LinuxCNC started, or use the GRBL stage",
        ) from None
    return linuxcnc


class LinuxCncStage:
    """A LinuxCNC-controlled X-Y-yaw gantry.

    Parameters
    ----------
    yaw_axis : str, default "A"
        The axis letter carrying the yaw; ``"auto"`` (the rig configuration's default,
        shared with GRBL) means ``A``.
    poll_interval : float, default 0.02
        Seconds between status polls.
    position_tolerance : float, default 1e-4
        Largest XY distance from the target accepted at the end of a move, m.
    yaw_tolerance : float, default 1e-3
        Largest yaw error accepted at the end of a move, rad.
    max_yaw_rate : float, default π/2
        Yaw rate used to time rotations, rad/s.
    timeout_factor, timeout_margin : float, default 3, 2
        A move must finish within ``factor × planned duration + margin`` s.
    module : module, optional
        The ``linuxcnc`` module (default: imported).

    Raises
    ------
    DriverMissingError
        If the ``linuxcnc`` module cannot be imported.
    StageError
        If LinuxCNC is not powered on (E-stop or machine off).
    """

    def __init__(self, *, yaw_axis: str = "A", poll_interval: float = 0.02,
                 position_tolerance: float = 1e-4, yaw_tolerance: float = 1e-3,
                 max_yaw_rate: float = math.pi / 2, timeout_factor: float = 3.0,
                 timeout_margin: float = 2.0, module: Any = None) -> None:
        lc = module if module is not None else _import_linuxcnc()
        yaw_axis = "A" if yaw_axis.lower() == "auto" else yaw_axis.upper()
        if yaw_axis not in _AXES or yaw_axis in "XY":
            raise ParameterError("yaw_axis", yaw_axis, "must be one of Z A B C U V W")
        self._lc = lc
        self.yaw_axis = yaw_axis
        self._index = (0, 1, _AXES.index(yaw_axis))
        self.poll_interval = check_positive("poll_interval", poll_interval)
        self.position_tolerance = check_positive("position_tolerance", position_tolerance)
        self.yaw_tolerance = check_positive("yaw_tolerance", yaw_tolerance)
        self.max_yaw_rate = check_positive("max_yaw_rate", max_yaw_rate)
        self.timeout_factor = check_positive("timeout_factor", timeout_factor)
        self.timeout_margin = check_positive("timeout_margin", timeout_margin)
        logger.info("stage: connecting to LinuxCNC")
        self._command = lc.command()
        self._stat = lc.stat()
        self._errors = lc.error_channel()
        self._stat.poll()
        if self._stat.task_state != lc.STATE_ON:
            raise StageError("LinuxCNC is not powered on (E-stop or machine off)",
                             check="release the E-stop and switch the machine on in the GUI")

    def _raise_errors(self) -> None:
        error = self._errors.poll()
        if error:
            kind, text = error
            if kind in (self._lc.NML_ERROR, self._lc.OPERATOR_ERROR):
                raise StageError(f"LinuxCNC error: {text}",
                                 check="the LinuxCNC GUI's error list; limits, following errors")
            logger.info("stage: LinuxCNC message: %s", text)

    def position(self) -> np.ndarray:
        """Current position in work coordinates ``[x, y, yaw]`` (m, m, rad), shape ``(3,)``.

        The machine position less the G5x and G92 offsets; the yaw axis is read in degrees.
        """
        self._stat.poll()
        actual = np.asarray(self._stat.actual_position, dtype=float)
        offset = np.asarray(self._stat.g5x_offset, dtype=float) + np.asarray(
            self._stat.g92_offset, dtype=float)
        work = actual - offset
        per_mm = float(self._stat.linear_units)  # machine units per mm (1 for mm configs)
        ix, iy, iyaw = self._index
        return np.array([work[ix] / per_mm / 1000.0, work[iy] / per_mm / 1000.0,
                         math.radians(work[iyaw])])

    def state(self) -> str:
        """``"Idle"`` when the interpreter is idle, else ``"Run"``."""
        self._stat.poll()
        return "Idle" if self._stat.interp_state == self._lc.INTERP_IDLE else "Run"

    def _mdi(self, line: str, timeout: float) -> None:
        logger.info("stage: MDI %s", line)
        self._command.mode(self._lc.MODE_MDI)
        self._command.wait_complete()
        self._command.mdi(line)
        deadline = time.monotonic() + timeout
        while True:
            self._raise_errors()
            self._stat.poll()
            if self._stat.interp_state == self._lc.INTERP_IDLE and self._stat.inpos:
                return
            if time.monotonic() >= deadline:
                raise TargetNotReachedError(f"LinuxCNC still busy with {line!r} at the deadline",
                                            device="stage", check="feeds, limits, obstructions")
            time.sleep(self.poll_interval)

    def home(self) -> None:
        """Home all axes (manual mode), waiting up to 120 s."""
        self._command.mode(self._lc.MODE_MANUAL)
        self._command.wait_complete()
        self._command.home(-1)
        self._command.wait_complete(120.0)
        self._raise_errors()

    def move_to(self, x: float, y: float, yaw: float, feed: float) -> None:
        """Move to ``(x, y, yaw)`` with one inverse-time MDI block and wait until in position.

        Parameters
        ----------
        x, y : float
            Target position in work coordinates, m.
        yaw : float
            Target yaw, rad (not wrapped).
        feed : float
            XY path speed, m/s (> 0); the yaw axis is timed at ``max_yaw_rate``.

        Raises
        ------
        StageError
            LinuxCNC reported an operator or NML error.
        TargetNotReachedError
            The move did not finish in time, or ended outside the tolerances.
        """
        target, feed = check_move(x, y, yaw, feed)
        current = self.position()
        duration = max(float(np.hypot(*(target[:2] - current[:2]))) / feed,
                       abs(float(target[2] - current[2])) / self.max_yaw_rate, 1e-3)
        line = (f"G90 G21 G93 G1 X{1000.0 * target[0]:.4f} Y{1000.0 * target[1]:.4f} "
                f"{self.yaw_axis}{math.degrees(target[2]):.4f} F{60.0 / duration:.4f}")
        self._mdi(line, self.timeout_factor * duration + self.timeout_margin)
        reached = self.position()
        if (float(np.hypot(*(reached[:2] - target[:2]))) > self.position_tolerance
                or abs(float(reached[2] - target[2])) > self.yaw_tolerance):
            raise TargetNotReachedError(f"LinuxCNC stopped at {reached.tolist()}, target "
                                        f"{target.tolist()}", device="stage",
                                        check="following errors, limits, obstructions")

    def stop(self) -> None:
        """Abort the motion (LinuxCNC's stop); uses its own command channel."""
        logger.warning("stage: abort")
        self._lc.command().abort()

    def describe(self) -> dict:
        """The driver and yaw axis, for the run log."""
        return {"driver": "linuxcnc", "yaw_axis": self.yaw_axis}

    def close(self) -> None:
        """Nothing to release (LinuxCNC keeps running); logs the close."""
        logger.info("stage: LinuxCNC adapter closed")
