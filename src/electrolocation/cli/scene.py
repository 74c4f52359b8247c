"""``electrolocation scene``: list, describe and draw scenes."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import parse_pose

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``scene`` command to the CLI.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The top-level parser's sub-commands.
    """
    parser = subparsers.add_parser(
        "scene",
        help="list, describe and draw scenes (obstacles for the bem model)",
        description="Scenes are TOML files (format in docs/solver.md) or shipped names.",
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION")
    actions.required = True
    show = actions.add_parser("show", help="describe a scene and draw it to a PNG file")
    show.add_argument("scene", metavar="FILE_OR_NAME", help="scene TOML file or shipped name")
    show.add_argument("--out", type=str, help="PNG file to draw the scene to (new unless "
                      "--overwrite)")
    show.add_argument("--overwrite", action="store_true", help="replace an existing --out file")
    show.add_argument("--pose", action="append", default=[], metavar="X,Y,THETA",
                      type=parse_pose, help="draw the sensor at this pose (m, m, rad); repeatable")
    show.add_argument("--sensor-radius", type=float, default=0.0375, metavar="R",
                      help="ring radius of the drawn sensor (m)")
    show.set_defaults(handler=_show)
    listing = actions.add_parser("list", help="list the shipped scenes")
    listing.set_defaults(handler=_list)
    build = actions.add_parser(
        "build", help="build (and cache) the fast image model of a scene ahead of time",
        description="Tabulate the boundary-element images of a scene for one ring sensor "
                    "(electrolocation.field.fast, docs/solver.md) and store the table in the "
                    "cache ($ELECTROLOCATION_CACHE or the user cache directory).",
    )
    build.add_argument("scene", metavar="FILE_OR_NAME", nargs="?",
                       help="scene TOML file or shipped name")
    build.add_argument("--scenario", metavar="NAME_OR_FILE",
                       help="take the scene, material roles, panel size, dimension, depth and "
                            "sensor from a scenario (what `electrolocation run` will look up)")
    build.add_argument("--dimension", default="2.5d", help="2.5d (default) or 2d")
    build.add_argument("--panel-size", type=float, default=0.01, metavar="H",
                       help="largest boundary panel (m), default 0.01")
    build.add_argument("--depth", type=float, metavar="H",
                       help="finite water depth (m) with insulating surface and floor")
    build.add_argument("--receptors", type=int, default=16, metavar="M", help="receptor count")
    build.add_argument("--sensor-radius", type=float, default=0.0375, metavar="R",
                       help="ring radius (m)")
    build.add_argument("--cache-dir", type=Path, metavar="DIR",
                       help="cache directory (default $ELECTROLOCATION_CACHE or the user cache)")
    build.add_argument("--rebuild", action="store_true", help="build even if cached")
    build.add_argument("--quiet", action="store_true", help="no progress bar")
    build.set_defaults(handler=_build)


def _show(args: argparse.Namespace) -> int:
    import numpy as np

    from ..results.folder import atomic_path, prepare_output_file
    from ..scene import load_scene

    scene = load_scene(args.scene)
    out = (prepare_output_file(args.out, overwrite=args.overwrite)
           if args.out is not None else None)
    print(scene.describe())
    if out is not None:
        from ..plots._style import save
        from ..plots.scene import scene_figure

        poses = np.array(args.pose, dtype=float) if args.pose else None
        figure = scene_figure(scene, poses=poses, sensor_radius=args.sensor_radius)
        with atomic_path(out) as temporary:
            save(figure, temporary)
        print(f"wrote {out}")
    return 0


def _list(args: argparse.Namespace) -> int:
    from ..scene import load_scene, shipped_scenes

    for name in shipped_scenes():
        scene = load_scene(name)
        xmin, ymin, xmax, ymax = scene.bounds
        print(f"{name:28s} {len(scene.obstacles):3d} obstacle(s), "
              f"{xmax - xmin:.2f} m × {ymax - ymin:.2f} m")
    return 0


def _build(args: argparse.Namespace) -> int:
    import time

    from ..errors import ParameterError
    from ..field.fast import scene_model
    from ..field.fast.cache import cache_path
    from ..scene import load_scene
    from ..sensor import RingSensor

    if (args.scene is None) == (args.scenario is None):
        raise ParameterError("scene", args.scene, "give a scene or --scenario (not both)")
    if args.scenario is not None:
        from ..scenario import load_scenario

        scenario = load_scenario(args.scenario)
        env = scenario.environment
        if env.model != "scene":
            raise ParameterError("--scenario", args.scenario, "has no scene environment")
        scene = load_scene(env.scene, roles=env.roles)
        sensor = RingSensor(receptors=scenario.sensor.receptors, radius=scenario.sensor.radius)
        options = {"dimension": env.dimension, "panel_size": env.panel_size, "depth": env.depth}
    else:
        scene = load_scene(args.scene)
        sensor = RingSensor(receptors=args.receptors, radius=args.sensor_radius)
        options = {"dimension": args.dimension, "panel_size": args.panel_size,
                   "depth": args.depth}
    start = time.perf_counter()
    model = scene_model(scene, sensor, cache_dir=args.cache_dir, rebuild=args.rebuild,
                        progress=not args.quiet, **options)
    seconds = time.perf_counter() - start
    table = model.table
    path = cache_path(model.key, args.cache_dir)
    built = "built" if model.direct_built else "loaded from the cache"
    print(f"fast model of {scene.name!r} {built} in {seconds:.1f} s: {len(table.leaf_lo)} cells, "
          f"{len(table.node_values)} nodes, {table.solves} direct poses, "
          f"{table.nbytes / 1e6:.1f} MB")
    print(f"  key {model.key}")
    print(f"  file {path}")
    return 0
