"""Gantry stages: GRBL over serial, LinuxCNC, and a simulated twin (all share :class:`Stage`)."""

from .base import Stage, StageState, check_move
from .grbl import ALARMS, ERRORS, GrblStage, StatusReport, parse_status
from .linuxcnc import LinuxCncStage
from .simulated import SimulatedStage, trapezoid_time

__all__ = [
    "ALARMS",
    "ERRORS",
    "GrblStage",
    "LinuxCncStage",
    "SimulatedStage",
    "Stage",
    "StageState",
    "StatusReport",
    "check_move",
    "parse_status",
    "trapezoid_time",
]
