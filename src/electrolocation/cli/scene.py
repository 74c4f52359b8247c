"""``electrolocation scene``: list, describe, draw, build and generate scenes."""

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
    _register_generate(actions)


def _density(text: str) -> float | tuple[float, float]:
    try:
        if ":" in text:
            low, high = text.split(":")
            return float(low), float(high)
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: give a density (per m²) or a band LOW:HIGH, e.g. 1.1:2.2") from None


def _cap(text: str) -> float:
    if text.strip().lower() == "none":
        return float("inf")
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: give a gap in m, or none") from None


#: ``generate_scene`` parameters and the options that set them (for error messages).
_GENERATE_OPTIONS = {
    "kind": "KIND", "seed": "--seed", "scale": "--scale", "materials": "--materials",
    "radius_min": "--radius-min", "radius_max": "--radius-max",
    "radius_step": "--radius-step", "density": "--density",
    "count": "--count", "min_gap": "--min-gap", "max_narrowest_gap": "--max-narrowest-gap",
    "length": "--length", "barricades": "--no-barricades", "half_width": "--half-width",
    "sensor_radius": "--sensor-radius", "margin": "--margin", "attempts": "--attempts",
}


def _register_generate(actions: argparse._SubParsersAction) -> None:
    generate = actions.add_parser(
        "generate", help="write a random obstacle field or cluttered corridor (seeded)",
        description="Draw a random scene and write it as a scene TOML file. The same "
                    "arguments give the same file, byte for byte; its header lists every "
                    "parameter, the seed and the command that draws it again. Every gap is "
                    "passable: any two obstacles (and an obstacle and a barricade, wall or the "
                    "tank) have at least --min-gap of water between them, which is at least "
                    "2 x (--sensor-radius + --margin), and the course less the obstacles grown "
                    "by the sensor radius plus the margin joins the start line to the finish "
                    "line (docs/environments.md). Defaults depend on --scale.",
    )
    generate.add_argument("kind", metavar="field|corridor",
                          help="field: cylinders between two barricades (like obstacle-field); "
                               "corridor: two walls lined with blocks and wedges, free "
                               "cylinders between them")
    generate.add_argument("--seed", type=int, required=True, help="seed of the random draws")
    generate.add_argument("--out", required=True, metavar="FILE",
                          help="scene TOML file to write (new unless --overwrite)")
    generate.add_argument("--overwrite", action="store_true", help="replace an existing file")
    generate.add_argument("--scale", default="1m", metavar="1m|tank",
                          help="1m: Chapter 4's simulations (start x = 0, finish x = 4 m); "
                               "tank: the 1.2 m glass tank (start x = -0.5, finish x = 0.45 m)")
    generate.add_argument("--materials", default="conductive",
                          metavar="conductive|insulating|mixed",
                          help="material case (mixed: lower side conducting, upper insulating)")
    generate.add_argument("--radius-min", type=float, metavar="R",
                          help="smallest cylinder radius, m (1m: 0.06; tank: 0.075 field, "
                               "0.0375 corridor)")
    generate.add_argument("--radius-max", type=float, metavar="R",
                          help="largest cylinder radius, m (1m: 0.14; tank: 0.075)")
    generate.add_argument("--radius-step", type=float, metavar="S",
                          help="draw radii on the grid radius-min + k x S, m (default: every "
                               "0.1 mm); a few radii let the superposed model share tables")
    amount = generate.add_mutually_exclusive_group()
    amount.add_argument("--density", type=_density, metavar="D|LOW:HIGH",
                        help="obstacles per m² of the band (length × 2 half-width), or a band "
                             "to draw the count from (1m field: 1.1:2.2; tank field: 4.4:8.8)")
    amount.add_argument("--count", type=int, metavar="N", help="number of obstacles")
    generate.add_argument("--min-gap", type=float, metavar="G",
                          help="narrowest water gap between obstacles and to the barricades, m "
                               "(default 2 x (sensor radius + margin): 0.25 at 1m, 0.1 in the "
                               "tank)")
    generate.add_argument("--max-narrowest-gap", type=_cap, metavar="G|none",
                          help="redraw layouts whose narrowest gap is wider, m (1m: 0.4; "
                               "tank: 0.2)")
    generate.add_argument("--length", type=float, metavar="L",
                          help="length of the obstacle band, m, ending at the finish line "
                               "(1m: 3.6; tank: 0.85, at most 0.9)")
    generate.add_argument("--half-width", type=float, metavar="W",
                          help="barricades' (walls') inner faces at y = ±W, m (1m: 0.95 field, "
                               "0.45 corridor; tank: 0.47, 0.25)")
    generate.add_argument("--barricades", action=argparse.BooleanOptionalAction, default=True,
                          help="a field's two barricades at y = ±W (default: on; corridors "
                               "always have their walls)")
    generate.add_argument("--sensor-radius", type=float, metavar="R",
                          help="vehicle (ring sensor) radius, m (1m: 0.075; tank: 0.0375)")
    generate.add_argument("--margin", type=float, metavar="M",
                          help="clearance kept on each side in the narrowest gap, m "
                               "(1m: 0.05; tank: 0.0125)")
    generate.add_argument("--attempts", type=int, default=200, metavar="N",
                          help="layouts to draw before giving up (default 200)")
    generate.set_defaults(handler=_generate)


def _generate(args: argparse.Namespace) -> int:
    from ..errors import ParameterError
    from ..results.folder import atomic_write_text, prepare_output_file
    from ..scene.generate import generate_scene

    out = prepare_output_file(args.out, overwrite=args.overwrite)
    try:
        generated = generate_scene(
            args.kind, seed=args.seed, scale=args.scale, materials=args.materials,
            radius_min=args.radius_min, radius_max=args.radius_max,
            radius_step=args.radius_step, density=args.density,
            count=args.count, min_gap=args.min_gap, max_narrowest_gap=args.max_narrowest_gap,
            length=args.length, barricades=args.barricades, half_width=args.half_width,
            sensor_radius=args.sensor_radius, margin=args.margin, attempts=args.attempts,
        )
    except ParameterError as error:
        option = _GENERATE_OPTIONS.get(error.parameter)
        if option is None:
            raise
        raise ParameterError(option, error.value, error.reason) from None
    atomic_write_text(out, generated.toml())
    print(f"wrote {out}: {generated.summary()}")
    return 0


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
        options = {"dimension": env.dimension, "panel_size": env.panel_size, "depth": env.depth,
                   "bounds": env.region}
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
