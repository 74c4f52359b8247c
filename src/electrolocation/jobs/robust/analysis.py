"""The whole §3.3.2 study in one call: C(a) across widths, fits, and the margins (a)–(d).

:func:`analyse_robustness` validates the inputs, computes C over the half-widths, fits each
non-negligible element with a power law (:mod:`.fits`), builds the uncertainty model with the
fitted exponents as weights, and evaluates

* (a) the complex independent-element margin (μ),
* (b) the exact real repeated-parameter margin,
* (c) the linear loop with the true C(a) (continuous, and sampled at the control period),
* (d) nonlinear simulations of the nominal design in tunnels of each width.

:meth:`RobustnessReport.to_dict` gives the JSON-ready summary the CLI prints.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ..._validation import check_positive
from ...control.feedback import Gains
from ...errors import ParameterError
from .family import EQ_3_11, CSource, DesignedC, Element, check_half_widths, significant_elements
from .fits import MIN_POINTS, PowerLawFit, fit_power_law
from .margins import (
    ComplexMargin,
    LinearSweep,
    RealMargin,
    complex_independent_margin,
    linear_sweep,
    real_repeated_margin,
)
from .simulate import INITIAL_CONDITIONS, OUTCOMES, WidthSimulation, simulate_widths
from .uncertainty import UncertaintyModel, check_nominal_loop

__all__ = [
    "ASSUMPTIONS",
    "ElementFit",
    "RobustnessReport",
    "analyse_robustness",
    "check_widths_for_fit",
    "fit_elements",
]

#: What each margin assumes (for reports).
ASSUMPTIONS = {
    "complex_independent": "C = (I + W Δ) C_m, W = fitted exponents, independent complex δ per "
    "element with |δ| ≤ Δa/a_m (the text's structure); continuous-time linear loop",
    "real_repeated": "the same linearised C, one real δ = Δa/a_m common to every element; exact "
    "(closed-loop eigenvalues); continuous-time linear loop",
    "linear_sweep": "no linearised uncertainty: q̂ = C_m† C(a) q with C(a) itself at each "
    "width; linear loop, continuous and sampled (zero-order hold at the control period)",
    "simulated": "nonlinear truth: nominal estimator and gains in tunnels of each width, "
    "images from the field model, turn-rate limit, sampled at the control period, from the "
    "listed initial conditions",
}


@dataclass(frozen=True)
class ElementFit:
    """The power-law fit of one element of C across widths.

    Parameters
    ----------
    element : Element
        The element of C.
    fit : PowerLawFit
        Its power law ``|C_e(a)| ≈ coefficient · a**exponent``.
    reference : tuple of float or None
        ``(coefficient, exponent)`` of the same element in Eq. 3.11, if it has one.
    """

    element: Element
    fit: PowerLawFit
    reference: tuple[float, float] | None

    @property
    def exponent_agrees(self) -> bool | None:
        """Whether Eq. 3.11's exponent lies within the fit's confidence bounds."""
        return None if self.reference is None else self.fit.contains_exponent(self.reference[1])


def check_widths_for_fit(half_widths: object, minimum: float = 0.0) -> np.ndarray:
    """Half-widths (m) valid for a fit: above ``minimum``, at least :data:`MIN_POINTS` distinct.

    Parameters
    ----------
    half_widths : array_like, shape ``(N,)``
        Half-widths, m.
    minimum : float, default 0
        Each must exceed it, m (the sensor's ring radius).

    Returns
    -------
    ndarray, shape ``(N,)``
        The sorted unique widths, m.

    Raises
    ------
    ParameterError
        If a width is invalid or fewer than :data:`MIN_POINTS` are distinct.
    """
    widths = check_half_widths(half_widths, minimum)
    unique = np.unique(widths)
    if unique.size < MIN_POINTS:
        raise ParameterError(
            "half_widths", widths.tolist(), f"{unique.size} distinct width(s): fitting C(a) "
            f"with power laws and 99 % bounds needs at least {MIN_POINTS}",
        )
    return unique


def fit_elements(
    half_widths: np.ndarray,
    matrices: np.ndarray,
    row_names: tuple[str, ...],
    *,
    elements: Sequence[Element] | None = None,
    threshold: float = 1e-6,
    level: float = 0.99,
    robust: str = "bisquare",
    residuals: str = "relative",
) -> tuple[ElementFit, ...]:
    """Fit every non-negligible element of C(a) with ``A·a^B``.

    Parameters
    ----------
    half_widths : array_like, shape ``(N,)``
        m.
    matrices : array_like, shape ``(N, n, 2)``
        C at each width.
    row_names : tuple of str
        Harmonic names of the n rows.
    elements : sequence of Element, optional
        Which elements (default: :func:`~.family.significant_elements` with ``threshold``).
    threshold, level, robust, residuals
        See :func:`~.family.significant_elements` and :func:`~.fits.fit_power_law`.

    Returns
    -------
    tuple of ElementFit
    """
    raw = check_half_widths(half_widths)
    check_widths_for_fit(raw)
    matrices = np.asarray(matrices, dtype=float)
    if matrices.ndim != 3 or matrices.shape[0] != raw.size or matrices.shape[2] != 2:
        raise ParameterError("matrices", matrices.shape, f"must have shape ({raw.size}, n, 2)")
    order = np.argsort(raw)
    if elements is None:
        elements = significant_elements(matrices, row_names, threshold)
    out = []
    for e in elements:
        fit = fit_power_law(raw[order], matrices[order, e.row, e.column], level=level,
                            robust=robust, residuals=residuals)
        out.append(ElementFit(e, fit, EQ_3_11.get((e.row_name, e.state))))
    return tuple(out)


@dataclass(frozen=True)
class RobustnessReport:
    """Everything :func:`analyse_robustness` computed.

    Parameters
    ----------
    source, simulation_world : str
        Descriptions of the C(a) source and of the world of the simulations.
    nominal_half_width : float
        ``a_m``, m.
    half_widths : ndarray, shape ``(N,)``
        Sorted distinct half-widths, m.
    speed : float
        U, m/s.
    gains : Gains
        The nominal feedback gains.
    control_period : float
        s.
    poles : ndarray, shape ``(2,)``
        Nominal closed-loop poles, 1/s.
    matrices : ndarray, shape ``(N, n, 2)``
        C at each half-width.
    fits : tuple of ElementFit
        Power-law fit of each significant element.
    model : UncertaintyModel
        C_m at ``a_m`` with the fitted exponents as weights.
    complex_independent, real_repeated, linear_sweep, simulated
        Margins (a)–(d) (``simulated`` is None when not simulated).
    """

    source: str
    simulation_world: str
    nominal_half_width: float
    half_widths: np.ndarray
    speed: float
    gains: Gains
    control_period: float
    poles: np.ndarray
    matrices: np.ndarray
    fits: tuple[ElementFit, ...]
    model: UncertaintyModel
    complex_independent: ComplexMargin
    real_repeated: RealMargin
    linear_sweep: LinearSweep
    simulated: WidthSimulation | None

    def to_dict(self) -> dict:
        """JSON-ready summary (NaN → None); SI units, listed under ``units``."""
        a = self.complex_independent
        b = self.real_repeated
        c = self.linear_sweep
        d = self.simulated
        fits = [
            {
                "element": item.element.label,
                "row": item.element.row_name,
                "state": item.element.state,
                "coefficient": item.fit.coefficient,
                "coefficient_bounds": list(item.fit.coefficient_bounds),
                "exponent": item.fit.exponent,
                "exponent_bounds": list(item.fit.exponent_bounds),
                "level": item.fit.level,
                "outliers": [float(self.half_widths[k]) for k in item.fit.outliers],
                "eq_3_11": None if item.reference is None else {
                    "coefficient": item.reference[0], "exponent": item.reference[1]},
                "exponent_agrees": item.exponent_agrees,
            }
            for item in self.fits
        ]
        linear = [v for v in c.continuous_edges if v is not None]
        sampled_edges = c.sampled_edges or (None, None)
        margins = {
            "complex_independent": {
                "margin": a.margin, "mu_peak": a.mu_peak, "mu_peak_frequency": a.peak_frequency,
                "mu_lower_bound_at_peak": a.lower_bound, "frequencies": a.frequencies,
                "mu": a.mu, "assumes": ASSUMPTIONS["complex_independent"],
            },
            "real_repeated": {
                "margin": _finite(b.margin), "increase": b.increase, "decrease": b.decrease,
                "limit": b.limit, "assumes": ASSUMPTIONS["real_repeated"],
            },
            "linear_sweep": {
                "margin": min(abs(v) for v in linear) if linear else None,
                "continuous": {"lower": c.continuous_edges[0], "upper": c.continuous_edges[1]},
                "sampled": {"lower": sampled_edges[0], "upper": sampled_edges[1],
                            "nominal_stable": c.sampled_nominal_stable,
                            "control_period": c.control_period},
                "half_widths": c.half_widths, "ratio": c.ratio,
                "max_real_pole": c.max_real_pole, "spectral_radius": c.spectral_radius,
                "assumes": ASSUMPTIONS["linear_sweep"],
            },
            "simulated": None if d is None else _simulated(d, self.nominal_half_width),
        }
        return _clean({
            "source": self.source,
            "simulation_world": self.simulation_world,
            "settings": {
                "nominal_half_width": self.nominal_half_width,
                "half_widths": self.half_widths,
                "speed": self.speed,
                "gains": {"k_y": self.gains.k_y, "k_theta": self.gains.k_theta},
                "control_period": self.control_period,
                "nominal_poles": {"real": self.poles.real, "imag": self.poles.imag},
                "weights": {e.label: float(w) for e, w in
                            zip(self.model.elements, self.model.weights, strict=True)},
            },
            "fits": fits,
            "margins": margins,
            "mu_peak": a.mu_peak,
            "mu_peak_frequency": a.peak_frequency,
            "units": {
                "half_widths": "m", "speed": "m/s", "k_y": "rad/(m s)", "k_theta": "1/s",
                "margins": "Δa/a_m (fraction)", "frequencies": "rad/s", "poles": "1/s",
                "coefficient": "units of C per m^exponent", "settling_time": "s",
                "min_clearance": "m", "control_period": "s", "duration": "s",
            },
        })


def _simulated(d: WidthSimulation, nominal: float) -> dict:
    edges = d.edges(nominal, "converging")
    found = [abs(v) for v in (edges["lower_failed"], edges["upper_failed"]) if v is not None]
    return {
        "margin": min(found) if found else None,
        "edges": edges,
        "settled_edges": d.edges(nominal, "settled"),
        "half_widths": d.half_widths,
        "ratio": d.ratio,
        "outcomes": {name: d.fraction(name) for name in OUTCOMES},
        "worst_settling_time": d.worst_settling_time,
        "min_clearance": d.min_clearance.min(axis=1),
        "initial_conditions": d.initial_conditions,
        "duration": d.duration,
        "control_period": d.control_period,
        "assumes": ASSUMPTIONS["simulated"],
    }


def _finite(value: float) -> float | None:
    return None if not np.isfinite(value) else float(value)


def _clean(value: object) -> object:
    """Arrays to lists, NaN/inf to None, recursively."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if np.isfinite(value) else None
    return value


def analyse_robustness(
    source: CSource,
    half_widths: np.ndarray,
    nominal_half_width: float,
    speed: float,
    gains: Gains,
    *,
    control_period: float = 0.05,
    simulate: bool = True,
    duration: float = 40.0,
    turn_rate_limit: float = np.pi / 2,
    world: DesignedC | None = None,
    initial_conditions: Sequence[tuple[float, float]] = INITIAL_CONDITIONS,
    on_stage: Callable[[str], None] | None = None,
    progress: bool = False,
) -> RobustnessReport:
    """Run the robustness study of §3.3.2 and its extensions.

    Parameters
    ----------
    source : CSource
        C(a): :class:`~.family.DesignedC` (design) or :class:`~.family.ThesisC` (Eq. 3.13).
    half_widths : array_like, shape ``(N,)``
        Widths to fit and sweep over (m); at least 4 distinct, each above the sensor radius.
    nominal_half_width : float
        ``a_m`` (m), within the range of ``half_widths``.
    speed : float
        U in m/s.
    gains : Gains
        Must stabilise the nominal loop.
    control_period : float, default 0.05
        s; for the sampled check of (c) and the simulations (d).
    simulate : bool, default True
        Run (d).
    duration : float, default 40
        Simulated seconds for (d).
    turn_rate_limit : float, default π/2
        Vehicle turn-rate limit for (d), rad/s.
    world : DesignedC, optional
        Sensor and field model of (d) (its estimator is designed at ``a_m``); default: the
        source if it is a DesignedC, else ``DesignedC()``.
    initial_conditions : sequence of (float, float)
        See :func:`~.simulate.simulate_widths`.
    on_stage : callable, optional
        Called with a short label as each stage starts (for progress displays).
    progress : bool
        Engine progress bar during (d).

    Raises
    ------
    ParameterError
        Too few widths, a width that leaves no room for the sensor, ``a_m`` outside the range,
        or gains that leave the nominal loop unstable.
    """
    if not isinstance(source, CSource):
        raise ParameterError("source", source, "must be a DesignedC or ThesisC")
    if world is None:
        world = source if isinstance(source, DesignedC) else DesignedC()
    minimum = max(source.minimum_half_width, world.sensor.radius if simulate else 0.0)
    widths = check_widths_for_fit(half_widths, minimum)
    a_m = check_positive("nominal_half_width", nominal_half_width)
    if not widths[0] <= a_m <= widths[-1]:
        raise ParameterError(
            "nominal_half_width", a_m, f"must lie within the range of the half-widths "
            f"[{widths[0]:g}, {widths[-1]:g}] m",
        )
    speed = check_positive("speed", speed)
    poles = check_nominal_loop(speed, gains)
    control_period = check_positive("control_period", control_period)
    if simulate:
        duration = check_positive("duration", duration)

    def stage(label: str) -> None:
        if on_stage is not None:
            on_stage(label)

    stage("C(a) across widths")
    matrices = source.matrices(widths)
    nominal = source.matrix(a_m)
    stage("power-law fits")
    elements = significant_elements(np.concatenate([matrices, nominal[None]]), source.row_names)
    fits = fit_elements(widths, matrices, source.row_names, elements=elements)
    model = UncertaintyModel(nominal, elements, np.array([f.fit.exponent for f in fits]), a_m)
    stage("(a) mu, complex independent")
    complex_margin = complex_independent_margin(speed, gains, model)
    stage("(b) real repeated")
    real_margin = real_repeated_margin(speed, gains, model)
    stage("(c) linear sweep")
    sweep = linear_sweep(speed, gains, nominal, source, widths, a_m, matrices=matrices,
                         control_period=control_period)
    simulated = None
    if simulate:
        stage("(d) simulations")
        simulated = simulate_widths(world, a_m, widths, speed, gains,
                                    control_period=control_period, duration=duration,
                                    turn_rate_limit=turn_rate_limit,
                                    initial_conditions=initial_conditions, progress=progress)
    return RobustnessReport(
        source=source.description,
        simulation_world=world.description,
        nominal_half_width=a_m,
        half_widths=widths,
        speed=speed,
        gains=gains,
        control_period=control_period,
        poles=poles,
        matrices=matrices,
        fits=fits,
        model=model,
        complex_independent=complex_margin,
        real_repeated=real_margin,
        linear_sweep=sweep,
        simulated=simulated,
    )
