"""An H∞ controller for the linearised unicycle (the text's next step, §6.1.2).

Plant: ``ẏ = U θ``, ``θ̇ = u`` with both estimates measured, ``G(s) = [U/s², 1/s]ᵀ`` (Eq. 3.7).
:func:`hinf_design` solves the H∞ problem of a generalised plant with python-control's
:func:`control.hinfsyn` (which needs slycot: ``pip install 'electrolocation[hinf]'``): inputs
the estimate noise ``n`` (two channels), a turn-rate disturbance ``d`` at the plant input and
the command ``u``; outputs

* ``z_y = w_p(s) y``, ``w_p = (s/M + ω_b) / (s + ω_b)``: lateral error weighted 1 (per noise
  standard deviation) below the bandwidth ``ω_b`` (rad/s) and ``1/M`` above it (``M = 2``);
* ``z_θ = w_θ θ``: a small constant heading weight — with one input ``G K`` has rank one and
  ``S`` an eigenvalue 1 at every frequency, so both outputs cannot be asked to track;
* ``z_u = W_u(s) u``, ``W_u = (1/u_s)(s/ω_b + 1)/(s/10²ω_b + 1)``: the command's cost (``u_s``
  the turn rate that costs as much as one noise standard deviation of error), rising above
  the bandwidth: roll-off against noise;
* ``z_T = δ_C q``: multiplicative uncertainty of the loop gain, the relative change of C over
  the widths the loop must tolerate (``δ_C = max |(a/a_m)^p − 1|`` for ``C ∝ a^p`` over
  ``a/a_m ∈ [1 − δ_a, 1 + δ_a]``: the width uncertainty of the robustness study; C falls like
  ``a⁻⁵``), capped at 0.99;
* ``v = −(q + n)`` to the controller, ``u = K(s) v``, with ``q`` scaled to the noise model
  (``N⁻¹ q``, ``N = diag(σ_y, σ_θ)`` the standard deviations of the estimates).

Weights that rise at low frequency (integral action: ``w_p`` with a pole at ``−0.1 ω_b``, or
noise weighed only above the bandwidth) gave controllers with slow poles that make the loop
conditionally stable: stable at the design width, unstable once a wider tunnel lowers the loop
gain (at ``a ≥ 0.25 m`` for ``a_m = 0.15 m``, where C is 8 % of its design value). The flat
low-frequency weights here keep the loop stable across the whole width family
(``tests/control/test_hinf.py``), like the static gains.

The input disturbance keeps the synthesis from cancelling the plant's slow poles (a pure
sensitivity design leaves closed-loop modes at the integrators). The double integrator sits on
the imaginary axis, which the Riccati solutions exclude, so the design plant has its poles at
``+0.01 ω_b`` (slightly unstable, so the controller must move them); controller modes above
``cutoff`` are residualised; the result is checked on the true plant
(:attr:`HinfDesign.poles`). ``γ`` is the achieved norm of the weighted loop.

:class:`HinfController` steps the controller's discrete-time realisation (Tustin at the control
period, computed once per period seen) per trajectory; it implements the
:class:`~electrolocation.navigate.Controller` protocol: ``u = K(z)(−q̂)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import control

from .._validation import check_int_at_least, check_nonnegative, check_positive, check_real
from ..errors import DesignError, ParameterError

__all__ = ["HinfController", "HinfDesign", "hinf_design"]

#: The design plant's integrators are moved to −_SHIFT·ω_b (slightly unstable).
_SHIFT = -1e-2
#: High-frequency gain of the command weight over its low-frequency gain.
_ROLL = 1e2
#: Corner of the command weight over the bandwidth.
_CORNER = 1.0

_INSTALL = "pip install 'electrolocation[hinf]' (or: pip install slycot)"


@dataclass(frozen=True)
class HinfDesign:
    """The result of :func:`hinf_design`.

    Parameters
    ----------
    controller : control.StateSpace
        Continuous-time ``K(s)``: inputs ``(e_y, e_θ)`` = ``−(ŷ, θ̂)`` (m, rad), output
        ``u`` (rad/s).
    gamma : float
        Achieved H∞ norm of the weighted closed loop (< 1: all three specifications met).
    speed : float
        ``U``, m/s.
    poles : ndarray
        Poles of the loop with the true (integrating) plant and exact estimates, 1/s.
    """

    controller: control.StateSpace
    gamma: float
    speed: float
    poles: np.ndarray

    @property
    def order(self) -> int:
        """Number of controller states."""
        return int(self.controller.nstates)


def _augmented(plant: control.StateSpace, w_p: control.StateSpace, heading_weight: float,
               w_u: control.StateSpace, delta_c: float, disturbance: float
               ) -> control.StateSpace:
    """Generalised plant: inputs ``(n_y, n_θ, d, u)``, outputs ``(z_y, z_θ, z_u, z_T, v_y, v_θ)``.

    ``q = G (u + d_s d)``, ``z = (w_p q_y, w_θ q_θ, W_u u, δ_C q)``, ``v = −(q + n)``: noise
    ``n`` at the (scaled) estimates, a turn-rate disturbance ``d`` at the input (which keeps
    the synthesis from cancelling the plant's slow poles), ``δ_C`` the gain uncertainty.
    """
    Ag, Bg, Cg = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
    Aw, Bw, Cw, Dw = (np.asarray(m, dtype=float) for m in (w_p.A, w_p.B, w_p.C, w_p.D))
    Au, Bu, Cu, Du = (np.asarray(m, dtype=float) for m in (w_u.A, w_u.B, w_u.C, w_u.D))
    ng, nw, nu = Ag.shape[0], Aw.shape[0], Au.shape[0]
    size = ng + nw + nu
    A = np.zeros((size, size))
    A[:ng, :ng] = Ag
    A[ng:ng + nw, :ng] = Bw @ Cg[:1]
    A[ng:ng + nw, ng:ng + nw] = Aw
    A[ng + nw:, ng + nw:] = Au
    B = np.zeros((size, 4))
    B[:ng, 2:3] = disturbance * Bg
    B[:ng, 3:4] = Bg
    B[ng + nw:, 3:4] = Bu
    C = np.zeros((7, size))
    D = np.zeros((7, 4))
    C[0, :ng] = (Dw @ Cg[:1])[0]
    C[0, ng:ng + nw] = Cw[0]
    C[1, :ng] = heading_weight * Cg[1]
    C[2, ng + nw:] = Cu[0]
    D[2, 3] = Du[0, 0]
    C[3:5, :ng] = delta_c * Cg
    C[5:7, :ng] = -Cg
    D[5:7, 0:2] = -np.eye(2)
    return control.ss(A, B, C, D)


def _drop_fast(system: control.StateSpace, cutoff: float) -> control.StateSpace:
    """Residualise the modes faster than ``cutoff`` (rad/s), keeping the DC gain.

    The synthesis leaves a mode at ~10¹⁰ rad/s (from the command weight's high-frequency
    pole), which Tustin's rule would put at z ≈ −1.
    """
    from scipy.linalg import schur

    A = np.asarray(system.A, dtype=float)
    if A.shape[0] == 0:
        return system
    T, Z, slow = schur(A, output="real", sort=lambda re, im: np.hypot(re, im) < cutoff)
    if slow == A.shape[0]:
        return system
    B = Z.T @ np.asarray(system.B, dtype=float)
    C = np.asarray(system.C, dtype=float) @ Z
    D = np.asarray(system.D, dtype=float)
    # fast states at their steady state: x₂ = −T₂₂⁻¹ B₂ e (T is block upper triangular)
    T11, T12, T22 = T[:slow, :slow], T[:slow, slow:], T[slow:, slow:]
    x2 = -np.linalg.solve(T22, B[slow:])
    return control.ss(T11, B[:slow] + T12 @ x2, C[:, :slow], D + C[:, slow:] @ x2)


def _plant(speed: float, shift: float) -> control.StateSpace:
    return control.ss([[-shift, speed], [0.0, -shift]], [[0.0], [1.0]], np.eye(2),
                      np.zeros((2, 1)))


def hinf_design(speed: float, *, bandwidth: float = 0.5, command_scale: float = 0.1,
                lateral_noise: float = 1e-3, heading_noise: float = 0.09,
                width_uncertainty: float = 0.1, exponent: float = -5.0,
                peak_sensitivity: float = 2.0, heading_weight: float = 0.1,
                disturbance: float = 1.0, cutoff: float = 1e3) -> HinfDesign:
    """Design the mixed-sensitivity controller (see the module notes).

    Parameters
    ----------
    speed : float
        ``U``, m/s.
    bandwidth : float, default 0.5
        ``ω_b``, rad/s.
    command_scale : float, default 0.1
        ``u_s``: the turn rate (rad/s) that costs as much as one unit of the other outputs —
        with the estimates scaled to their noise, the command noise per standard deviation
        of estimate noise that is tolerated.
    lateral_noise, heading_noise : float, default 1e-3, 0.09
        Standard deviations of the estimates ``ŷ`` (m) and ``θ̂`` (rad) the noise weighting
        uses (default: WFI's ratio in the 0.30 m tunnel, ``σ_θ/σ_y ≈ 90`` rad/m, for white
        image noise).
    width_uncertainty : float, default 0.1
        ``δ_a``: relative half-width range ``a/a_m ∈ [1 − δ_a, 1 + δ_a]``.
    exponent : float, default -5
        ``p`` of ``C ∝ a^p``.
    peak_sensitivity : float, default 2
        ``M``.
    heading_weight : float, default 0.1
        Constant weight of the heading error in ``W₁`` (see the module notes).
    disturbance : float, default 1
        Scale of the turn-rate disturbance at the plant input, rad/s per unit.
    cutoff : float, default 1000
        Controller modes faster than this (rad/s) are residualised.

    Returns
    -------
    HinfDesign

    Raises
    ------
    DesignError
        Without slycot (naming the extra to install), or when no stabilising controller is
        found.
    """
    speed = check_positive("speed", speed)
    omega = check_positive("bandwidth", bandwidth)
    u_max = check_positive("command_scale", command_scale)
    scales = np.array([check_positive("lateral_noise", lateral_noise),
                       check_positive("heading_noise", heading_noise)])
    delta_a = check_nonnegative("width_uncertainty", width_uncertainty)
    if delta_a >= 1.0:
        raise ParameterError("width_uncertainty", width_uncertainty, "must be below 1")
    peak = check_positive("peak_sensitivity", peak_sensitivity)
    heading_weight = check_positive("heading_weight", heading_weight)
    disturbance = check_positive("disturbance", disturbance)
    try:
        import slycot  # noqa: F401
    except ImportError:
        raise DesignError(f"the H∞ design needs slycot: {_INSTALL}") from None
    plant_s = control.ss([], [], [], np.diag(1.0 / scales)) * _plant(speed, _SHIFT * omega)
    w_p = control.ss(control.tf([1.0 / peak, omega], [1.0, omega]))
    # the command's weight rises above the bandwidth: roll-off against noise
    roll = _CORNER * omega
    w_u = control.ss(control.tf([1.0 / roll, 1.0], [1.0 / (_ROLL * roll), 1.0]) * (1.0 / u_max))
    ratios = np.array([1.0 - delta_a, 1.0 + delta_a])
    delta_c = float(np.max(np.abs(ratios**exponent - 1.0))) if delta_a else 0.0
    augmented = _augmented(plant_s, w_p, heading_weight, w_u, min(delta_c, 0.99),
                           disturbance)
    from threadpoolctl import threadpool_limits

    try:
        # one BLAS thread: the synthesis is tiny, and threads spinning on busy cores made it
        # take seconds instead of a fifth of one
        with threadpool_limits(limits=1):
            k_scaled, _, gamma, _ = control.hinfsyn(augmented, 2, 1)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as error:
        raise DesignError(f"the H∞ synthesis failed: {error}") from None
    info = (gamma,)
    controller = _drop_fast(k_scaled * control.ss([], [], [], np.diag(1.0 / scales)),
                            check_positive("cutoff", cutoff))
    poles = _loop_poles(speed, controller)
    if np.any(poles.real >= 0.0):
        raise DesignError(f"the H∞ controller does not stabilise the true plant (poles "
                          f"{', '.join(f'{p:.3g}' for p in poles)})")
    return HinfDesign(controller=controller, gamma=float(info[0]), speed=speed, poles=poles)


def _loop_poles(speed: float, controller: control.StateSpace) -> np.ndarray:
    """Closed loop of the true plant and ``u = K(−q)``: its poles."""
    loop = control.feedback(_plant(speed, 0.0), controller, sign=-1)
    return np.asarray(loop.poles())


class HinfController:
    """The H∞ design as a :class:`~electrolocation.navigate.Controller`, per trajectory.

    Parameters
    ----------
    design : HinfDesign
        From :func:`hinf_design` (its ``K(s)`` takes ``−(ŷ, θ̂)`` and gives ``u``).
    feedforward : float, default 0
        Constant turn rate added to the command, rad/s.

    Attributes
    ----------
    state : ndarray, shape ``(N, n_k)``
        The controller states of every trajectory.
    """

    def __init__(self, design: HinfDesign, feedforward: float = 0.0) -> None:
        if not isinstance(design, HinfDesign):
            raise ParameterError("design", type(design).__name__, "must be a HinfDesign")
        self.design = design
        self.feedforward = check_real("feedforward", feedforward)
        self.state = np.zeros((0, design.order))
        self._discrete: dict[float, tuple[np.ndarray, ...]] = {}

    def realisation(self, dt: float) -> tuple[np.ndarray, ...]:
        """``(A, B, C, D)`` of ``K`` discretised with Tustin's rule at ``dt``.

        Parameters
        ----------
        dt : float
            Control period, s.

        Returns
        -------
        tuple of ndarray
            Shapes ``(n_k, n_k)``, ``(n_k, 2)``, ``(1, n_k)``, ``(1, 2)``.
        """
        dt = check_positive("dt", dt)
        if dt not in self._discrete:
            k = control.c2d(self.design.controller, dt, method="tustin")
            self._discrete[dt] = tuple(np.asarray(m, dtype=float) for m in (k.A, k.B, k.C, k.D))
        return self._discrete[dt]

    def reset(self, count: int) -> None:
        """Zero the controller states of ``count`` trajectories.

        Parameters
        ----------
        count : int
            Number of trajectories.
        """
        self.state = np.zeros((check_int_at_least("count", count, 1), self.design.order))

    def command(self, estimates: np.ndarray, *, dt: float,
                index: np.ndarray | None = None) -> np.ndarray:
        """Turn rates for the trajectories ``index``; then advance their controller states.

        Parameters
        ----------
        estimates : ndarray, shape ``(K, 2)``
            ``[ŷ (m), θ̂ (rad)]``.
        dt : float
            Control period, s.
        index : ndarray of int, shape ``(K,)``, optional
            Which trajectories (default: all).

        Returns
        -------
        ndarray, shape ``(K,)``
            Turn rates, rad/s (not limited).
        """
        if self.state.shape[0] == 0:
            raise ParameterError("controller", "not reset", "call reset(count) before command()")
        estimates = np.asarray(estimates, dtype=float).reshape(-1, 2)
        if index is None:
            index = np.arange(self.state.shape[0])
        A, B, C, D = self.realisation(dt)
        error = -estimates
        x = self.state[index]
        u = x @ C.T + error @ D.T
        self.state[index] = x @ A.T + error @ B.T
        return u[:, 0] + self.feedforward

    def __repr__(self) -> str:
        return (f"HinfController(order={self.design.order}, gamma={self.design.gamma:.3g}, "
                f"feedforward={self.feedforward:g})")
