"""Power-law fits ``y = A·a^B`` of the elements of C across tunnel widths (§3.3.2, Eq. 3.11).

The dissertation fitted each non-negligible element of C with MATLAB's Curve Fitting Toolbox:
nonlinear least squares, *Bisquare* robust option, Levenberg–Marquardt, 99 % confidence bounds.
:func:`fit_power_law` reproduces that procedure with SciPy:

* **Robust loss: iteratively reweighted least squares (IRLS) with Tukey bisquare weights**, each
  weighted step solved by :func:`scipy.optimize.least_squares` (Levenberg–Marquardt). This is
  the toolbox's documented *Bisquare* algorithm (leverage-adjusted residuals, robust scale
  ``MAD/0.6745``, tuning constant 4.685). SciPy's built-in ``loss=`` options (``soft_l1``,
  ``huber``, ``cauchy``, ``arctan``) are not redescending: they bound an outlier's influence but
  never remove it, whereas bisquare gives a gross outlier zero weight. The price is a non-convex
  problem, which is why the iteration starts from a log–log linear fit (exact for clean data).
* **Residuals relative to the data by default** (``(A a^B − y)/|y|``). C spans orders of
  magnitude across widths (``a^−5``: a factor 3000 over a 5× range), so absolute residuals let
  the narrowest widths decide the fit alone; ``residuals="absolute"`` gives the toolbox's
  unweighted behaviour.
* **Confidence bounds** from the Gauss–Newton covariance of the final weighted problem,
  ``s² (JᵀWJ)⁻¹`` with ``s² = Σ w r² / (n − 2)``, and Student's t with ``n − 2`` degrees of
  freedom — the usual bounds of a nonlinear fit (the toolbox's robust variant may differ in how
  it estimates ``s``). They describe the uncertainty of the parameters under the fitted model;
  where the data are deterministic (designs, not measurements) they measure how far the data
  are from a power law over the chosen range, not a measurement error.

The fit is computed in a well-scaled form ``y = A'·(a/a_ref)^B`` (``a_ref`` the geometric mean of
the abscissae) and transformed exactly to ``(A, B)``, covariance included.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from ..._validation import as_finite_array, check_choice, check_positive
from ...errors import ParameterError

__all__ = ["MIN_POINTS", "ROBUST", "PowerLawFit", "fit_power_law"]

#: Fewest points a two-parameter fit with confidence bounds and a robust scale accepts.
MIN_POINTS = 4

#: Robust options: Tukey bisquare IRLS, or plain (non-robust) nonlinear least squares.
ROBUST = ("bisquare", "none")

_RESIDUALS = ("relative", "absolute")
_MAD_TO_SIGMA = 0.6745


@dataclass(frozen=True)
class PowerLawFit:
    """A fitted power law ``y = coefficient · x^exponent``.

    Parameters
    ----------
    coefficient : float
        ``A``, in the units of ``y`` per unit of ``x^exponent``.
    exponent : float
        ``B`` (dimensionless).
    coefficient_bounds, exponent_bounds : tuple of float
        Lower and upper confidence bounds at ``level``.
    level : float
        Confidence level of the bounds (e.g. 0.99).
    weights : ndarray, shape ``(n,)``
        Final robust weights in ``[0, 1]`` (all 1 for ``robust="none"``).
    residuals : ndarray, shape ``(n,)``
        Final residuals, relative or absolute as chosen.
    iterations : int
        IRLS iterations used (1 for ``robust="none"``).
    robust, residual_kind : str
        The options the fit used.
    """

    coefficient: float
    exponent: float
    coefficient_bounds: tuple[float, float]
    exponent_bounds: tuple[float, float]
    level: float
    weights: np.ndarray
    residuals: np.ndarray
    iterations: int
    robust: str
    residual_kind: str

    def __call__(self, x: np.ndarray | float) -> np.ndarray:
        """Evaluate ``A·x^B`` (same units as the data), shape of ``x``."""
        return self.coefficient * np.asarray(x, dtype=float) ** self.exponent

    def contains_exponent(self, value: float) -> bool:
        """Whether ``value`` lies within the exponent's confidence bounds.

        Parameters
        ----------
        value : float
            A candidate exponent.

        Returns
        -------
        bool
            True if ``value`` is within :attr:`exponent_bounds` (inclusive).
        """
        low, high = self.exponent_bounds
        return bool(low <= value <= high)

    @property
    def outliers(self) -> np.ndarray:
        """Indices of the points the robust fit gave zero weight, shape ``(k,)``."""
        return np.flatnonzero(self.weights == 0.0)


def _bisquare(residuals: np.ndarray, leverage: np.ndarray, tuning: float) -> np.ndarray:
    adjusted = residuals / np.sqrt(np.clip(1.0 - leverage, 1e-12, None))
    scale = np.median(np.abs(adjusted - np.median(adjusted))) / _MAD_TO_SIGMA
    if scale <= 1e-14 * max(1.0, float(np.max(np.abs(adjusted)))):
        return np.ones_like(residuals)  # (nearly) exact fit: nothing to down-weight
    u = adjusted / (tuning * scale)
    return np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)


def fit_power_law(
    x: np.ndarray,
    y: np.ndarray,
    *,
    level: float = 0.99,
    robust: str = "bisquare",
    residuals: str = "relative",
    tuning: float = 4.685,
    max_iterations: int = 100,
    tolerance: float = 1e-10,
) -> PowerLawFit:
    """Fit ``y = A·x^B`` by (robust) nonlinear least squares.

    Parameters
    ----------
    x : array_like, shape ``(n,)``
        Positive abscissae (here half-widths in m); at least :data:`MIN_POINTS` distinct values.
    y : array_like, shape ``(n,)``
        Non-zero ordinates of one sign (outliers of the other sign are allowed).
    level : float, default 0.99
        Confidence level of the bounds, in ``(0, 1)``.
    robust : {"bisquare", "none"}
        Tukey bisquare IRLS (the toolbox's *Bisquare*), or plain least squares.
    residuals : {"relative", "absolute"}
        ``(A x^B − y)/|y|`` or ``A x^B − y``.
    tuning : float, default 4.685
        Bisquare tuning constant (95 % efficiency for Gaussian errors).
    max_iterations : int, default 100
        Cap on IRLS iterations.
    tolerance : float, default 1e-10
        Relative change of the parameters at which IRLS stops.

    Returns
    -------
    PowerLawFit

    Raises
    ------
    ParameterError
        Too few points, non-positive ``x``, zero ``y`` with relative residuals, or an invalid
        option.
    """
    x = as_finite_array("x", x).ravel()
    y = as_finite_array("y", y).ravel()
    if x.shape != y.shape:
        raise ParameterError("y", f"array of shape {y.shape}", f"must match x {x.shape}")
    distinct = np.unique(x).size
    if distinct < MIN_POINTS:
        raise ParameterError(
            "x", x.tolist(), f"{distinct} distinct value(s): a power-law fit with confidence "
            f"bounds needs at least {MIN_POINTS}",
        )
    if np.any(x <= 0.0):
        raise ParameterError("x", float(x[x <= 0.0][0]), "must be positive for a power law")
    check_choice("robust", robust, ROBUST)
    check_choice("residuals", residuals, _RESIDUALS)
    check_positive("tuning", tuning)
    level = check_positive("level", level)
    if level >= 1.0:
        raise ParameterError("level", level, "must be below 1")
    if residuals == "relative" and np.any(y == 0.0):
        raise ParameterError("y", 0.0, "relative residuals need non-zero data")
    sign = 1.0 if np.count_nonzero(y > 0.0) >= np.count_nonzero(y < 0.0) else -1.0
    same = sign * y > 0.0
    if np.count_nonzero(same) < 2:
        raise ParameterError("y", y.tolist(), "needs at least two values of one sign")

    x_ref = float(np.exp(np.mean(np.log(x))))
    y_scale = float(np.exp(np.mean(np.log(np.abs(y[same])))))
    xs = np.log(x / x_ref)
    ys = y / y_scale
    denominators = np.abs(ys) if residuals == "relative" else np.ones_like(ys)
    # start: straight line through the points of the majority sign in log–log space
    slope, intercept = np.polyfit(xs[same], np.log(sign * ys[same]), 1)
    params = np.array([sign * np.exp(intercept), slope])

    def residual(p: np.ndarray) -> np.ndarray:
        return (p[0] * np.exp(p[1] * xs) - ys) / denominators

    def jacobian(p: np.ndarray) -> np.ndarray:
        power = np.exp(p[1] * xs)
        return np.column_stack([power, p[0] * xs * power]) / denominators[:, None]

    weights = np.ones_like(ys)
    iterations = 0
    for iterations in range(1, max_iterations + 1):  # noqa: B007 - used after the loop
        root = np.sqrt(weights)
        solution = optimize.least_squares(
            lambda p, root=root: root * residual(p),
            params,
            jac=lambda p, root=root: root[:, None] * jacobian(p),
            method="lm",
            xtol=1e-15,
            ftol=1e-15,
            gtol=1e-15,
        )
        change = np.abs(solution.x - params) / np.maximum(np.abs(params), 1e-300)
        params = solution.x
        if robust == "none":
            break
        jac = jacobian(params)
        gram = jac.T @ jac
        leverage = np.einsum("ij,jk,ik->i", jac, np.linalg.pinv(gram), jac)
        new_weights = _bisquare(residual(params), leverage, tuning)
        if np.count_nonzero(new_weights) <= 2:
            raise ParameterError(
                "y", y.tolist(), "the robust fit rejected all but two points: the data do not "
                "follow a power law",
            )
        settled = np.max(change) < tolerance and np.allclose(new_weights, weights, atol=1e-12)
        weights = new_weights
        if settled:
            break

    r = residual(params)
    jac = jacobian(params)
    dof = x.size - 2
    s2 = float(np.sum(weights * r * r) / dof)
    covariance = s2 * np.linalg.pinv(jac.T @ (weights[:, None] * jac))
    # (A', B) with x in units of x_ref and y in units of y_scale → (A, B)
    a_prime, exponent = params
    coefficient = a_prime * y_scale * x_ref ** (-exponent)
    transform = np.array(
        [[y_scale * x_ref ** (-exponent), -coefficient * np.log(x_ref)], [0.0, 1.0]]
    )
    covariance = transform @ covariance @ transform.T
    t = float(stats.t.ppf(0.5 * (1.0 + level), dof))
    half = t * np.sqrt(np.clip(np.diag(covariance), 0.0, None))
    return PowerLawFit(
        coefficient=float(coefficient),
        exponent=float(exponent),
        coefficient_bounds=(float(coefficient - half[0]), float(coefficient + half[0])),
        exponent_bounds=(float(exponent - half[1]), float(exponent + half[1])),
        level=level,
        weights=weights,
        residuals=r if residuals == "relative" else r * y_scale,
        iterations=iterations,
        robust=robust,
        residual_kind=residuals,
    )
