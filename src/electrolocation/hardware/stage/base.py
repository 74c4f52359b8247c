"""The stage protocol: what the operation sequence needs from a gantry.

Positions are in the stage's own (work) coordinates: metres along X and Y, and the yaw of the
sensor shank in radians, **not** wrapped (a rotary axis counts turns; the rig unwraps headings
before commanding them). Feeds are the speed along the XY path, m/s.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..._validation import as_finite_array, check_positive

__all__ = ["Stage", "StageState", "check_move"]


class StageState:
    """Names of the machine states the adapters report (GRBL's words)."""

    IDLE = "Idle"
    RUN = "Run"
    HOLD = "Hold"
    ALARM = "Alarm"
    HOME = "Home"


@runtime_checkable
class Stage(Protocol):
    """A gantry that moves the sensor (x, y in m, yaw in rad)."""

    def home(self) -> None:
        """Run the homing cycle; returns when idle at home."""
        ...

    def move_to(self, x: float, y: float, yaw: float, feed: float) -> None:
        """Move to ``(x, y, yaw)`` with the XY path at ``feed`` m/s; returns idle at the target.

        Parameters
        ----------
        x, y : float
            Target position in work coordinates, m.
        yaw : float
            Target yaw of the sensor shank, rad (not wrapped).
        feed : float
            Speed along the XY path, m/s (> 0).

        Raises
        ------
        StageError, StageAlarm
            The controller refused the move or raised an alarm.
        TargetNotReachedError
            The stage stopped somewhere other than the target.
        LinkLostError
            The link to the controller is gone.
        """
        ...

    def position(self) -> np.ndarray:
        """Current position ``[x, y, yaw]`` (m, m, rad), shape ``(3,)``."""
        ...

    def stop(self) -> None:
        """Halt motion keeping the position (feed hold); safe to call from another thread."""
        ...

    def state(self) -> str:
        """The machine state (see :class:`StageState`)."""
        ...

    def describe(self) -> dict:
        """What the stage is (for logs)."""
        ...

    def close(self) -> None:
        """Release the stage (never raises)."""
        ...


def check_move(x: float, y: float, yaw: float, feed: float) -> tuple[np.ndarray, float]:
    """Validate a move's target (finite) and feed (> 0).

    Parameters
    ----------
    x, y : float
        Target position, m.
    yaw : float
        Target yaw, rad.
    feed : float
        XY path speed, m/s.

    Returns
    -------
    target : ndarray, shape ``(3,)``
        ``[x, y, yaw]`` (m, m, rad).
    feed : float
        The feed, m/s.

    Raises
    ------
    ValueError
        If the target is not finite or the feed is not positive.
    """
    target = as_finite_array("target", [x, y, yaw])
    return target, check_positive("feed", feed)
