"""How a rig run ends: its :class:`RigResult`, or a :class:`RigFault` and the :class:`SafeState`.

On any fault the operation sequence makes the hardware safe (feed hold, motors off), records
what it did in a :class:`SafeState`, and raises :class:`RigFault` with what was recorded so far.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...errors import HardwareError, interruption
from ...navigate.trajectories import Trajectories

__all__ = ["RigFault", "RigResult", "SafeState", "SignalQualityError"]


class SignalQualityError(HardwareError):
    """A reading raised a quality flag and the rig is configured to stop on flags."""

    kind = "signal-quality"


@dataclass(frozen=True)
class SafeState:
    """What the rig did to make the hardware safe after a fault.

    Parameters
    ----------
    motors : str
        ``"off"`` (acknowledged), ``"off (fail-safe)"`` (the relay's link is gone and its
        fail-safe is relied on) or ``"unknown"``.
    stage : str
        ``"halted"`` or ``"unknown"``.
    notes : tuple of str, default ()
        What failed while making the hardware safe.
    """

    motors: str
    stage: str
    notes: tuple[str, ...] = ()

    @property
    def motors_off(self) -> bool:
        """Whether the motors are off, acknowledged or by the relay's fail-safe."""
        return self.motors.startswith("off")


@dataclass
class RigResult:
    """What a rig run produced (complete, or up to a fault).

    Parameters
    ----------
    trajectories : Trajectories
        Reported poses and the loop's signals, on the navigation time base ``k ·
        control_period`` (as :meth:`ClosedLoop.simulate` returns them).
    timing : dict
        Phase name → list of seconds, one entry per iteration that had the phase (the last
        iteration of a trial does not move), and ``"iteration"``.
    iterations : int
        Iterations logged.
    example : dict
        The first reading's raw samples, fit and sample rate (for the reading figure).
    per_iteration : list of dict, optional
        The phase timings of each iteration, in order.
    """

    trajectories: Trajectories
    timing: dict[str, list[float]]
    iterations: int
    example: dict
    per_iteration: list[dict] = field(default_factory=list)

    def median_timing(self) -> dict[str, float]:
        """Median seconds per phase and per iteration, and processing's share of the loop.

        Returns
        -------
        dict of str to float
            Phase name → median seconds (NaN for a phase never timed), plus
            ``"process_share"``, the median processing time over the median iteration time.
        """
        out = {name: float(np.median(v)) if v else float("nan")
               for name, v in self.timing.items()}
        out["process_share"] = (out["process"] / out["iteration"]
                                if out.get("iteration") else float("nan"))
        return out


class RigFault(HardwareError):
    """The run stopped on a fault; the hardware was made safe (see :attr:`safe`).

    Attributes
    ----------
    cause : BaseException
        The original error (a HardwareError, or KeyboardInterrupt — also when the interrupt
        surfaced as a ``SystemError`` from compiled code, which is unwrapped here).
    safe : SafeState
        What was done to make the hardware safe.
    where : str
        Trial, iteration and phase at which it happened.
    result : RigResult
        What was recorded up to the fault.
    """

    def __init__(self, cause: BaseException, safe: SafeState, where: str,
                 result: RigResult) -> None:
        cause = interruption(cause) or cause
        self.cause = cause
        self.safe = safe
        self.where = where
        self.result = result
        self.kind = "interrupted" if isinstance(cause, KeyboardInterrupt) else getattr(
            cause, "kind", "error")
        if isinstance(cause, KeyboardInterrupt):
            name = getattr(cause, "signal_name", "SIGINT")
            what = f"interrupted ({name}{', Ctrl-C' if name == 'SIGINT' else ''})"
        elif isinstance(cause, HardwareError):
            what = str(cause) or type(cause).__name__
        else:
            what = f"unexpected {type(cause).__name__}: {cause}"
        check = getattr(cause, "check", "") or (
            "nothing: the run was stopped on purpose (a signal)"
            if isinstance(cause, KeyboardInterrupt)
            else "the traceback in the log record")
        super().__init__(f"{what} [{where}]", device=getattr(cause, "device", ""), check=check)

    @property
    def interrupted(self) -> bool:
        """Whether a signal (SIGINT, SIGTERM) stopped the run, rather than a fault."""
        return isinstance(self.cause, KeyboardInterrupt)

    @property
    def exit_status(self) -> int:
        """130 after SIGINT (Ctrl-C), 143 after SIGTERM, 3 for hardware faults."""
        if self.interrupted:
            return int(getattr(self.cause, "exit_status", 130))
        return 3
