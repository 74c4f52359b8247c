"""``electrolocation study``: comparison studies.

``study estimators`` runs every estimator kind with every controller kind at every noise level
on identical seeded data (:func:`electrolocation.jobs.estimators.run_estimator_study`) in the
tunnel, a corridor and a field (``--cases``; or one ``--scenario``) and prints one table of
``docs/estimation.md`` per case (or JSON), optionally with the H∞ design's μ margin and
noise-to-heading RMS next to the static gains', and a figure of error against noise.
"""

from __future__ import annotations

import argparse

__all__ = ["register"]

#: ``--quick``: the smoke test of the harness (seconds): the tunnel only, unless ``--cases``
#: names others.
_QUICK = {"noise": "0,1", "duration": 4.0, "particles": 32, "cases": "tunnel"}

#: The default ``--cases``.
_CASES = "tunnel,corridor,field"


def _levels(text: str) -> list[float]:
    from ..errors import ParameterError

    try:
        values = [1e-3 * float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise ParameterError("--noise", text, "expected comma-separated mV, e.g. "
                             "0,0.1,0.3,1,3") from None
    if not values or any(v < 0 for v in values):
        raise ParameterError("--noise", text, "needs non-negative levels (mV per sample)")
    return values


def _kinds(text: str, choices: tuple[str, ...], option: str) -> list[str]:
    from ..errors import ParameterError

    kinds = [part.strip() for part in text.split(",") if part.strip()]
    for kind in kinds:
        if kind not in choices:
            raise ParameterError(option, kind, f"must be among {', '.join(choices)}")
    return kinds


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``study`` and its sub-commands to the command line.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``electrolocation`` command's sub-parsers.
    """
    parser = subparsers.add_parser("study", help="comparison studies (estimators)")
    studies = parser.add_subparsers(dest="study", metavar="STUDY")
    studies.required = True
    est = studies.add_parser(
        "estimators", help="estimator × controller × sensor noise on identical seeded data",
        description="Run every estimator kind with every controller kind at every noise "
        "level (white noise per sample of the raw receptor waveform, through the chain's "
        "averaging) from each case's start poses, with one noise seed for all, and print "
        "RMS and largest errors of y-hat and theta-hat against the truth, settling time, "
        "collisions, finishes, clearance and microseconds per estimate. Cases: the tunnel "
        "(analytic, seven starts, about 3 minutes), the tank's corridor and field of "
        "cylinders (boundary elements, two starts each, several minutes each).")
    est.add_argument("--cases", default=None, metavar="CASE,...",
                     help=f"built-in cases (default {_CASES}; with --quick: tunnel)")
    est.add_argument("--scenario", default=None,
                     help="run this scenario (name or TOML path) instead of the cases")
    est.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                     help="override a value (TOML) of every case's scenario, e.g. "
                     "environment.half_width=0.3 with --cases tunnel")
    est.add_argument("--noise", default="0,0.1,0.3,1,3", metavar="MV,...",
                     help="noise levels, mV RMS per sample (default 0,0.1,0.3,1,3)")
    est.add_argument("--estimators", default="wfi,wfi-kalman,nonlinear,ukf,particle",
                     metavar="KIND,...", help="estimator kinds (and ukf-scale: the UKF "
                     "carrying the tunnel's half-width)")
    est.add_argument("--controllers", default="static,hinf", metavar="KIND,...",
                     help="controller kinds (static, hinf)")
    est.add_argument("--duration", type=float, default=None, metavar="S",
                     help="simulated time per run (default: the scenario's)")
    est.add_argument("--settle-after", type=float, default=10.0, metavar="S",
                     help="start of the settled window (s, default 10)")
    est.add_argument("--particles", type=int, default=256, metavar="N",
                     help="particles of the particle filter (default 256)")
    est.add_argument("--seed", type=int, default=0, help="noise and particle seed")
    est.add_argument("--quick", action="store_true",
                     help="noise 0 and 1 mV, 4 s, 32 particles, the tunnel only unless "
                     "--cases is given (a smoke test, seconds)")
    est.add_argument("--margins", action="store_true",
                     help="also the μ margin to width and the noise-to-heading RMS of the "
                     "static gains and the H∞ design")
    est.add_argument("--figure", default=None, metavar="PNG",
                     help="write the error-against-noise figure here (one line per "
                     "estimator, with the first controller, of the first case)")
    est.add_argument("--json", action="store_true", help="print one JSON object")
    est.set_defaults(handler=run_estimators)


def _margins(speed: float, gains, dt: float) -> dict:
    import numpy as np

    from ..control.hinf import hinf_design
    from ..jobs.estimators import (
        dynamic_complex_margin,
        noise_to_heading,
        width_uncertainty_model,
    )

    # the half-widths of `electrolocation robust` (0.075–0.30 m, ten)
    model = width_uncertainty_model(np.round(np.linspace(0.075, 0.30, 10), 12), 0.15)
    design = hinf_design(speed)
    out = {}
    for name, controller in (("static", gains), ("hinf", design)):
        margin = dynamic_complex_margin(speed, controller, model)
        rms = noise_to_heading(speed, controller, dt, 1e-3, 0.09)
        out[name] = {"mu_peak": margin.mu_peak, "margin": margin.margin,
                     "heading_rms_rad": rms["heading"], "lateral_rms_m": rms["lateral"],
                     "command_rms_rad_s": rms["command"]}
    return out


def run_estimators(args: argparse.Namespace) -> int:
    """Run ``study estimators`` (see :func:`register`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options.

    Returns
    -------
    int
        Exit status 0.
    """
    import sys

    import numpy as np

    from ..jobs.estimators import (
        CONTROLLER_KINDS,
        STUDY_CASES,
        STUDY_ESTIMATORS,
        run_estimator_cases,
        run_estimator_study,
    )
    from ..scenario import load_scenario
    from ._common import print_json

    noise = _levels(_QUICK["noise"] if args.quick else args.noise)
    duration = _QUICK["duration"] if args.quick and args.duration is None else args.duration
    particles = _QUICK["particles"] if args.quick else args.particles
    settle_after = min(args.settle_after, 0.5 * duration) if duration else args.settle_after
    options = {
        "estimators": _kinds(args.estimators, STUDY_ESTIMATORS, "--estimators"),
        "controllers": _kinds(args.controllers, CONTROLLER_KINDS, "--controllers"),
        "noise_levels": noise, "duration": duration, "settle_after": settle_after,
        "particles": particles, "seed": args.seed,
    }
    if args.scenario is not None:
        scenario = load_scenario(args.scenario, args.set or None)
        studies = [run_estimator_study(scenario, **options)]
        first = scenario
    else:
        default = _QUICK["cases"] if args.quick else _CASES
        cases = _kinds(args.cases or default, tuple(STUDY_CASES), "--cases")
        studies = run_estimator_cases(cases, overrides=args.set, **options)
        first = STUDY_CASES[cases[0]].load(args.set)
    payload = {"cases": [study.as_dict() for study in studies],
               "rows": [row for study in studies for row in study.as_dict()["rows"]]}
    if args.margins:
        from ..assembly import assemble

        parts = assemble(first)
        payload["margins"] = _margins(parts.vehicle.speed, parts.controller.gains,
                                      first.simulation.control_period)
    if args.figure:
        from ..plots.estimation import error_against_noise_figure

        # one line per estimator, with the first controller listed, of the first case
        study = studies[0]
        controller = study.rows[0].controller
        lateral, heading = {}, {}
        for kind in dict.fromkeys(r.estimator for r in study.rows):
            rows = {r.noise: r for r in study.rows
                    if r.estimator == kind and r.controller == controller}
            lateral[kind] = [rows[v].settled_rms_y for v in noise]
            heading[kind] = [rows[v].settled_rms_theta for v in noise]
        figure = error_against_noise_figure(
            np.array(noise), lateral, heading,
            title=f"{study.scenario}: settled estimate errors ({controller} controller)")
        figure.savefig(args.figure, dpi=120)
    for study in studies:
        for entry in study.warnings:
            more = f" (and {entry['count'] - 1} more like it)" if entry["count"] > 1 else ""
            print(f"{study.case}: {entry['category']}: {entry['first']}{more}",
                  file=sys.stderr)
    if args.json:
        print_json(payload)
    else:
        for index, study in enumerate(studies):
            if index:
                print()
            print(f"## {study.case} ({study.scenario}, {len(study.rows)} combinations, "
                  f"{study.rows[0].trajectories} starts, {study.duration:g} s, "
                  f"{study.seconds:.0f} s wall-clock)")
            print()
            print(study.table())
        for name, values in payload.get("margins", {}).items():
            print(f"{name}: μ margin {100 * values['margin']:.2f} % of a_m, noise-to-heading "
                  f"{np.degrees(values['heading_rms_rad']):.3g}° RMS (σ_y = 1 mm, "
                  f"σ_θ = 0.09 rad per estimate)")
    return 0
