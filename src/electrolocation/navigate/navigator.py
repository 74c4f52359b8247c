"""The navigation step, once for every world: image → estimate → command.

:class:`Navigator` is the only place where an estimate becomes a command, in simulation
(:class:`~electrolocation.navigate.SimulatedWorld`) and on the rig
(:class:`electrolocation.hardware.rig.RigWorld`) alike. It owns the estimator and the
controller, and so all of their state (the integral of ``ŷ``, filter states), and applies the
vehicle's turn-rate limit.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_choice, check_int_at_least, check_positive
from ..control.course import CourseGovernor
from ..control.guard import NearestImageGuard
from ..errors import ParameterError
from ..vehicle import Unicycle
from ..wfi import Estimator as WfiEstimator
from .protocols import Controller, Estimator

__all__ = ["ON_INVALID", "Navigator", "StaticEstimator"]

#: What a navigator does with a flagged reading: ``"hold"`` keeps the last command (and the
#: estimator's state) for that trajectory; ``"use"`` acts on it like any other reading.
ON_INVALID = ("hold", "use")


class StaticEstimator:
    """A memoryless estimator (today's WFI, Eq. 3.5) behind the :class:`Estimator` protocol.

    Parameters
    ----------
    estimator : electrolocation.wfi.Estimator
        The linear map ``images (..., m) → estimates (..., 2)``.
    """

    def __init__(self, estimator: WfiEstimator) -> None:
        if not callable(estimator):
            raise ParameterError("estimator", estimator, "must map images to estimates")
        self.wfi = estimator
        self._count = 0

    @property
    def receptors(self) -> int:
        """Number of receptors the estimator expects."""
        return self.wfi.receptors

    @property
    def covariance(self) -> None:
        """A static estimator carries no uncertainty (None)."""
        return None

    @property
    def uncertainty(self) -> np.ndarray:
        """No uncertainty: NaN, shape ``(N, 2)`` (see :attr:`Navigator.uncertainty`)."""
        return np.full((self._count, 2), np.nan)

    def reset(self, count: int) -> None:
        """No state to forget.

        Parameters
        ----------
        count : int
            Number of trajectories (checked; sizes :attr:`uncertainty`).
        """
        self._count = check_int_at_least("count", count, 1)

    def estimate(self, images: np.ndarray, *, dt: float, index: np.ndarray,
                 previous_commands: np.ndarray) -> np.ndarray:
        """Apply the linear map to ``images`` (see :class:`Estimator`).

        Parameters
        ----------
        images : ndarray, shape ``(K, m)``
            Electric images, V.
        dt : float
            Control period, s (unused).
        index : ndarray of int, shape ``(K,)``
            Trajectories (unused).
        previous_commands : ndarray, shape ``(K,)``
            Last commands (unused).

        Returns
        -------
        ndarray, shape ``(K, 2)``
            ``[ŷ (m), θ̂ (rad)]``.
        """
        return self.wfi(images)

    def __repr__(self) -> str:
        return f"StaticEstimator({self.wfi.kind!r}, receptors={self.receptors})"


class Navigator:
    """Estimator + controller + the vehicle's command limit, batched over trajectories.

    Parameters
    ----------
    estimator : Estimator or electrolocation.wfi.Estimator
        A protocol estimator; a plain WFI estimator is wrapped in :class:`StaticEstimator`.
    controller : Controller
        E.g. :class:`~electrolocation.control.StaticFeedback`.
    vehicle : Unicycle
        Supplies the turn-rate limit applied to every command.
    on_invalid : {"hold", "use"}, default "hold"
        What a flagged reading does (:data:`ON_INVALID`): by default it never drives the
        controller — the trajectory keeps its last command and its estimate.
    course : CourseGovernor, optional
        Bound each trajectory's heading off its course, the integral of the commands it
        applied (:attr:`course_headings`), on every new command before the vehicle's limit
        (:class:`~electrolocation.control.course.CourseGovernor`); default: no bound.
    guard : NearestImageGuard, optional
        Check every new command against the distance field of the stored image nearest to
        the reading, and override one whose arc comes too close
        (:class:`~electrolocation.control.guard.NearestImageGuard`); applied after the
        controller, before the course governor and the vehicle's limit; default: none.

    Examples
    --------
    >>> nav = Navigator(estimator, controller, vehicle)      # doctest: +SKIP
    >>> nav.reset(count=5)                                    # doctest: +SKIP
    >>> commands = nav.step(images, dt=0.05)                  # doctest: +SKIP
    """

    def __init__(self, estimator: Estimator | WfiEstimator, controller: Controller,
                 vehicle: Unicycle, *, on_invalid: str = "hold",
                 course: CourseGovernor | None = None,
                 guard: NearestImageGuard | None = None) -> None:
        if isinstance(estimator, WfiEstimator):
            estimator = StaticEstimator(estimator)
        for name, value, protocol in (("estimator", estimator, Estimator),
                                      ("controller", controller, Controller)):
            if not isinstance(value, protocol):
                raise ParameterError(name, type(value).__name__,
                                     f"must implement the {protocol.__name__} protocol "
                                     "(reset and estimate/command)")
        if not isinstance(vehicle, Unicycle):
            raise ParameterError("vehicle", type(vehicle).__name__, "must be a Unicycle")
        self.estimator = estimator
        self.controller = controller
        self.vehicle = vehicle
        self.on_invalid = check_choice("on_invalid", on_invalid, ON_INVALID)
        if course is not None and not isinstance(course, CourseGovernor):
            raise ParameterError("course", type(course).__name__, "must be a CourseGovernor")
        self.course = course
        if guard is not None and not isinstance(guard, NearestImageGuard):
            raise ParameterError("guard", type(guard).__name__, "must be a NearestImageGuard")
        self.guard = guard
        self._commands = np.zeros(0)
        self._headings = np.zeros(0)
        self._estimates = np.zeros((0, 2))

    @property
    def count(self) -> int:
        """Number of trajectories since the last :meth:`reset`."""
        return self._commands.shape[0]

    @property
    def commands(self) -> np.ndarray:
        """Last limited command of every trajectory, shape ``(N,)``, rad/s (0 before any)."""
        return self._commands.copy()

    @property
    def course_headings(self) -> np.ndarray:
        """Heading off the course of every trajectory, shape ``(N,)``, rad.

        The integral of the limited commands applied since :meth:`reset` (each held for one
        control period), up to the latest :meth:`step`: relative to the start heading.
        """
        return self._headings.copy()

    @property
    def estimates(self) -> np.ndarray:
        """Last estimate of every trajectory, shape ``(N, 2)`` (NaN before any)."""
        return self._estimates.copy()

    @property
    def uncertainty(self) -> np.ndarray:
        """Standard deviations of the estimates, shape ``(N, 2)``: ``σ_y`` (m), ``σ_θ`` (rad).

        The estimator's optional ``uncertainty`` (see
        :class:`~electrolocation.navigate.Estimator`): the filters' posterior standard
        deviations; NaN for an estimator without one (static WFI) and before any estimate.
        """
        out = np.full((self.count, 2), np.nan)
        reported = getattr(self.estimator, "uncertainty", None)
        if reported is not None:
            values = np.asarray(reported, dtype=float)
            if values.shape != out.shape:
                raise ParameterError("estimator.uncertainty", f"array of shape {values.shape}",
                                     f"must have shape {out.shape}")
            out[:] = values
        out[np.isnan(self._estimates).any(axis=1)] = np.nan
        return out

    def reset(self, count: int) -> None:
        """Start ``count`` trajectories afresh: estimator and controller forget their state.

        Parameters
        ----------
        count : int
            Number of trajectories stepped together.
        """
        count = check_int_at_least("count", count, 1)
        self.estimator.reset(count)
        self.controller.reset(count)
        self._commands = np.zeros(count)
        self._headings = np.zeros(count)
        self._estimates = np.full((count, 2), np.nan)

    def _index(self, index: np.ndarray | None, rows: int) -> np.ndarray:
        if self.count == 0:
            raise ParameterError("navigator", "not reset", "call reset(count) before step()")
        if index is None:
            index = np.arange(self.count)
        index = np.asarray(index)
        if index.ndim != 1 or index.dtype.kind not in "iu" or index.shape[0] != rows:
            raise ParameterError("index", f"array of shape {index.shape}",
                                 f"must be {rows} integer trajectory numbers, one per image")
        if index.size and (index.min() < 0 or index.max() >= self.count):
            raise ParameterError("index", index.tolist(),
                                 f"must lie in 0 … {self.count - 1}")
        return index

    def step(self, images: np.ndarray, dt: float, *, index: np.ndarray | None = None,
             valid: np.ndarray | None = None) -> np.ndarray:
        """One control period: estimate from ``images`` and return the limited commands.

        Parameters
        ----------
        images : ndarray, shape ``(K, m)``
            Electric images, V, one row per stepped trajectory.
        dt : float
            Control period, s.
        index : ndarray of int, shape ``(K,)``, optional
            Which trajectories the rows are (default: all ``N``, in order).
        valid : ndarray of bool, shape ``(K,)``, optional
            False for flagged readings (default: all valid); see ``on_invalid``.

        Returns
        -------
        ndarray, shape ``(K,)``
            Turn-rate commands within ``±vehicle.turn_rate_limit``, rad/s.
        """
        images = np.asarray(images, dtype=float)
        if images.ndim != 2:
            raise ParameterError("images", f"array of shape {images.shape}",
                                 "must have shape (K, m): one image per trajectory")
        index = self._index(index, images.shape[0])
        dt = check_positive("dt", dt)
        self._headings[index] += self._commands[index] * dt
        use = np.ones(index.shape[0], dtype=bool)
        if valid is not None and self.on_invalid == "hold":
            use = np.asarray(valid, dtype=bool).reshape(index.shape)
        commands = self._commands[index].copy()
        if use.any():
            chosen = index[use]
            estimates = self.estimator.estimate(
                images[use], dt=dt, index=chosen, previous_commands=self._commands[chosen])
            self._estimates[chosen] = estimates
            wanted = self.controller.command(estimates, dt=dt, index=chosen)
            if self.guard is not None:
                wanted = self.guard.apply(wanted, images[use])
            if self.course is not None:
                wanted = self.course.apply(wanted, self._headings[chosen])
            commands[use] = self.vehicle.limit(wanted)
        self._commands[index] = commands
        return commands

    def __repr__(self) -> str:
        return (f"Navigator({self.estimator!r}, {self.controller!r}, "
                f"turn_rate_limit={self.vehicle.turn_rate_limit:g}, "
                f"on_invalid={self.on_invalid!r}, course={self.course!r}, "
                f"guard={self.guard!r})")
