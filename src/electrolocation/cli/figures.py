"""``electrolocation figures``: regenerate the dissertation's figures as PNG files."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

__all__ = ["register"]

_SETS = ("ch2", "ch3", "ch4", "ch5", "robust", "mixed")

#: What ``electrolocation figures`` writes into its folder (what ``--overwrite`` may replace).
FIGURE_FILES = ("fig*.png", "robust_*.png", "mixed_study.png", "mixed_study.md", "runs",
                "traceback.txt")

#: Chapter 4's figures: (figure numbers, scenario) — composite figures, and for corridors the
#: steady-state trajectory first (Figures 4.6, 4.8, 4.10).
CH4 = (
    ("4_3", "tunnel-conductive"), ("4_4", "tunnel-insulating"), ("4_5", "tunnel-mixed"),
    ("4_6-4_7", "corridor-conductive"), ("4_8-4_9", "corridor-insulating"),
    ("4_10-4_11", "corridor-mixed"),
    ("4_12", "field-conductive-wfi"), ("4_13", "field-insulating-wfi"),
    ("4_14", "field-mixed-wfi"),
)
#: Chapter 5's experiments as simulations: (composite, initial-conditions figure, scenario).
CH5 = (
    ("5_6", "5_7", "tank-tunnel-conductive"), ("5_8", "5_9", "tank-tunnel-insulating"),
    ("5_10", "5_11", "tank-tunnel-mixed"),
    ("5_12", "5_13", "tank-corridor-conductive"), ("5_14", "5_15", "tank-corridor-insulating"),
    ("5_16", "5_17", "tank-corridor-mixed"),
    ("5_18", "5_19", "tank-field-conductive-wfi"), ("5_20", "5_21", "tank-field-insulating-wfi"),
    ("5_22", None, "tank-field-mixed-wfi"),
)


def save(figure, path: Path) -> Path:
    """Save ``figure`` to ``path`` atomically (temporary name, fsync, rename).

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure.
    path : Path
        The PNG file.

    Returns
    -------
    Path
        ``path``.
    """
    from ..plots._style import save as draw
    from ..results.folder import atomic_path

    with atomic_path(path) as temporary:
        draw(figure, temporary)
    return path


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``figures`` command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The command line's sub-commands.
    """
    parser = subparsers.add_parser(
        "figures",
        help="regenerate the dissertation's figures",
        description="Write PNG counterparts of the dissertation's figures to a folder.",
    )
    parser.add_argument("set", help="which figures: " + ", ".join(_SETS))
    parser.add_argument("--out", type=str, default="figures",
                        help="output folder (new or empty unless --overwrite)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the figures (and runs/) of an earlier 'figures' run")
    parser.add_argument("--only", action="append", default=[], metavar="SCENARIO",
                        help="ch4/ch5: only these scenarios (repeatable)")
    parser.add_argument("--quick", action="store_true",
                        help="mixed: the quick (coarse) version of the study")
    parser.set_defaults(handler=run)


def _ch2(out: Path) -> list[Path]:
    from ..field.analytic import Tunnel, Wall
    from ..plots.ch2 import image_variation
    from ..sensor import RingSensor

    sensor = RingSensor()
    wall = image_variation(
        Wall(),
        sensor,
        lateral=[0.06, 0.08, 0.10, 0.12, 0.15],
        lateral_heading=0.0,
        angular=np.radians([-60, -30, 0, 30, 60]),
        angular_offset=0.08,
        title="Figure 2.5 — image of a conducting wall on y = 0 (16 receptors, R = 3.75 cm)",
        offset_label="y",
    )
    half_width = 0.1524  # the text's 12-inch tunnel
    tunnel = image_variation(
        Tunnel(half_width),
        sensor,
        lateral=[-0.08, -0.04, 0.0, 0.04, 0.08],
        lateral_heading=0.0,
        angular=np.radians([-45, -20, 0, 20, 45]),
        angular_offset=0.05,
        title="Figure 2.7 — image in a 12-inch (30.5 cm) wide conducting tunnel",
        offset_label="y",
    )
    return [save(wall, out / "fig2_5_wall.png"), save(tunnel, out / "fig2_7_tunnel.png")]


def _ch3(out: Path) -> list[Path]:
    from ..assembly import assemble
    from ..field.analytic import Tunnel
    from ..plots.ch3 import extraction_figure
    from ..plots.navigation import composite_figure
    from ..scenario import load_scenario
    from ..sensor import RingSensor
    from ..wfi import design

    sensor = RingSensor()
    tunnel = Tunnel(0.15)
    written = [
        save(extraction_figure(design(tunnel, sensor, (0.0, 0.0, 0.0)),
                               "Figure 3.1 — state-extraction functions, 0.30 m conducting "
                               "tunnel, 4 harmonics"), out / "fig3_1_extraction.png"),
        save(extraction_figure(design(tunnel, sensor, (0.0, 0.0, 0.0), rectify=True),
                               "Figure 3.7 — extraction functions for absolute-valued images "
                               "(mixed conductivity, §3.6.2)"), out / "fig3_7_extraction_abs.png"),
    ]
    for name, figure_name, rates in (("tunnel", "fig3_4_tunnel", False),
                                     ("arena", "fig3_5_arena", True)):
        scenario = load_scenario(name)
        assembly = assemble(scenario)
        trajectories = assembly.loop.simulate(
            scenario.simulation.initial_poses, scenario.simulation.duration
        )
        label = "Figure 3.4 — centering in a straight tunnel" if name == "tunnel" else (
            "Figure 3.5 — wall following in a circular arena")
        written.append(save(composite_figure(trajectories, assembly.model, assembly.reference,
                                             rates=rates, title=label), out / f"{figure_name}.png"))
    return written


def _robust(out: Path) -> list[Path]:
    from ..control.feedback import Gains
    from ..jobs.robust import THESIS_GAINS, THESIS_SPEED, ThesisC, analyse_robustness
    from ..plots.robust import fits_figure, mu_figure, width_figure
    from .robust import _DEFAULT_WIDTHS, _setup, parse_widths

    widths = parse_widths(_DEFAULT_WIDTHS)
    source, speed, gains, settings = _setup(
        argparse.Namespace(thesis_c=False, control_period=None, duration=None))
    report = analyse_robustness(source, widths, 0.15, speed, gains, **settings)
    thesis = analyse_robustness(ThesisC(), widths, 0.15, THESIS_SPEED, Gains(*THESIS_GAINS),
                                simulate=False)
    poles = ", ".join(f"{p.real:.3g}" for p in report.poles)
    curves = [(f"designed (poles {poles} 1/s, U = {speed:g} m/s)", report.complex_independent),
              ("Eq. 3.13, K_y = −20, K_θ = −40, U = 0.1524 m/s (SI)",
               thesis.complex_independent)]
    return [
        save(mu_figure(curves, "Figure 3.3 — μ against frequency, a_m = 0.15 m"),
             out / "fig3_3_mu.png"),
        save(fits_figure(report), out / "robust_fits.png"),
        save(width_figure(report), out / "robust_widths.png"),
    ]


def _scenario_figures(out: Path, table, only: list[str], chapter: int,
                      interrupts=None) -> list[Path]:
    """Run the chapter's scenarios (results in ``out/runs/NAME``) and name their figures."""
    import time

    from ..errors import UnknownNameError
    from ..jobs.scenario_run import run_scenario
    from ..plots.navigation import (
        composite_figure,
        initial_conditions_figure,
        steady_state_figure,
    )
    from ..scenario import load_scenario

    names = [row[-1] for row in table]
    for name in only:
        if name not in names:
            from .._validation import closest
            raise UnknownNameError(f"chapter {chapter} scenario", name, names,
                                   closest(name, names))
    written = []
    for row in table:
        name = row[-1]
        if only and name not in only:
            continue
        start = time.perf_counter()
        scenario = load_scenario(name)
        result = run_scenario(scenario, out / "runs" / name, progress=True, figures=False,
                              interrupts=interrupts)
        a, traj = result.assembly, result.trajectories
        label = f"{scenario.description} ({scenario.source})"
        steady = a.steady_state is not None
        numbers = row[0].split("-")
        if steady:
            written.append(save(steady_state_figure(
                a.model, a.reference, f"Figure {numbers[0].replace('_', '.')} counterpart — "
                f"steady-state trajectory, {scenario.name}"),
                out / f"fig{numbers[0]}_{name}_steady_state.png"))
        composite = numbers[-1]
        written.append(save(composite_figure(
            traj, a.model, a.reference, velocities=scenario.environment.model == "scene",
            title=f"Figure {composite.replace('_', '.')} counterpart — {label}"),
            out / f"fig{composite}_{name}.png"))
        if chapter == 5 and row[1] is not None:
            written.append(save(initial_conditions_figure(
                traj, a.model, a.reference,
                f"Figure {row[1].replace('_', '.')} counterpart — {scenario.name}: initial "
                "conditions varied one at a time"), out / f"fig{row[1]}_{name}_initial.png"))
        print(f"{name}: {time.perf_counter() - start:.1f} s, collided: "
              f"{int(traj.collided.sum())}/{traj.count}")
    return written


def _mixed(out: Path, quick: bool) -> list[Path]:
    from ..jobs.studies.mixed import run_mixed_study
    from ..plots.mixed import mixed_study_figure

    study = run_mixed_study(quick=quick, progress=True)
    from ..results.folder import atomic_write_text

    atomic_write_text(out / "mixed_study.md", study.table() + "\n")
    return [save(mixed_study_figure(study), out / "mixed_study.png"), out / "mixed_study.md"]


def run(args: argparse.Namespace) -> int:
    from .._validation import check_choice
    from ..errors import ParameterError

    which = check_choice("set", args.set, _SETS)
    if args.only and which not in ("ch4", "ch5"):
        raise ParameterError("--only", args.only, "only with ch4 or ch5")
    if args.quick and which != "mixed":
        raise ParameterError("--quick", True, f"only with the mixed set ({which!r} has no quick "
                             "version: its figures take seconds to minutes as they are)")
    from ..results.folder import ResultsFolder

    folder = ResultsFolder(args.out, overwrite=args.overwrite, owned=FIGURE_FILES)
    args.results = folder.path
    interrupts = getattr(args, "signals", None)
    written = {
        "ch2": _ch2, "ch3": _ch3, "robust": _robust,
        "ch4": lambda out: _scenario_figures(out, CH4, args.only, 4, interrupts),
        "ch5": lambda out: _scenario_figures(out, CH5, args.only, 5, interrupts),
        "mixed": lambda out: _mixed(out, args.quick),
    }[which](folder.path)
    for path in written:
        folder.add(Path(path).relative_to(folder.path))
        print(f"wrote {path}")
    folder.finish(command="figures", set=which)
    return 0
