"""Robustness of the tunnel controller to the tunnel width (§3.3.2), four ways.

A controller and estimator designed for a nominal half-width ``a_m`` run in a tunnel of another
half-width ``a``; how far can ``Δa/a_m`` go? The answer depends on what is assumed:

* :mod:`.family` — C(a) from the designs themselves or from the text's Eq. 3.13;
* :mod:`.fits` — power laws ``A·a^B`` for each element (robust bisquare NLS, 99 % bounds);
* :mod:`.mu` — the structured singular value (D-scaling upper bound, phase lower bound);
* :mod:`.uncertainty` — the uncertainty model ``C = (I + WΔ) C_m`` and the M–Δ form;
* :mod:`.margins` — (a) μ with independent complex element perturbations (the text's
  structure), (b) one real parameter for all elements (exact), (c) the linear loop with the
  true C(a);
* :mod:`.simulate` — (d) nonlinear closed-loop simulations across widths, batched;
* :mod:`.analysis` — all of it in one call, with a JSON-ready report.
"""

from .analysis import (
    ASSUMPTIONS,
    ElementFit,
    RobustnessReport,
    analyse_robustness,
    check_widths_for_fit,
    fit_elements,
)
from .family import (
    EQ_3_11,
    EQ_3_13,
    THESIS_GAINS,
    THESIS_SPEED,
    CSource,
    DesignedC,
    Element,
    ThesisC,
    check_half_widths,
    significant_elements,
)
from .fits import MIN_POINTS, PowerLawFit, fit_power_law
from .margins import (
    ComplexMargin,
    LinearSweep,
    RealMargin,
    complex_independent_margin,
    linear_sweep,
    real_repeated_margin,
)
from .mu import MuBound, mu_lower_bound, mu_upper_bound
from .simulate import INITIAL_CONDITIONS, OUTCOMES, TunnelRow, WidthSimulation, simulate_widths
from .uncertainty import (
    UncertaintyModel,
    check_nominal_loop,
    interconnection,
    loop_matrix,
    sampled_loop_matrix,
)

__all__ = [
    "ASSUMPTIONS",
    "EQ_3_11",
    "EQ_3_13",
    "INITIAL_CONDITIONS",
    "MIN_POINTS",
    "OUTCOMES",
    "THESIS_GAINS",
    "THESIS_SPEED",
    "CSource",
    "ComplexMargin",
    "DesignedC",
    "Element",
    "ElementFit",
    "LinearSweep",
    "MuBound",
    "PowerLawFit",
    "RealMargin",
    "RobustnessReport",
    "ThesisC",
    "TunnelRow",
    "UncertaintyModel",
    "WidthSimulation",
    "analyse_robustness",
    "check_half_widths",
    "check_nominal_loop",
    "check_widths_for_fit",
    "complex_independent_margin",
    "fit_elements",
    "fit_power_law",
    "interconnection",
    "linear_sweep",
    "loop_matrix",
    "mu_lower_bound",
    "mu_upper_bound",
    "real_repeated_margin",
    "sampled_loop_matrix",
    "significant_elements",
    "simulate_widths",
]
