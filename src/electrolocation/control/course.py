"""Course keeping: a bound on how far the vehicle may turn away from its course.

A controller designed on a tunnel reads a field of cylinders as a tunnel that bends and
follows it, round an obstacle and back the way it came (``docs/environments.md``): nothing in
an image says which way the course runs. The vehicle itself knows, from what it commanded: its
heading off the course is the integral of the turn rates it applied since the start, the
efference copy of its motor commands (exact in simulation; on a vehicle, the gyro of any
autopilot). :class:`CourseGovernor` uses that heading ``ψ`` to bound the commands:

* while ``|ψ| ≤ heading_limit`` a command is passed on as it is;
* beyond the limit, the command is replaced by
  ``−sign(ψ) · return_gain · (|ψ| − heading_limit + return_margin)``: the vehicle turns back
  towards its course, quickly enough to be inside the limit again within ``1 / return_gain``
  seconds, and the image-driven controller takes over again there.

So the heading never strays more than the limit plus what one control period at the turn-rate
limit adds, and a trajectory cannot turn round; between the bounds the image-based controller
(centring, avoiding) is untouched. ``docs/navigation.md`` ("Navigating clutter") gives the
values and what they do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_nonnegative, check_positive
from ..errors import ParameterError

__all__ = ["CourseGovernor"]


@dataclass(frozen=True)
class CourseGovernor:
    """Bound the heading off the course (see the module docstring).

    Parameters
    ----------
    heading_limit : float
        Largest heading off the course the image-based controller may hold, rad, in
        ``(0, π)``.
    return_gain : float
        Turn rate per radian beyond the limit (plus the margin) on the way back, 1/s.
    return_margin : float, default 0.2
        Added to the excess so that the return starts at a finite rate, rad.
    """

    heading_limit: float
    return_gain: float
    return_margin: float = 0.2

    def __post_init__(self) -> None:
        limit = check_positive("heading_limit", self.heading_limit)
        if limit >= np.pi:
            raise ParameterError("heading_limit", self.heading_limit, "must be below π")
        object.__setattr__(self, "heading_limit", limit)
        object.__setattr__(self, "return_gain", check_positive("return_gain", self.return_gain))
        object.__setattr__(self, "return_margin",
                           check_nonnegative("return_margin", self.return_margin))

    def apply(self, commands: np.ndarray, headings: np.ndarray) -> np.ndarray:
        """The governed commands.

        Parameters
        ----------
        commands : ndarray, shape ``(K,)``
            The controller's turn-rate commands, rad/s.
        headings : ndarray, shape ``(K,)``
            Each trajectory's heading off its course ``ψ``, rad (the integral of the applied
            commands).

        Returns
        -------
        ndarray, shape ``(K,)``
            Turn rates, rad/s (before the vehicle's own limit).
        """
        commands = np.asarray(commands, dtype=float)
        headings = np.asarray(headings, dtype=float)
        if commands.shape != headings.shape:
            raise ParameterError("headings", f"array of shape {headings.shape}",
                                 f"must match the commands' shape {commands.shape}")
        excess = np.abs(headings) - self.heading_limit
        back = -np.sign(headings) * self.return_gain * (excess + self.return_margin)
        return np.where(excess > 0, back, commands)
