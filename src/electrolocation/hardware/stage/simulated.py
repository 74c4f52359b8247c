"""A simulated gantry with speed, acceleration and positioning limits.

Moves take the time of a trapezoidal velocity profile (accelerate at ``acceleration`` to the
feed, cruise, decelerate; a triangle when the move is too short to reach the feed), computed
separately for the XY path and for the yaw axis and taken as the longer of the two, plus a
command latency; the time passes on the rig's clock. Targets outside ``travel`` are refused
like GRBL's soft limits (``ALARM:2``, position kept). Positions are quantised to the step
``resolution``.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Sequence

import numpy as np

from ..._validation import check_nonnegative, check_positive
from ...errors import LinkLostError, StageAlarm, StageError, TargetNotReachedError
from ..clock import Clock
from ..faults import Fault, FaultSchedule
from .base import StageState, check_move

__all__ = ["SimulatedStage", "trapezoid_time"]

logger = logging.getLogger(__name__)


def trapezoid_time(distance: float, speed: float, acceleration: float) -> float:
    """Time (s) to travel ``distance`` from rest to rest at ``speed`` and ``acceleration``.

    A trapezoidal velocity profile, or a triangular one when ``distance`` is too short to reach
    ``speed``.

    Parameters
    ----------
    distance : float
        Distance to travel (its sign is ignored), m or rad.
    speed : float
        Cruise speed, m/s or rad/s (> 0).
    acceleration : float
        Acceleration and deceleration, m/s² or rad/s² (> 0).

    Returns
    -------
    float
        Duration of the move, s.
    """
    distance = abs(distance)
    if distance == 0.0:
        return 0.0
    if distance >= speed * speed / acceleration:
        return distance / speed + speed / acceleration
    return 2.0 * math.sqrt(distance / acceleration)


class SimulatedStage:
    """A simulated X-Y-yaw gantry.

    Parameters
    ----------
    clock : Clock
        The clock that move durations are spent on.
    start : array_like, shape ``(3,)``, default origin
        Initial (and home) position (m, m, rad).
    max_speed : float, default 0.2
        Fastest XY feed, m/s (faster requests are clamped).
    acceleration : float, default 1.0
        XY acceleration, m/s².
    max_yaw_rate : float, default π/2
        Fastest yaw rate, rad/s (90°/s, §5.1.2).
    yaw_acceleration : float, default 2π
        Yaw acceleration, rad/s².
    travel : ((float, float), (float, float)), optional
        Soft limits of X and Y, m; default unlimited.
    resolution : float, default 2.5e-5
        Positioning step, m (0.001 in, §5.1.2).
    yaw_resolution : float, default 1e-4
        Yaw positioning step, rad.
    latency : float, default 0.02
        Command and status latency per move, s.
    faults : sequence of Fault
        Injected ``stage`` faults (see :mod:`..faults`).
    """

    def __init__(self, clock: Clock, *, start=(0.0, 0.0, 0.0), max_speed: float = 0.2,
                 acceleration: float = 1.0, max_yaw_rate: float = math.pi / 2,
                 yaw_acceleration: float = 2 * math.pi,
                 travel: tuple[tuple[float, float], tuple[float, float]] | None = None,
                 resolution: float = 2.5e-5, yaw_resolution: float = 1e-4,
                 latency: float = 0.02, faults: Sequence[Fault] = ()) -> None:
        self._clock = clock
        self._home = np.array(start, dtype=float)
        self._position = self._home.copy()
        self.max_speed = check_positive("max_speed", max_speed)
        self.acceleration = check_positive("acceleration", acceleration)
        self.max_yaw_rate = check_positive("max_yaw_rate", max_yaw_rate)
        self.yaw_acceleration = check_positive("yaw_acceleration", yaw_acceleration)
        self.resolution = check_positive("resolution", resolution)
        self.yaw_resolution = check_positive("yaw_resolution", yaw_resolution)
        self.latency = check_nonnegative("latency", latency)
        self.travel = travel
        self._faults = FaultSchedule("stage", faults)
        self._state = StageState.IDLE
        self._lock = threading.Lock()
        self._release = threading.Event()
        self._lost = False
        self.moves = 0
        self.halted = False

    def _quantise(self, target: np.ndarray) -> np.ndarray:
        steps = np.array([self.resolution, self.resolution, self.yaw_resolution])
        return np.round(target / steps) * steps

    def move_duration(self, target: np.ndarray, feed: float) -> float:
        """Modelled duration of a move from the current position to ``target``, s.

        The longer of the XY path's and the yaw axis's trapezoid times, plus the latency.

        Parameters
        ----------
        target : array_like, shape ``(3,)``
            Target ``[x, y, yaw]`` (m, m, rad).
        feed : float
            Requested XY feed, m/s (clamped to ``max_speed``; the yaw axis always runs at
            ``max_yaw_rate``).

        Returns
        -------
        float
            Duration, s.
        """
        delta = np.asarray(target, dtype=float) - self._position
        speed = min(feed, self.max_speed)
        linear = trapezoid_time(float(np.hypot(delta[0], delta[1])), speed, self.acceleration)
        rotary = trapezoid_time(float(delta[2]), self.max_yaw_rate, self.yaw_acceleration)
        return max(linear, rotary) + self.latency

    def home(self) -> None:
        """Return to the start position at full speed; clears an alarm or a feed hold."""
        logger.info("stage(sim): homing")
        self._check_link()
        duration = self.move_duration(self._home, self.max_speed)
        self._clock.sleep(duration)
        with self._lock:
            self._position = self._home.copy()
            self._state = StageState.IDLE

    def _check_link(self) -> None:
        if self._lost:
            raise LinkLostError("stage serial link lost (simulated)", device="stage",
                                check="the USB/serial cable to the motion controller")

    def move_to(self, x: float, y: float, yaw: float, feed: float) -> None:
        """Move to ``(x, y, yaw)``, spending the modelled duration on the clock.

        Parameters
        ----------
        x, y : float
            Target position, m.
        yaw : float
            Target yaw, rad (not wrapped).
        feed : float
            XY path speed, m/s (> 0; clamped to ``max_speed``).

        Raises
        ------
        StageError
            In alarm or feed hold, or for an injected ``error`` fault.
        StageAlarm
            For a target outside ``travel`` (position kept) or an injected ``alarm`` fault.
        TargetNotReachedError
            For an injected ``stall`` fault (the stage stops 60 % of the way).
        LinkLostError
            Once the link is lost.
        """
        target, feed = check_move(x, y, yaw, feed)
        fault = self._faults.next()
        logger.debug("stage(sim): move to %s at %g m/s", target, feed)
        self._check_link()
        if fault == "hang":
            self._release.wait()
        if fault == "interrupt":
            raise KeyboardInterrupt
        if fault == "link-lost":
            self._lost = True
            self._check_link()
        if self._state == StageState.ALARM:
            raise StageError("the controller is in alarm state and refuses motion (error:9)",
                             code=9, check="home the gantry or unlock it after checking why")
        if self._state == StageState.HOLD:
            raise StageError("the stage is in feed hold", code=None,
                             check="resume (~) once it is safe")
        if fault == "error":
            raise StageError("the controller rejected the command (error:20, unsupported or "
                             "invalid g-code command)", code=20,
                             check="the G-code dialect and the controller's firmware")
        if self.travel is not None:
            (x0, x1), (y0, y1) = self.travel
            if not (x0 <= target[0] <= x1 and y0 <= target[1] <= y1):
                with self._lock:
                    self._state = StageState.ALARM
                raise StageAlarm("soft limit: the target exceeds the machine travel (ALARM:2)",
                                 code=2, check="the workspace limits and the frame origin")
        duration = self.move_duration(target, feed)
        if fault == "alarm":
            self._clock.sleep(0.5 * duration)
            with self._lock:
                self._position = self._quantise(0.5 * (self._position + target))
                self._state = StageState.ALARM
            raise StageAlarm("hard limit triggered during the move (ALARM:1); position is "
                             "likely lost", code=1,
                             check="the limit switches and what the carriage ran into; re-home")
        if fault == "stall":
            self._clock.sleep(duration)
            with self._lock:
                self._position = self._quantise(self._position + 0.6 * (target - self._position))
            raise TargetNotReachedError(
                f"the stage stopped at {self._position.tolist()} short of {target.tolist()}",
                device="stage", check="the belts, couplings and motor current; obstructions",
            )
        self._clock.sleep(duration)
        with self._lock:
            self._position = self._quantise(target)
        self.moves += 1

    def position(self) -> np.ndarray:
        """Current position ``[x, y, yaw]`` (m, m, rad), shape ``(3,)``."""
        self._check_link()
        with self._lock:
            return self._position.copy()

    def physical_pose(self) -> np.ndarray:
        """Where the sensor really is (stage coordinates), for the simulated DAQ."""
        with self._lock:
            return self._position.copy()

    def stop(self) -> None:
        """Feed hold: enter ``Hold`` (unless in alarm), keeping the position."""
        logger.info("stage(sim): feed hold")
        self._check_link()  # a feed hold cannot reach a controller whose link is gone
        with self._lock:
            self.halted = True
            if self._state != StageState.ALARM:
                self._state = StageState.HOLD

    def resume(self) -> None:
        """Leave a feed hold (``~``): back to ``Idle``."""
        with self._lock:
            if self._state == StageState.HOLD:
                self._state = StageState.IDLE

    def state(self) -> str:
        """The machine state (see :class:`StageState`)."""
        self._check_link()
        return self._state

    def describe(self) -> dict:
        """The driver and its limits, for the run log."""
        return {"driver": "simulated", "max_speed": self.max_speed,
                "acceleration": self.acceleration, "max_yaw_rate": self.max_yaw_rate,
                "resolution": self.resolution}

    def close(self) -> None:
        """Release any move held by an injected ``hang`` fault."""
        self._release.set()
