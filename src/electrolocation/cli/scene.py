"""``electrolocation scene``: list, describe and draw scenes."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import parse_pose

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "scene",
        help="list, describe and draw scenes (obstacles for the bem model)",
        description="Scenes are TOML files (format in docs/solver.md) or shipped names.",
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION")
    actions.required = True
    show = actions.add_parser("show", help="describe a scene and draw it to a PNG file")
    show.add_argument("scene", metavar="FILE_OR_NAME", help="scene TOML file or shipped name")
    show.add_argument("--out", type=Path, help="PNG file to draw the scene to")
    show.add_argument("--pose", action="append", default=[], metavar="X,Y,THETA",
                      type=parse_pose, help="draw the sensor at this pose (m, m, rad); repeatable")
    show.add_argument("--sensor-radius", type=float, default=0.0375, metavar="R",
                      help="ring radius of the drawn sensor (m)")
    show.set_defaults(handler=_show)
    listing = actions.add_parser("list", help="list the shipped scenes")
    listing.set_defaults(handler=_list)


def _show(args: argparse.Namespace) -> int:
    import numpy as np

    from ..scene import load_scene

    scene = load_scene(args.scene)
    print(scene.describe())
    if args.out is not None:
        from ..plots._style import save
        from ..plots.scene import scene_figure

        poses = np.array(args.pose, dtype=float) if args.pose else None
        figure = scene_figure(scene, poses=poses, sensor_radius=args.sensor_radius)
        print(f"wrote {save(figure, args.out)}")
    return 0


def _list(args: argparse.Namespace) -> int:
    from ..scene import load_scene, shipped_scenes

    for name in shipped_scenes():
        scene = load_scene(name)
        xmin, ymin, xmax, ymax = scene.bounds
        print(f"{name:28s} {len(scene.obstacles):3d} obstacle(s), "
              f"{xmax - xmin:.2f} m × {ymax - ymin:.2f} m")
    return 0
