"""``electrolocation figures``: regenerate the dissertation's figures as PNG files."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

__all__ = ["register"]

_SETS = ("ch2", "ch3", "robust")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "figures",
        help="regenerate the dissertation's figures",
        description="Write PNG counterparts of the dissertation's figures to a folder.",
    )
    parser.add_argument("set", help="which figures: " + ", ".join(_SETS))
    parser.add_argument("--out", type=Path, default=Path("figures"), help="output folder")
    parser.set_defaults(handler=run)


def _ch2(out: Path) -> list[Path]:
    from ..field.analytic import Tunnel, Wall
    from ..plots._style import save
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
    from ..plots._style import save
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
    from ..control.robust import THESIS_GAINS, THESIS_SPEED, ThesisC, analyse_robustness
    from ..plots._style import save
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


def run(args: argparse.Namespace) -> int:
    from .._validation import check_choice

    which = check_choice("set", args.set, _SETS)
    written = {"ch2": _ch2, "ch3": _ch3, "robust": _robust}[which](args.out)
    for path in written:
        print(f"wrote {path}")
    return 0
