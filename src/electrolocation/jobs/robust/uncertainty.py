"""The uncertainty model of C about the nominal design, and the loop matrices it enters.

The loop: a controller (gains K) and an estimator ``q̂ = C_m† v`` designed at the nominal
half-width ``a_m``, running in a tunnel whose WFI outputs are ``v = C q``. With the plant of
Eq. 3.7 (``ẋ = A x + B u``, ``x = q``) and ``u = K q̂``,

    ẋ = (A + B K C_m† C) x.

**Uncertainty model (Eq. 3.15–3.17).** Each perturbed element ``e = (i, j)`` of C follows
``C_e(a) ≈ C_m,e (1 + W_e Δa/a_m)`` with ``W_e`` its power-law exponent, so
``ΔC = Σ_e δ_e W_e C_m,e e_i e_jᵀ``. When every row has one perturbed element (true at the
centre of a tunnel, where b_odd sees only y and b_even only θ) this is ``C = (I + WΔ) C_m``
with ``W = diag(W_e)``, ``Δ = diag(δ_e)`` — the order docs/physics.md gives; the text's
``C_m(I + WΔ)`` does not conform.

**M–Δ form.** With ``z = L x`` (``L`` the n_e×2 matrix holding ``C_m,e`` in row e, column j_e),
``w = Δ z`` and ``R`` the n×n_e matrix holding ``W_e`` in row i_e, column e,
``q̂ = C_m†(C_m + R Δ L) x = x + C_m† R w`` (``C_m† C_m = I``), hence

    ẋ = (A + BK) x + B K C_m† R w,   z = L x,
    M(s) = L (sI − A − BK)⁻¹ B · K C_m† R   (:func:`interconnection`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import control

from ..._validation import check_positive
from ...control.feedback import Gains, StaticFeedback, closed_loop, plant
from ...errors import ParameterError
from .family import Element

__all__ = [
    "UncertaintyModel",
    "check_nominal_loop",
    "interconnection",
    "loop_matrix",
    "sampled_loop_matrix",
]


def check_nominal_loop(speed: float, gains: Gains) -> np.ndarray:
    """Poles of the nominal loop (1/s); raise :class:`ParameterError` if any has Re ≥ 0.

    Parameters
    ----------
    speed : float
        Forward speed ``U``, m/s (> 0).
    gains : Gains
        The feedback gains.

    Returns
    -------
    ndarray, shape ``(2,)``
        The poles, 1/s.
    """
    if not isinstance(gains, Gains):
        raise ParameterError("gains", gains, "must be a Gains")
    return StaticFeedback(gains).check_stability(check_positive("speed", speed), strict=True)


@dataclass(frozen=True)
class UncertaintyModel:
    """Per-element multiplicative uncertainty of C about the nominal design.

    Parameters
    ----------
    nominal : ndarray, shape ``(n, 2)``
        ``C_m``, the C the estimator was designed with (columns y, θ).
    elements : tuple of Element
        The perturbed elements (non-negligible ones).
    weights : ndarray, shape ``(n_e,)``
        ``W_e``: the relative change of element e per unit Δa/a_m (its power-law exponent).
    nominal_half_width : float
        ``a_m`` in m.
    """

    nominal: np.ndarray
    elements: tuple[Element, ...]
    weights: np.ndarray
    nominal_half_width: float

    def __post_init__(self) -> None:
        nominal = np.asarray(self.nominal, dtype=float)
        weights = np.asarray(self.weights, dtype=float).ravel()
        if nominal.ndim != 2 or nominal.shape[1] != 2:
            raise ParameterError("nominal", nominal.shape, "must have shape (n, 2)")
        if len(self.elements) == 0 or weights.shape != (len(self.elements),):
            raise ParameterError("weights", weights.tolist(), "need one weight per element")
        for e in self.elements:
            if not 0 <= e.row < nominal.shape[0]:
                raise ParameterError("elements", e, "row outside C")
        object.__setattr__(self, "nominal", nominal)
        object.__setattr__(self, "weights", weights)
        check_positive("nominal_half_width", self.nominal_half_width)

    @property
    def left(self) -> np.ndarray:
        """``L``, shape ``(n_e, 2)``: ``z = L q`` are the perturbed elements' contributions."""
        out = np.zeros((len(self.elements), 2))
        for k, e in enumerate(self.elements):
            out[k, e.column] = self.nominal[e.row, e.column]
        return out

    @property
    def right(self) -> np.ndarray:
        """``R``, shape ``(n, n_e)``: ``ΔC = R Δ L``."""
        out = np.zeros((self.nominal.shape[0], len(self.elements)))
        for k, e in enumerate(self.elements):
            out[e.row, k] = self.weights[k]
        return out

    @property
    def pseudo_inverse(self) -> np.ndarray:
        """``C_m†``, shape ``(2, n)``."""
        return np.linalg.pinv(self.nominal)

    def perturbed(self, deltas: np.ndarray | float) -> np.ndarray:
        """``C_m + R diag(δ) L`` for δ per element (or one δ for all), shape ``(n, 2)``.

        Parameters
        ----------
        deltas : array_like, shape ``(n_e,)``, or float
            Perturbation per element (real or complex), or one for all.

        Returns
        -------
        ndarray, shape ``(n, 2)``
            The perturbed C (real when every δ is real).
        """
        d = np.broadcast_to(np.asarray(deltas, dtype=complex), (len(self.elements),))
        out = self.nominal + self.right @ (d[:, None] * self.left)
        return out.real if np.all(np.isreal(d)) else out

    def estimate_map(self, c: np.ndarray) -> np.ndarray:
        """``C_m† C``: the static map from the true states to the estimates, shape ``(2, 2)``.

        Parameters
        ----------
        c : array_like, shape ``(n, 2)``
            The true C.

        Returns
        -------
        ndarray, shape ``(2, 2)``
            ``E`` with ``q̂ = E q``.
        """
        return self.pseudo_inverse @ np.asarray(c)


def loop_matrix(speed: float, gains: Gains, estimate_map: np.ndarray) -> np.ndarray:
    """``A + B K E`` for ``q̂ = E q`` (continuous time), shape ``(2, 2)``, 1/s.

    Parameters
    ----------
    speed : float
        Forward speed ``U``, m/s (> 0).
    gains : Gains
        The feedback gains ``K``.
    estimate_map : array_like, shape ``(2, 2)``
        ``E``, from the true states to the estimates.

    Returns
    -------
    ndarray, shape ``(2, 2)``
        The loop's state matrix, 1/s.
    """
    system = plant(speed)
    return np.asarray(system.A) + np.asarray(system.B) @ gains.as_array()[None, :] @ estimate_map


def sampled_loop_matrix(
    speed: float, gains: Gains, estimate_map: np.ndarray, control_period: float
) -> np.ndarray:
    """``Φ + Γ K E``: the loop sampled with a zero-order hold at ``control_period`` (s).

    This is how :class:`~electrolocation.navigate.ClosedLoop` runs it: the image is read at the
    start of each period and the turn rate held constant over it.

    Parameters
    ----------
    speed : float
        Forward speed ``U``, m/s (> 0).
    gains : Gains
        The feedback gains ``K``.
    estimate_map : array_like, shape ``(2, 2)``
        ``E``, from the true states to the estimates (its real part is used).
    control_period : float
        Sampling period, s.

    Returns
    -------
    ndarray, shape ``(2, 2)``
        The sampled loop's transition matrix (stable if its spectral radius is < 1).
    """
    discrete = control.c2d(plant(speed), check_positive("control_period", control_period), "zoh")
    return (np.asarray(discrete.A)
            + np.asarray(discrete.B) @ gains.as_array()[None, :] @ np.asarray(estimate_map).real)


def interconnection(speed: float, gains: Gains, model: UncertaintyModel) -> control.StateSpace:
    """``M(s) = L (sI − A − BK)⁻¹ B K C_m† R`` as a python-control system (n_e → n_e).

    Parameters
    ----------
    speed : float
        U in m/s.
    gains : Gains
        The feedback gains ``K``.
    model : UncertaintyModel
        The uncertainty model (``C_m``, ``L``, ``R``).

    Returns
    -------
    control.StateSpace
        Inputs ``w`` (the perturbation outputs), outputs ``z``; 2 states.
    """
    loop = closed_loop(speed, gains)  # input r added to u, outputs q
    feed = gains.as_array()[None, :] @ model.pseudo_inverse @ model.right  # (1, n_e)
    return model.left * loop * feed
