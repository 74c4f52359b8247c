"""Robust-stability margins in Δa/a_m of the tunnel controller (§3.3.2), three linear ways.

See :mod:`.uncertainty` for the loop, the uncertainty model ``C = (I + WΔ) C_m`` and the M–Δ
interconnection ``M(s) = L (sI − A − BK)⁻¹ B · K C_m† R``.

The plant has one input, so ``M(s) = u(s) v`` is **rank one** for every s, and for independent
complex scalars μ has the closed form ``Σ_e |u_e(jω) v_e|``; the D-scaling bound of :mod:`.mu`
is exact for it. Written out (``k = −U K_y``, ``c = −K_θ``, ``β_y``, ``β_θ`` the averages of
``|W_e|`` over the y and θ elements weighted by ``C_m,e²``):

    μ(ω) = (k β_y + c β_θ ω) / |k − ω² + j c ω|,

which depends on the gains only through ``k/c²`` and peaks near ``√(β_y² + β_θ²)`` for an
over-damped loop.

Margins:

* (a) :func:`complex_independent_margin` — independent complex δ_e: 1/max_ω μ(M(jω));
* (b) :func:`real_repeated_margin` — one real δ for every element (``Δ = δ I``): exact, from the
  eigenvalues of ``A + BK(I + δ C_m† R L)`` by scanning and bisection;
* (c) :func:`linear_sweep` — no linearised uncertainty: ``ẋ = (A + B K C_m† C(a)) x`` with
  C(a) from the source itself, continuous and (optionally) sampled with a zero-order hold at the
  control period, as the navigation engine runs it.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ..._validation import as_finite_array, check_int_at_least, check_positive
from ...control.feedback import Gains, closed_loop
from ...errors import ParameterError
from .family import CSource, check_half_widths
from .mu import mu_lower_bound, mu_upper_bound
from .uncertainty import (
    UncertaintyModel,
    check_nominal_loop,
    interconnection,
    loop_matrix,
    sampled_loop_matrix,
)

__all__ = [
    "ComplexMargin",
    "LinearSweep",
    "RealMargin",
    "complex_independent_margin",
    "linear_sweep",
    "real_repeated_margin",
]


@dataclass(frozen=True)
class ComplexMargin:
    """Margin (a): independent complex perturbations per element.

    Parameters
    ----------
    mu_peak : float
        Peak over frequency of the μ upper bound.
    peak_frequency : float
        Where it occurs, rad/s.
    margin : float
        ``1 / mu_peak``: the largest ``|Δa/a_m|`` with guaranteed stability.
    lower_bound : float
        A μ lower bound at the peak frequency (equal to ``mu_peak`` when the bound is tight).
    frequencies : ndarray, shape ``(F,)``
        Frequency grid (rad/s), the refined peak included.
    mu : ndarray, shape ``(F,)``
        μ upper bound on the grid.
    """

    mu_peak: float
    peak_frequency: float
    margin: float
    lower_bound: float
    frequencies: np.ndarray
    mu: np.ndarray


def _default_frequencies(speed: float, gains: Gains, points: int) -> np.ndarray:
    poles = np.abs(closed_loop(speed, gains).poles())
    low, high = float(np.min(poles)), float(np.max(poles))
    return np.logspace(np.log10(low) - 3.0, np.log10(high) + 3.0, points)


def complex_independent_margin(
    speed: float,
    gains: Gains,
    model: UncertaintyModel,
    *,
    frequencies: np.ndarray | None = None,
    points: int = 241,
) -> ComplexMargin:
    """Margin (a): μ of M(jω) for independent complex δ_e, its peak and ``1/μ_peak``.

    Parameters
    ----------
    speed : float
        U in m/s.
    gains : Gains
        The feedback gains (stabilising the nominal loop).
    model : UncertaintyModel
        The uncertainty model ``C = (I + WΔ) C_m``.
    frequencies : array_like, optional
        Grid in rad/s (positive); default ``points`` log-spaced values from 10⁻³ of the slowest
        to 10³ of the fastest closed-loop pole. The peak is refined between grid points, and
        ω = 0 is checked too.
    points : int, default 241
        Size of the default grid (≥ 3).

    Raises
    ------
    ParameterError
        If the nominal loop is unstable (then no margin exists).
    """
    check_nominal_loop(speed, gains)
    m_sys = interconnection(speed, gains, model)
    if frequencies is None:
        grid = _default_frequencies(speed, gains, check_int_at_least("points", points, 3))
    else:
        grid = np.sort(np.atleast_1d(as_finite_array("frequencies", frequencies)).ravel())
        if grid.size < 3 or grid[0] <= 0.0:
            raise ParameterError("frequencies", grid.tolist(),
                                 "need at least 3 positive values (rad/s)")
    response = np.asarray(m_sys(1j * grid)).reshape(len(model.elements), len(model.elements), -1)
    values = np.empty(grid.size)
    scaling = None
    for k in range(grid.size):
        bound = mu_upper_bound(response[:, :, k], initial_scaling=scaling)
        values[k] = bound.value
        scaling = bound.scaling

    def mu_at(omega: float) -> float:
        matrix = np.asarray(m_sys(1j * omega)).reshape(len(model.elements), -1)
        return mu_upper_bound(matrix).value

    best = int(np.argmax(values))
    peak, peak_omega = float(values[best]), float(grid[best])
    if 0 < best < grid.size - 1:
        result = optimize.minimize_scalar(
            lambda log_w: -mu_at(float(np.exp(log_w))),
            bounds=(np.log(grid[best - 1]), np.log(grid[best + 1])),
            method="bounded", options={"xatol": 1e-9},
        )
        if -result.fun > peak:
            peak, peak_omega = float(-result.fun), float(np.exp(result.x))
    at_zero = mu_at(0.0)
    if at_zero >= peak:
        peak, peak_omega = at_zero, 0.0
    frequencies_out = np.append(grid, peak_omega)
    values_out = np.append(values, peak)
    order = np.argsort(frequencies_out, kind="stable")
    lower = mu_lower_bound(np.asarray(m_sys(1j * peak_omega)).reshape(len(model.elements), -1))
    return ComplexMargin(
        mu_peak=peak,
        peak_frequency=peak_omega,
        margin=1.0 / peak if peak > 0 else float("inf"),
        lower_bound=lower,
        frequencies=frequencies_out[order],
        mu=values_out[order],
    )


@dataclass(frozen=True)
class RealMargin:
    """Margin (b): one real δ = Δa/a_m common to every element (exact).

    Parameters
    ----------
    increase : float or None
        Smallest δ > 0 (wider tunnel) at which a pole reaches the imaginary axis; None if the
        loop stays stable up to ``limit``.
    decrease : float or None
        The same for δ < 0 (narrower tunnel), as a positive number.
    margin : float
        ``min(increase, decrease)`` of those that exist (``inf`` if neither).
    limit : float
        Largest ``|δ|`` searched.
    """

    increase: float | None
    decrease: float | None
    margin: float
    limit: float


def _max_real(matrix: np.ndarray) -> float:
    return float(np.max(np.linalg.eigvals(matrix).real))


def _first_crossing(stable, stable_many, start: float, stop: float, samples: int,
                    tolerance: float) -> float | None:
    """First value from start to stop (scanned, then bisected) where ``stable`` fails."""
    values = np.linspace(start, stop, samples)
    flags = stable_many(values)
    if np.all(flags):
        return None
    k = int(np.argmin(flags))
    good, bad = values[k - 1], values[k]
    while abs(bad - good) > tolerance * max(1.0, abs(bad)):
        middle = 0.5 * (good + bad)
        if stable(middle):
            good = middle
        else:
            bad = middle
    return float(0.5 * (good + bad))


def real_repeated_margin(
    speed: float,
    gains: Gains,
    model: UncertaintyModel,
    *,
    limit: float = 10.0,
    samples: int = 4001,
    tolerance: float = 1e-12,
) -> RealMargin:
    """Margin (b): the smallest real ``|δ|`` destabilising ``A + BK(I + δ C_m† R L)``.

    Parameters
    ----------
    speed : float
        U in m/s.
    gains : Gains
        The feedback gains (stabilising the nominal loop).
    model : UncertaintyModel
        The uncertainty model ``C = (I + WΔ) C_m``.
    limit : float, default 10
        Largest ``|δ|`` searched on each side.
    samples : int, default 4001
        Scan points per side before bisection.
    tolerance : float, default 1e-12
        Bisection tolerance on δ.
    """
    check_nominal_loop(speed, gains)
    limit = check_positive("limit", limit)
    direction = model.estimate_map(model.right @ model.left)
    base = loop_matrix(speed, gains, np.eye(2))
    slope = loop_matrix(speed, gains, direction) - loop_matrix(speed, gains, np.zeros((2, 2)))

    def stable_many(deltas: np.ndarray) -> np.ndarray:
        matrices = base + deltas[:, None, None] * slope
        return np.max(np.linalg.eigvals(matrices).real, axis=-1) < 0.0

    def stable(delta: float) -> bool:
        return bool(stable_many(np.array([delta]))[0])

    samples = check_int_at_least("samples", samples, 3)
    up = _first_crossing(stable, stable_many, 0.0, limit, samples, tolerance)
    down = _first_crossing(stable, stable_many, 0.0, -limit, samples, tolerance)
    down = None if down is None else -down
    found = [v for v in (up, down) if v is not None]
    return RealMargin(increase=up, decrease=down, margin=min(found) if found else float("inf"),
                      limit=limit)


@dataclass(frozen=True)
class LinearSweep:
    """Margin (c): the linear loop with the true C(a) across half-widths.

    Parameters
    ----------
    half_widths : ndarray, shape ``(N,)``, m
        The tunnel half-widths.
    ratio : ndarray, shape ``(N,)``
        ``Δa/a_m = a/a_m − 1``.
    max_real_pole : ndarray, shape ``(N,)``
        Largest real part of the continuous loop's poles, 1/s (stable if < 0).
    spectral_radius : ndarray or None, shape ``(N,)``
        Of the sampled loop (stable if < 1); None without a control period.
    continuous_edges, sampled_edges : tuple of (float or None)
        ``(lower, upper)``: Δa/a_m nearest to the nominal on each side at which the loop loses
        stability (bisected between grid widths); None if it stays stable to the range's end.
        ``sampled_edges`` is None without a control period and ``(0, 0)`` when the sampled
        loop is unstable already at the nominal width.
    sampled_nominal_stable : bool or None
        Whether the sampled loop is stable at ``a_m`` with exact estimates.
    control_period : float or None
        s.
    """

    half_widths: np.ndarray
    ratio: np.ndarray
    max_real_pole: np.ndarray
    spectral_radius: np.ndarray | None
    continuous_edges: tuple[float | None, float | None]
    sampled_edges: tuple[float | None, float | None] | None
    sampled_nominal_stable: bool | None
    control_period: float | None

    @property
    def continuous_stable(self) -> np.ndarray:
        """Per width, shape ``(N,)``."""
        return self.max_real_pole < 0.0

    @property
    def sampled_stable(self) -> np.ndarray | None:
        """Per width, shape ``(N,)``."""
        return None if self.spectral_radius is None else self.spectral_radius < 1.0


def _edges(widths, flags, nominal, stable, tolerance):
    """Nearest loss of stability below and above the nominal width (as Δa/a_m)."""
    edges = []
    for side in (-1, 1):
        order = np.argsort(side * (widths - nominal))
        chain = [(nominal, True)] + [
            (widths[k], flags[k]) for k in order if side * (widths[k] - nominal) > 0
        ]
        edge = None
        for (a_good, ok_good), (a_bad, ok_bad) in itertools.pairwise(chain):
            if ok_good and not ok_bad:
                good, bad = a_good, a_bad
                while abs(bad - good) > tolerance * nominal:
                    middle = 0.5 * (good + bad)
                    if stable(middle):
                        good = middle
                    else:
                        bad = middle
                edge = 0.5 * (good + bad) / nominal - 1.0
                break
            if not ok_good:
                break
        edges.append(edge)
    return tuple(edges)


def linear_sweep(
    speed: float,
    gains: Gains,
    nominal: np.ndarray,
    source: CSource,
    half_widths: np.ndarray,
    nominal_half_width: float,
    *,
    matrices: np.ndarray | None = None,
    control_period: float | None = None,
    tolerance: float = 1e-4,
) -> LinearSweep:
    """Margin (c): stability of ``A + B K C_m† C(a)`` across half-widths.

    Parameters
    ----------
    speed : float
        U in m/s.
    gains : Gains
        The feedback gains.
    nominal : ndarray, shape ``(n, 2)``
        ``C_m`` (the estimator's C).
    source : CSource
        Gives C(a) at any width (used to bisect between grid widths).
    half_widths : array_like, shape ``(N,)``
        m.
    nominal_half_width : float
        ``a_m`` in m.
    matrices : ndarray, shape ``(N, n, 2)``, optional
        C at ``half_widths`` if already computed.
    control_period : float, optional
        Also check the loop sampled with a zero-order hold at this period (s).
    tolerance : float, default 1e-4
        Bisection tolerance on a/a_m.
    """
    check_nominal_loop(speed, gains)
    widths = check_half_widths(half_widths, source.minimum_half_width)
    a_m = check_positive("nominal_half_width", nominal_half_width)
    pinv = np.linalg.pinv(np.asarray(nominal, dtype=float))
    if matrices is None:
        matrices = source.matrices(widths)
    maps = np.einsum("ij,njk->nik", pinv, matrices)
    real = np.array([_max_real(loop_matrix(speed, gains, e)) for e in maps])

    def continuous(a: float) -> bool:
        return _max_real(loop_matrix(speed, gains, pinv @ source.matrix(a))) < 0.0

    cont_edges = _edges(widths, real < 0.0, a_m, continuous, tolerance)
    radius = sampled = nominal_ok = None
    if control_period is not None:
        period = check_positive("control_period", control_period)

        def rho(e: np.ndarray) -> float:
            matrix = sampled_loop_matrix(speed, gains, e, period)
            return float(np.max(np.abs(np.linalg.eigvals(matrix))))

        radius = np.array([rho(e) for e in maps])
        nominal_ok = rho(np.eye(2)) < 1.0
        if nominal_ok:
            sampled = _edges(widths, radius < 1.0, a_m,
                             lambda a: rho(pinv @ source.matrix(a)) < 1.0, tolerance)
        else:
            sampled = (0.0, 0.0)
    return LinearSweep(
        half_widths=widths,
        ratio=widths / a_m - 1.0,
        max_real_pole=real,
        spectral_radius=radius,
        continuous_edges=cont_edges,
        sampled_edges=sampled,
        sampled_nominal_stable=nominal_ok,
        control_period=control_period,
    )
