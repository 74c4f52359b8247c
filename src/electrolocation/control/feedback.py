"""Static output feedback ``u = K_y ŷ + K_θ θ̂`` for the linearised unicycle (§3.3, Eq. 3.6–3.10).

The relative states obey ``ẏ = U θ``, ``θ̇ = u`` (Eq. 3.7), so with exact estimates the closed
loop is ``[[0, U], [K_y, K_θ]]`` (Eq. 3.10) with characteristic polynomial
``s² − K_θ s − U K_y``. In SI units (m, rad, s) gains follow from the desired poles:
``K_θ = p₁ + p₂`` (1/s) and ``K_y = −p₁ p₂ / U`` (rad/(m·s)). The text's gains (``K_y = −20``,
``K_θ = −40``) were chosen in inches and in/s and are not portable (``docs/physics.md``,
units of the gains).

System objects (plant, closed loop, poles) come from python-control.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .._validation import check_int_at_least, check_nonnegative, check_positive, check_real
from ..errors import DesignError, ParameterError, StabilityWarning

if TYPE_CHECKING:  # python-control is imported where a system object is made (it takes ~1 s,
    import control  # most of a scenario run's start-up, which needs only the gains)

__all__ = [
    "Gains",
    "StaticFeedback",
    "calibrated_gains",
    "closed_loop",
    "closed_loop_matrix",
    "gains_from_poles",
    "insulating_gains",
    "plant",
    "real_root_gains",
]


@dataclass(frozen=True)
class Gains:
    """Feedback gains.

    Parameters
    ----------
    k_y : float
        Lateral gain ``K_y`` in rad/(m·s).
    k_theta : float
        Heading gain ``K_θ`` in 1/s.
    """

    k_y: float
    k_theta: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "k_y", check_real("k_y", self.k_y))
        object.__setattr__(self, "k_theta", check_real("k_theta", self.k_theta))

    def as_array(self) -> np.ndarray:
        """``[K_y, K_θ]``, shape ``(2,)``."""
        return np.array([self.k_y, self.k_theta])


def plant(speed: float) -> control.StateSpace:
    """The linearised unicycle of Eq. 3.7–3.8: states ``(y, θ)``, input ``u``, outputs ``q``.

    Parameters
    ----------
    speed : float
        Forward speed ``U``, m/s (> 0).

    Returns
    -------
    control.StateSpace
        ``A = [[0, U], [0, 0]]``, ``B = [0, 1]ᵀ``, ``C = I``, ``D = 0``.
    """
    speed = check_positive("speed", speed)
    import control

    return control.ss([[0.0, speed], [0.0, 0.0]], [[0.0], [1.0]], np.eye(2), np.zeros((2, 1)))


def closed_loop(speed: float, gains: Gains, *, curvature: float = 0.0) -> control.StateSpace:
    """Closed loop with exact state feedback, ``u = K q`` (positive feedback of the states).

    ``curvature`` (1/m) adds the term of following a circle of radius ``1/curvature`` with the
    feed-forward turn rate ``U·curvature``: ``θ̇ = u − U κ² y`` to first order.

    Parameters
    ----------
    speed : float
        Forward speed ``U``, m/s (> 0).
    gains : Gains
        ``K_y`` (rad/(m·s)) and ``K_θ`` (1/s).
    curvature : float, default 0
        Curvature ``κ`` of the followed path, 1/m (0 for a straight line).

    Returns
    -------
    control.StateSpace
        The closed loop, states and outputs ``(y, θ)``.
    """
    import control

    system = plant(speed)
    if curvature:
        system = control.ss(
            system.A + np.array([[0.0, 0.0], [-speed * curvature**2, 0.0]]),
            system.B, system.C, system.D,
        )
    return control.feedback(system, control.ss([], [], [], [gains.as_array()]), sign=1)


def closed_loop_matrix(speed: float, gains: Gains) -> np.ndarray:
    """The matrix of Eq. 3.10, ``[[0, U], [K_y, K_θ]]``.

    Parameters
    ----------
    speed : float
        Forward speed ``U``, m/s (> 0).
    gains : Gains
        ``K_y`` (rad/(m·s)) and ``K_θ`` (1/s).

    Returns
    -------
    ndarray, shape ``(2, 2)``
        The closed-loop state matrix, 1/s.
    """
    return np.asarray(closed_loop(speed, gains).A)


def gains_from_poles(speed: float, poles: tuple[complex, complex]) -> Gains:
    """Gains placing the closed-loop poles at ``poles`` (a real pair or a conjugate pair).

    Parameters
    ----------
    speed : float
        Forward speed ``U``, m/s (> 0).
    poles : (complex, complex)
        The desired poles ``p₁, p₂``, 1/s.

    Returns
    -------
    Gains
        ``K_θ = p₁ + p₂``, ``K_y = −p₁ p₂ / U``.

    Raises
    ------
    ParameterError
        If the poles are neither real nor a complex-conjugate pair.
    """
    speed = check_positive("speed", speed)
    p1, p2 = (complex(p) for p in poles)
    if abs((p1 + p2).imag) > 1e-12 * (abs(p1) + abs(p2)) or abs((p1 * p2).imag) > 1e-12 * abs(
        p1 * p2
    ):
        raise ParameterError("poles", poles, "must be real or a complex-conjugate pair")
    return Gains(k_y=-(p1 * p2).real / speed, k_theta=(p1 + p2).real)


def real_root_gains(speed: float, k_theta: float) -> Gains:
    """The text's rule ``K_y = −K_θ² / (4U)``: a double real pole at ``K_θ / 2`` (§3.3.1).

    Parameters
    ----------
    speed : float
        Forward speed ``U``, m/s (> 0).
    k_theta : float
        Heading gain ``K_θ``, 1/s (< 0).

    Returns
    -------
    Gains
        The gains of the double pole.

    Raises
    ------
    ParameterError
        If ``k_theta`` is not negative.
    """
    speed = check_positive("speed", speed)
    k_theta = check_real("k_theta", k_theta)
    if k_theta >= 0.0:
        raise ParameterError("k_theta", k_theta, "must be negative for a stable double pole")
    return Gains(k_y=-(k_theta**2) / (4.0 * speed), k_theta=k_theta)


def calibrated_gains(
    nominal: Gains, estimates: Callable[[np.ndarray], np.ndarray], point: np.ndarray, *,
    lateral_step: float = 1e-4, heading_step: float = 1e-4,
) -> tuple[Gains, np.ndarray]:
    """Gains that give the ``nominal`` loop where the estimator is not calibrated (§3.6.2).

    Near a settled pose ``point`` the estimates respond as ``q̂ ≈ J (q − q*)``; the command
    ``K q̂`` is then ``K J (q − q*)``, so ``K = K_nominal J⁻¹`` restores the nominal closed loop.
    For an all-insulating tunnel and conductor-designed estimates ``J ≈ −I`` and this is the
    sign change of §3.6.1; for a mixed tunnel and the absolute-image strategy, ``J`` has a
    negative θ entry of about 90 (``docs/environments.md``).

    Parameters
    ----------
    nominal : Gains
        The gains designed for calibrated estimates.
    estimates : callable
        Poses ``(N, 3)`` → estimates ``(N, 2)``.
    point : array_like, shape ``(3,)``
        The settled pose ``(x, y*, θ*)`` about which to linearise.
    lateral_step, heading_step : float
        Central-difference steps, m and rad.

    Returns
    -------
    (Gains, ndarray)
        The calibrated gains and ``J``, shape ``(2, 2)`` (rows ŷ, θ̂; columns y, θ).
    """
    point = np.asarray(point, dtype=float).reshape(3)
    steps = (check_positive("lateral_step", lateral_step),
             check_positive("heading_step", heading_step))
    probes = np.repeat(point[None, :], 4, axis=0)
    for state, step in enumerate(steps):
        probes[2 * state, 1 + state] += step
        probes[2 * state + 1, 1 + state] -= step
    values = np.asarray(estimates(probes), dtype=float)
    J = np.column_stack([(values[2 * j] - values[2 * j + 1]) / (2 * steps[j]) for j in range(2)])
    if not np.all(np.isfinite(J)) or abs(np.linalg.det(J)) <= 1e-12 * np.linalg.norm(J) ** 2:
        raise DesignError(f"the estimates do not observe both states at {point.tolist()}: "
                          f"J = {J.tolist()}")
    gains = nominal.as_array() @ np.linalg.inv(J)
    return Gains(float(gains[0]), float(gains[1])), J


def insulating_gains(gains: Gains, magnitude: float = 2.0) -> Gains:
    """Gains for an all-insulating environment with estimators designed for conductors (§3.6.1).

    Insulating objects give images of opposite sign and about half the magnitude, so the
    conductor-designed estimates come out negated and smaller; negating the gains and scaling
    them by ``magnitude`` restores the sign and strength of the command.

    Parameters
    ----------
    gains : Gains
        The gains designed for conductors.
    magnitude : float, default 2
        Factor on the negated gains (> 0).

    Returns
    -------
    Gains
        ``−magnitude · gains``.
    """
    magnitude = check_positive("magnitude", magnitude)
    return Gains(k_y=-magnitude * gains.k_y, k_theta=-magnitude * gains.k_theta)


@dataclass(frozen=True)
class StaticFeedback:
    """The controller ``u = K_y ŷ + K_θ θ̂ + K_i ∫ŷ dt + u_ff`` (Eq. 3.9 plus two options).

    It implements the :class:`~electrolocation.navigate.Controller` protocol: :meth:`reset`
    and :meth:`command` keep the integral of ``ŷ`` per trajectory inside the controller. The
    gains themselves are immutable; :meth:`law` is the pure feedback law.

    Parameters
    ----------
    gains : Gains
        ``K_y`` (rad/(m·s)) and ``K_θ`` (1/s).
    feedforward : float, default 0
        Constant turn rate (rad/s) added to the command, e.g. ``U/r`` for following a circle
        of radius ``r`` counter-clockwise.
    integral : float, default 0
        Optional integral gain ``K_i`` on ``ŷ`` (rad/(m·s²)). Zero disables it.
    """

    gains: Gains
    feedforward: float = 0.0
    integral: float = 0.0
    _state: np.ndarray = field(default_factory=lambda: np.zeros(0), init=False, repr=False,
                               compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "feedforward", check_real("feedforward", self.feedforward))
        object.__setattr__(self, "integral", check_real("integral", self.integral))

    def law(self, estimates: np.ndarray, integral_state: np.ndarray | None = None) -> np.ndarray:
        """The feedback law, without state.

        Parameters
        ----------
        estimates : array_like, shape ``(..., 2)``
            ``[ŷ (m), θ̂ (rad)]``.
        integral_state : array_like, shape ``(...)``, optional
            ``∫ŷ dt`` (m·s); ignored when the integral gain is zero.

        Returns
        -------
        ndarray, shape ``(...)``
            Turn rate, rad/s (not limited).
        """
        estimates = np.asarray(estimates, dtype=float)
        u = estimates @ self.gains.as_array() + self.feedforward
        if self.integral and integral_state is not None:
            u = u + self.integral * integral_state
        return u

    @property
    def integral_state(self) -> np.ndarray:
        """``∫ŷ dt`` of every trajectory since :meth:`reset`, shape ``(N,)``, m·s."""
        return self._state.copy()

    def reset(self, count: int) -> None:
        """Zero the integral of ``ŷ`` for ``count`` trajectories.

        Parameters
        ----------
        count : int
            Number of trajectories.
        """
        object.__setattr__(self, "_state", np.zeros(check_int_at_least("count", count, 1)))

    def command(self, estimates: np.ndarray, *, dt: float,
                index: np.ndarray | None = None) -> np.ndarray:
        """Commands for the trajectories ``index``; then integrate ``ŷ`` over ``dt``.

        Parameters
        ----------
        estimates : array_like, shape ``(K, 2)``
            ``[ŷ (m), θ̂ (rad)]``.
        dt : float
            Control period, s.
        index : ndarray of int, shape ``(K,)``, optional
            Which trajectories (default: all, after ``reset(K)``).

        Returns
        -------
        ndarray, shape ``(K,)``
            Turn rates, rad/s (not limited).
        """
        estimates = np.asarray(estimates, dtype=float)
        if self._state.shape[0] == 0:
            raise ParameterError("controller", "not reset", "call reset(count) before command()")
        if index is None:
            index = np.arange(self._state.shape[0])
        u = self.law(estimates, self._state[index])
        self._state[index] += estimates[:, 0] * dt
        return u

    def poles(self, speed: float) -> np.ndarray:
        """Closed-loop poles with exact estimates (1/s).

        The loop of :func:`closed_loop` with :attr:`gains` only (the integral gain is not
        included).

        Parameters
        ----------
        speed : float
            Forward speed ``U``, m/s (> 0).

        Returns
        -------
        ndarray, shape ``(2,)``
            The poles, 1/s.
        """
        return np.asarray(closed_loop(speed, self.gains).poles())

    def check_stability(self, speed: float, *, strict: bool = False) -> np.ndarray:
        """Poles of the nominal loop; warn (or raise if ``strict``) when any has Re ≥ 0.

        Parameters
        ----------
        speed : float
            Forward speed ``U``, m/s (> 0).
        strict : bool, default False
            Raise :class:`ParameterError` instead of warning with :class:`StabilityWarning`.

        Returns
        -------
        ndarray, shape ``(2,)``
            The poles, 1/s.
        """
        check_nonnegative("speed", speed)
        poles = self.poles(speed)
        if np.any(poles.real >= 0.0):
            text = ", ".join(f"{p:.3g}" for p in poles)
            message = (
                f"gains K_y={self.gains.k_y:g}, K_theta={self.gains.k_theta:g} make the nominal "
                f"loop unstable at U={speed:g} m/s (poles {text}); stable gains need "
                "K_theta < 0 and K_y < 0"
            )
            if strict:
                raise ParameterError("gains", (self.gains.k_y, self.gains.k_theta), message)
            warnings.warn(message, StabilityWarning, stacklevel=2)
        return poles
