"""What the rig is and how it runs: world ↔ stage frame, workspace limits, settings, devices.

The scenario's world frame (x along the tunnel, heading θ) maps to stage coordinates through
:class:`Frame`; the :class:`Workspace` limits are in stage coordinates (SI units throughout).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..._validation import check_choice, check_positive
from ...errors import WorkspaceError
from ...geometry import wrap_angle
from ...navigate.loop import control_steps
from ..clock import Clock
from ..config import StageSection, WatchdogSection
from ..daq import Daq
from ..relay import Relay
from ..stage import Stage

__all__ = ["Devices", "Frame", "RigSettings", "Workspace"]


@dataclass(frozen=True)
class Workspace:
    """Allowed sensor-centre positions in stage coordinates, m.

    Parameters
    ----------
    x, y : (float, float)
        Lowest and highest allowed stage x and y, m.
    """

    x: tuple[float, float]
    y: tuple[float, float]

    def check(self, target: np.ndarray, what: str = "move") -> None:
        """Raise :class:`WorkspaceError` if ``target`` (stage x, y, yaw) lies outside.

        Parameters
        ----------
        target : array_like, shape ``(3,)``
            Stage ``[x, y, yaw]`` (m, m, rad); only x and y are checked.
        what : str, default "move"
            What the target is for, in the error message.

        Raises
        ------
        WorkspaceError
            If ``target`` lies outside the workspace.
        """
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
        """Stage ``[x, y, yaw]`` of world pose ``[x, y, θ]``; yaw unwrapped next to ``near_yaw``.

        Parameters
        ----------
        pose : array_like, shape ``(3,)``
            World pose (m, m, rad).
        near_yaw : float, optional
            Stage yaw, rad, that the result's yaw is brought within π of (so that the rotary
            axis takes the short way); default: no unwrapping.

        Returns
        -------
        ndarray, shape ``(3,)``
            Stage ``[x, y, yaw]`` (m, m, rad).
        """
        c, s = math.cos(self.yaw_offset), math.sin(self.yaw_offset)
        x = self.origin[0] + c * pose[0] - s * pose[1]
        y = self.origin[1] + s * pose[0] + c * pose[1]
        yaw = float(pose[2]) + self.yaw_offset
        if near_yaw is not None:
            yaw = near_yaw + float(wrap_angle(yaw - near_yaw))
        return np.array([x, y, yaw])

    def to_world(self, stage: np.ndarray) -> np.ndarray:
        """World pose ``[x, y, θ]`` (θ wrapped) of stage coordinates.

        Parameters
        ----------
        stage : array_like, shape ``(3,)``
            Stage ``[x, y, yaw]`` (m, m, rad).

        Returns
        -------
        ndarray, shape ``(3,)``
            World pose (m, m, rad), θ wrapped to (−π, π].
        """
        c, s = math.cos(self.yaw_offset), math.sin(self.yaw_offset)
        dx, dy = stage[0] - self.origin[0], stage[1] - self.origin[1]
        return np.array([c * dx + s * dy, -s * dx + c * dy,
                         float(wrap_angle(stage[2] - self.yaw_offset))])


@dataclass(frozen=True)
class RigSettings:
    """How the rig runs (SI units): the scenario's time base and the typed config sections.

    Nothing here has a default of its own: the deadlines, feeds and tolerances are read from
    the ``[stage]`` and ``[watchdog]`` sections of :class:`~..config.RigConfig`, the one place
    they are written.

    Parameters
    ----------
    control_period : float
        Navigation time per iteration, s (the step is ``speed × control_period``).
    duration : float
        Navigation time per trial, s.
    workspace : Workspace
        Allowed stage positions.
    stage : StageSection
        ``[stage]``: travel feed, position and yaw tolerances, homing.
    watchdog : WatchdogSection
        ``[watchdog]``: the deadlines.
    on_flag : {"hold", "record", "fault"}
        What a flagged reading does (``[signal] on_flag``).
    frame : Frame
        World ↔ stage coordinates.
    """

    control_period: float
    duration: float
    workspace: Workspace
    stage: StageSection
    watchdog: WatchdogSection
    on_flag: str
    frame: Frame = Frame()

    def __post_init__(self) -> None:
        check_positive("control_period", self.control_period)
        check_positive("duration", self.duration)
        check_choice("on_flag", self.on_flag, ("hold", "record", "fault"))

    @property
    def steps(self) -> int:
        """Moves per trial (``round(duration / control_period)``, as in the simulation)."""
        return control_steps(self.duration, self.control_period)

    @property
    def travel_feed(self) -> float:
        """Feed to each trial's start pose, m/s."""
        return self.stage.travel_feed

    @property
    def position_tolerance(self) -> float:
        """Largest accepted distance between target and reported position, m."""
        return self.stage.position_tolerance

    @property
    def yaw_tolerance(self) -> float:
        """Largest accepted yaw difference between target and reported pose, rad."""
        return self.stage.yaw_tolerance

    @property
    def home_on_start(self) -> bool:
        """Run the homing cycle before the first trial."""
        return self.stage.home_on_start

    @property
    def relay_timeout(self) -> float:
        """Deadline of a relay command, s."""
        return self.watchdog.relay

    @property
    def acquire_margin(self) -> float:
        """Deadline of an acquisition beyond its duration, s."""
        return self.watchdog.acquire_margin

    @property
    def move_factor(self) -> float:
        """A move's deadline as a multiple of its planned time."""
        return self.watchdog.move_factor

    @property
    def move_margin(self) -> float:
        """Seconds added to a move's deadline."""
        return self.watchdog.move_margin

    @property
    def stop_timeout(self) -> float:
        """Deadline of the feed hold and of the motor cut-off, s."""
        return self.watchdog.stop

    @property
    def home_timeout(self) -> float:
        """Deadline of homing, s."""
        return self.watchdog.home


@dataclass
class Devices:
    """The rig's devices and its clock.

    Parameters
    ----------
    daq : Daq
        The acquisition device.
    stage : Stage
        The gantry.
    relay : Relay
        The motor relay.
    clock : Clock
        The clock the devices and the sequence share.
    """

    daq: Daq
    stage: Stage
    relay: Relay
    clock: Clock

    def describe(self) -> dict:
        """Each device's description and the kind of clock, for the run log."""
        return {"daq": self.daq.describe(), "stage": self.stage.describe(),
                "relay": self.relay.describe(),
                "clock": "simulated" if self.clock.simulated else "real"}

    def close(self) -> None:
        """Close the DAQ, the stage and the relay, ignoring errors in closing."""
        for device in (self.daq, self.stage, self.relay):
            try:
                device.close()
            except Exception:  # closing must not mask the cause
                pass
