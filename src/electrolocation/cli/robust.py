"""``electrolocation robust``: robustness of the tunnel controller to the tunnel width (§3.3.2).

By default the study uses the built-in ``tunnel`` scenario: its sensor, speed, gains (the
real-root rule), harmonics, turn-rate limit and control period, with C(a) from Algorithm 1 at
each width. ``--thesis-c`` takes C(a) from Eq. 3.13 (a in metres) and the gains and speed of
§3.5.1 instead; the simulations (d) then run the thesis' gains and speed with the designed
estimator, since the text's C has no image scale to process images with.
"""

from __future__ import annotations

import argparse

import numpy as np

__all__ = ["parse_widths", "register"]

_DEFAULT_WIDTHS = "0.075:0.30:10"
#: Defaults (control period s, duration s) for the designed loop and for --thesis-c: the
#: text's K_θ = −40 1/s needs a short period (the sampled loop is marginal at 0.05 s).
_DEFAULTS = {"designed": (None, 40.0), "thesis": (0.01, 60.0)}


def parse_widths(text: str) -> np.ndarray:
    """Parse ``MIN:MAX:N`` (m, m, count) into ``N`` evenly spaced half-widths (m), ``(N,)``.

    Parameters
    ----------
    text : str
        The ``--widths`` value, ``MIN:MAX:N`` (m, m, integer count).

    Returns
    -------
    ndarray, shape ``(N,)``
        The half-widths from ``MIN`` to ``MAX`` inclusive, m.

    Raises
    ------
    ParameterError
        When the text is malformed, ``MIN ≥ MAX`` or ``N < 1``.
    """
    from ..errors import ParameterError

    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        low, high, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ParameterError("--widths", text, "expected MIN:MAX:N (metres, metres, integer "
                             "count), e.g. 0.075:0.30:10") from None
    if not (np.isfinite(low) and np.isfinite(high)) or high <= low:
        raise ParameterError("--widths", text, "needs finite MIN < MAX")
    if count < 1:
        raise ParameterError("--widths", text, "N must be positive")
    return np.round(np.linspace(low, high, count), 12)  # 0.15, not 0.15000000000000002


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``robust`` command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The command line's sub-commands.
    """
    parser = subparsers.add_parser(
        "robust",
        help="robustness of the tunnel controller to the tunnel width (§3.3.2)",
        description="Fit C(a) across tunnel half-widths with power laws and compute the "
        "margin in Δa/a_m four ways: (a) μ with independent complex element perturbations "
        "(the text's structure), (b) one real parameter for all elements (exact), (c) the "
        "linear loop with the true C(a), (d) nonlinear simulations in tunnels of each width.",
    )
    parser.add_argument("--nominal-half-width", type=float, default=0.15, metavar="A",
                        help="a_m, the half-width the controller is designed for (m)")
    parser.add_argument("--widths", default=_DEFAULT_WIDTHS, metavar="MIN:MAX:N",
                        help=f"half-widths to fit and sweep over (m, m, count; default "
                        f"{_DEFAULT_WIDTHS})")
    parser.add_argument("--thesis-c", action="store_true",
                        help="C(a) from Eq. 3.13 (a in m) with K_y = -20, K_theta = -40, "
                        "U = 0.1524 m/s (§3.5.1) instead of designing them")
    parser.add_argument("--control-period", type=float, default=None, metavar="T",
                        help="s, for the sampled check (c) and the simulations (d); default "
                        "the scenario's 0.05, or 0.01 with --thesis-c")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="simulated time per run (s); default 40, or 60 with --thesis-c")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(handler=run)


def _setup(args: argparse.Namespace):
    from ..assembly import build_controller
    from ..control.feedback import Gains
    from ..jobs.robust import THESIS_GAINS, THESIS_SPEED, DesignedC, ThesisC
    from ..navigate.reference import LineReference
    from ..scenario import load_scenario
    from ..sensor import RingSensor

    scenario = load_scenario("tunnel")
    sensor = RingSensor(receptors=scenario.sensor.receptors, radius=scenario.sensor.radius,
                        current=scenario.sensor.current)
    world = DesignedC(sensor=sensor, harmonics=scenario.estimator.harmonics)
    kind = "thesis" if args.thesis_c else "designed"
    period, duration = _DEFAULTS[kind]
    period = scenario.simulation.control_period if period is None else period
    settings = {
        "world": world,
        "control_period": period if args.control_period is None else args.control_period,
        "duration": duration if args.duration is None else args.duration,
        "turn_rate_limit": scenario.vehicle.turn_rate_limit,
    }
    if args.thesis_c:
        return ThesisC(), THESIS_SPEED, Gains(*THESIS_GAINS), settings
    gains = build_controller(scenario.controller, speed=scenario.vehicle.speed,
                             reference=LineReference(), scenario_name=scenario.name).gains
    return world, scenario.vehicle.speed, gains, settings


def _renamed(error):
    """Name CLI options instead of the API's parameters in errors."""
    from ..errors import ParameterError

    names = {"half_widths": "--widths", "nominal_half_width": "--nominal-half-width",
             "control_period": "--control-period", "duration": "--duration"}
    if isinstance(error, ParameterError) and error.parameter in names:
        return ParameterError(names[error.parameter], error.value, error.reason)
    return error


def run(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from ..errors import ParameterError
    from ..jobs.robust import analyse_robustness
    from ._common import print_json

    widths = parse_widths(args.widths)
    source, speed, gains, settings = _setup(args)
    with tqdm(total=6, desc="robust", unit="stage", delay=2.0, leave=False) as bar:
        def on_stage(label: str) -> None:
            if bar.postfix:  # a stage has finished
                bar.update(1)
            bar.set_postfix_str(label)

        try:
            report = analyse_robustness(source, widths, args.nominal_half_width, speed, gains,
                                        on_stage=on_stage, progress=True, **settings)
        except ParameterError as error:
            raise _renamed(error) from None
    payload = report.to_dict()
    if args.json:
        print_json(payload)
        return 0
    print(_table(payload))
    return 0


def _pct(value: float | None) -> str:
    return "none" if value is None else f"{100 * value:+.1f} %"


def _walk(edges: dict, what: str) -> str:
    if edges["lower_ok"] is None:
        return f"not every run {what} at a_m"
    return (f"every run {what} from {_pct(edges['lower_ok'])} to {_pct(edges['upper_ok'])} "
            f"(first failure {_pct(edges['lower_failed'])} / {_pct(edges['upper_failed'])})")


def _table(p: dict) -> str:
    s = p["settings"]
    m = p["margins"]
    a, b, c, d = (m[k] for k in ("complex_independent", "real_repeated", "linear_sweep",
                                 "simulated"))
    widths = s["half_widths"]
    lines = [
        "Robustness of the tunnel controller to the tunnel width (§3.3.2)",
        f"C(a): {p['source']}",
        f"a_m = {s['nominal_half_width']:g} m; {len(widths)} half-widths "
        f"{widths[0]:g}–{widths[-1]:g} m",
        f"U = {s['speed']:g} m/s, K_y = {s['gains']['k_y']:.4g} rad/(m·s), "
        f"K_θ = {s['gains']['k_theta']:.4g} 1/s; nominal poles "
        + ", ".join(f"{re:.4g}" + (f"{im:+.4g}j" if im else "")
                    for re, im in zip(s["nominal_poles"]["real"], s["nominal_poles"]["imag"],
                                      strict=True))
        + " 1/s",
        "",
        "Power-law fits C_e = A·a^B (robust bisquare NLS, 99 % bounds, a in m)",
        f"{'element':>9} {'A':>12} {'B':>8} {'99 % bounds on B':>20} {'Eq. 3.11 B':>11} "
        f"{'agrees':>7} {'outliers (m)':>13}",
    ]
    for f in p["fits"]:
        ref = f["eq_3_11"]
        low, high = f["exponent_bounds"]
        agrees = f["exponent_agrees"]
        lines.append(
            f"{f['element']:>9} {f['coefficient']:>12.4e} {f['exponent']:>8.3f} "
            f"{f'[{low:.3f}, {high:.3f}]':>20} "
            f"{'—' if ref is None else format(ref['exponent'], '.2f'):>11} "
            f"{'—' if agrees is None else ('yes' if agrees else 'no'):>7} "
            f"{', '.join(f'{w:g}' for w in f['outliers']) or '—':>13}"
        )
    lines += [
        "",
        "Margins in Δa/a_m (the text: 13.63 %, structure (a))",
        f"(a) complex independent elements (μ): {100 * a['margin']:.2f} %   "
        f"μ_peak = {a['mu_peak']:.4f} at ω = {a['mu_peak_frequency']:.4g} rad/s "
        f"(lower bound {a['mu_lower_bound_at_peak']:.4f})",
        "(b) one real parameter, exact:        "
        + ("none found" if b["margin"] is None else f"{100 * b['margin']:.2f} %")
        + f"   (wider: {_pct(b['increase'])}, narrower: "
        + ("none" if b["decrease"] is None else _pct(-b["decrease"]))
        + f", searched to ±{100 * b['limit']:g} %)",
        f"(c) linear loop with the true C(a):   continuous: lost at "
        f"{_pct(c['continuous']['lower'])} / {_pct(c['continuous']['upper'])} (narrower / "
        f"wider); sampled at {c['sampled']['control_period']:g} s: "
        + ("unstable at a_m" if not c["sampled"]["nominal_stable"] else
           f"lost at {_pct(c['sampled']['lower'])} / {_pct(c['sampled']['upper'])}"),
    ]
    if d is None:
        lines.append("(d) not simulated")
    else:
        e, st = d["edges"], d["settled_edges"]
        lines += [
            f"(d) simulations ({len(d['initial_conditions'])} initial conditions per width, "
            f"{d['duration']:g} s at {d['control_period']:g} s): "
            + _walk(e, "converging") + "; " + _walk(st, "settled"),
            "",
            f"{'a (m)':>7} {'Δa/a_m':>8} {'settled':>8} {'converging':>11} "
            f"{'not conv.':>10} {'collided':>9} {'worst settling (s)':>19} "
            f"{'min clearance (mm)':>19}",
        ]
        o = d["outcomes"]
        for k, a_k in enumerate(d["half_widths"]):
            settle = d["worst_settling_time"][k]
            lines.append(
                f"{a_k:>7.4f} {100 * d['ratio'][k]:>+7.1f}% {o['settled'][k]:>8.2f} "
                f"{o['converging'][k]:>11.2f} {o['not_converging'][k]:>10.2f} "
                f"{o['collided'][k]:>9.2f} {'—' if settle is None else f'{settle:.2f}':>19} "
                f"{1e3 * d['min_clearance'][k]:>19.1f}"
            )
    return "\n".join(lines)
