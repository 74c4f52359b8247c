"""What the rig is and how it runs: world ↔ stage frame, workspace limits, settings, devices.

The scenario's world frame (x along the tunnel, heading θ) maps to stage coordinates through
:class:`Frame`; the :class:`Workspace` limits are in stage coordinates (SI units throughout).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._validation import check_positive
from ...errors import WorkspaceError
from ...geometry import wrap_angle
from ..clock import Clock
from ..daq import Daq
from ..relay import Relay
from ..stage import Stage

__all__ = ["Devices", "Frame", "RigSettings", "Workspace"]


@dataclass(frozen=True)
class Workspace:
    """Allowed sensor-centre positions in stage coordinates, m."""

    x: tuple[float, float]
    y: tuple[float, float]

    def check(self, target: np.ndarray, what: str = "move") -> None:
        """Raise :class:`WorkspaceError` if ``target`` (stage x, y, yaw) lies outside."""
        (x0, x1), (y0, y1) = self.x, self.y
        x, y = float(target[0]), float(target[1])
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            raise WorkspaceError(
                f"refused a {what} to stage position ({x:.4f}, {y:.4f}) m: outside the "
                f"workspace x ∈ [{x0:g}, {x1:g}], y ∈ [{y0:g}, {y1:g}] m", device="stage",
                check="the [workspace] limits and the [frame] origin of the rig config, and "
                "the scenario's initial poses and duration",
            )


@dataclass(frozen=True)
class Frame:
    """World (scenario) frame ↔ stage coordinates.

    Parameters
    ----------
    origin : (float, float)
        Stage x, y of the world origin, m.
    yaw_offset : float
        Stage yaw (and rotation of the world axes) at world heading 0, rad.
    """

    origin: tuple[float, float] = (0.0, 0.0)
    yaw_offset: float = 0.0

    def to_stage(self, pose: np.ndarray, near_yaw: float | None = None) -> np.ndarray:
        """Stage ``[x, y, yaw]`` of world pose ``[x, y, θ]``; yaw unwrapped next to ``near_yaw``."""
        c, s = math.cos(self.yaw_offset), math.sin(self.yaw_offset)
        x = self.origin[0] + c * pose[0] - s * pose[1]
        y = self.origin[1] + s * pose[0] + c * pose[1]
        yaw = float(pose[2]) + self.yaw_offset
        if near_yaw is not None:
            yaw = near_yaw + float(wrap_angle(yaw - near_yaw))
        return np.array([x, y, yaw])

    def to_world(self, stage: np.ndarray) -> np.ndarray:
        """World pose ``[x, y, θ]`` (θ wrapped) of stage coordinates."""
        c, s = math.cos(self.yaw_offset), math.sin(self.yaw_offset)
        dx, dy = stage[0] - self.origin[0], stage[1] - self.origin[1]
        return np.array([c * dx + s * dy, -s * dx + c * dy,
                         float(wrap_angle(stage[2] - self.yaw_offset))])


@dataclass(frozen=True)
class RigSettings:
    """How the rig runs (SI units).

    Parameters
    ----------
    control_period : float
        Navigation time per iteration, s (the step is ``speed × control_period``).
    duration : float
        Navigation time per trial, s.
    workspace : Workspace
    frame : Frame
    travel_feed : float
        Feed to each trial's start pose, m/s.
    position_tolerance, yaw_tolerance : float
        Largest accepted distance (m) and yaw difference (rad) between target and reported pose.
    relay_timeout, acquire_margin, move_factor, move_margin, stop_timeout, home_timeout : float
        Watchdog deadlines (see :class:`~.config.WatchdogSection`).
    home_on_start : bool
    on_flag : {"record", "fault"}
    """

    control_period: float
    duration: float
    workspace: Workspace
    frame: Frame = Frame()
    travel_feed: float = 0.05
    position_tolerance: float = 2.5e-4
    yaw_tolerance: float = 5e-3
    relay_timeout: float = 2.0
    acquire_margin: float = 1.5
    move_factor: float = 3.0
    move_margin: float = 3.0
    stop_timeout: float = 2.0
    home_timeout: float = 180.0
    home_on_start: bool = False
    on_flag: str = "record"

    def __post_init__(self) -> None:
        check_positive("control_period", self.control_period)
        check_positive("duration", self.duration)

    @property
    def steps(self) -> int:
        """Moves per trial (``round(duration / control_period)``, as in the simulation)."""
        return max(1, round(self.duration / self.control_period))


@dataclass
class Devices:
    """The rig's devices and its clock."""

    daq: Daq
    stage: Stage
    relay: Relay
    clock: Clock

    def describe(self) -> dict:
        return {"daq": self.daq.describe(), "stage": self.stage.describe(),
                "relay": self.relay.describe(),
                "clock": "simulated" if self.clock.simulated else "real"}

    def close(self) -> None:
        for device in (self.daq, self.stage, self.relay):
            try:
                device.close()
            except Exception:  # closing must not mask the cause
                pass
