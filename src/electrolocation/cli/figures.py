"""``electrolocation figures``: regenerate the dissertation's figures as PNG files."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

__all__ = ["register"]

_SETS = ("ch2",)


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


def run(args: argparse.Namespace) -> int:
    from .._validation import check_choice

    which = check_choice("set", args.set, _SETS)
    written = {"ch2": _ch2}[which](args.out)
    for path in written:
        print(f"wrote {path}")
    return 0
