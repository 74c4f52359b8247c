"""``electrolocation image``: electric images of the analytic environments and of scenes.

``--model bem --scene FILE_OR_NAME`` computes the image of any scene (a TOML file or the name of a
shipped scene) with the boundary-element solver; the output format is that of the analytic
models, the image being the amplitude (in-phase) image.
"""

from __future__ import annotations

import argparse

import numpy as np

from ._common import parse_pose, print_json, sensor_arguments, sensor_from_args

__all__ = ["register"]

_MODELS = ("wall", "tunnel", "arena", "bem")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``image`` command to the CLI.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The top-level parser's sub-commands.
    """
    parser = subparsers.add_parser(
        "image",
        help="electric image of an environment at one or more poses",
        description=(
            "Electric image (perturbation potential at each receptor, volts) of a wall on "
            "y = 0, a tunnel with walls at y = ±A, a spherical arena of radius A centred "
            "at the origin, or any scene (--model bem --scene FILE_OR_NAME)."
        ),
    )
    parser.add_argument("--model", required=True, help="environment: " + ", ".join(_MODELS))
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--half-width", type=float, metavar="A", help="tunnel half-width (m)")
    size.add_argument("--radius", type=float, metavar="A", help="arena radius (m)")
    parser.add_argument(
        "--pose",
        type=parse_pose,
        action="append",
        required=True,
        metavar="X,Y,THETA",
        help="sensor pose (m, m, rad); repeat for several poses",
    )
    parser.add_argument(
        "--boundary", default=None, help="boundary material: conductor (default) or insulator"
    )
    parser.add_argument("--rtol", type=float, default=1e-6, help="tunnel series tolerance")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    bem = parser.add_argument_group("boundary-element model (--model bem)")
    bem.add_argument("--scene", metavar="FILE_OR_NAME",
                     help="scene TOML file or shipped scene name "
                          "(see `electrolocation scene list`)")
    bem.add_argument("--dimension", default="2.5d", help="2.5d (point electrodes, default) or 2d")
    bem.add_argument("--electrodes", default="ring",
                     help="electrode model: ring (default), monopole or dipole (2d needs one of "
                          "the last two)")
    bem.add_argument("--panel-size", type=float, default=0.01, metavar="H",
                     help="largest boundary panel (m), default 0.01")
    bem.add_argument("--depth", type=float, metavar="H",
                     help="finite water depth (m) with insulating surface and floor (2.5d)")
    bem.add_argument("--scene-model", default="direct", metavar="{fast,direct}",
                     help="direct (default): one boundary-element solve per image; fast: the "
                          "tabulated model of the scene (built on first use and cached, "
                          "`electrolocation scene build`)")
    sensor_arguments(parser)
    parser.set_defaults(handler=run)


def _bem(args: argparse.Namespace):
    from .._validation import check_choice
    from ..errors import ParameterError
    from ..field.bem import BemModel
    from ..scene import load_scene

    for flag, value in (("--half-width", args.half_width), ("--radius", args.radius),
                        ("--boundary", args.boundary)):
        if value is not None:
            raise ParameterError(flag, value, "the bem model takes its geometry from --scene")
    if args.scene is None:
        raise ParameterError("--scene", None, "--model bem needs --scene FILE_OR_NAME")
    scene = load_scene(args.scene)
    kind = check_choice("--scene-model", getattr(args, "scene_model", "direct"),
                        ("fast", "direct"))
    if kind == "fast":
        from ..field.fast import scene_model

        if args.electrodes != "ring":
            raise ParameterError("--electrodes", args.electrodes,
                                 "the fast scene model tabulates the ring sensor only")
        model = scene_model(scene, sensor_from_args(args), dimension=args.dimension,
                            panel_size=args.panel_size, depth=args.depth, progress=True)
        return model, {
            "scene": scene.name, "scene_source": args.scene, "scene_model": "fast",
            "dimension": args.dimension, "electrodes": "ring", "panel_size": args.panel_size,
            "depth": args.depth, "frequency": scene.frequency,
            "material_set": scene.material_set, "cells": len(model.table.leaf_lo),
            "nodes": len(model.table.node_values), "key": model.key,
        }
    model = BemModel(scene, dimension=args.dimension, electrodes=args.electrodes,
                     panel_size=args.panel_size, depth=args.depth)
    return model, {"scene_model": "direct",
        "scene": scene.name, "scene_source": args.scene, "dimension": model.dimension,
        "electrodes": model.electrodes, "panel_size": args.panel_size,
        "depth": args.depth, "frequency": scene.frequency,
        "material_set": scene.material_set, "panels": model.panels.count,
        "wavenumbers": model.rule.size, "quadrature": model.rule.description,
    }


def _model(args: argparse.Namespace):
    from .._validation import check_choice
    from ..errors import ParameterError
    from ..field.analytic import make_model

    name = check_choice("--model", args.model, _MODELS)
    if name == "bem":
        return _bem(args)
    for flag in ("scene", "depth"):  # other commands reuse this function without these options
        if getattr(args, flag, None) is not None:
            raise ParameterError(f"--{flag}", getattr(args, flag), "only for --model bem")
    boundary = "conductor" if getattr(args, "boundary", None) is None else args.boundary
    if name == "tunnel":
        if args.radius is not None:
            raise ParameterError("--radius", args.radius, "the tunnel takes --half-width")
        half_width = 0.15 if args.half_width is None else args.half_width
        return make_model(name, half_width=half_width, boundary=boundary, rtol=args.rtol), {
            "boundary": boundary, "half_width": half_width
        }
    if name == "arena":
        if args.half_width is not None:
            raise ParameterError("--half-width", args.half_width, "the arena takes --radius")
        radius = 0.5 if args.radius is None else args.radius
        return make_model(name, radius=radius, boundary=boundary), {
            "boundary": boundary, "radius": radius}
    for flag, value in (("--half-width", args.half_width), ("--radius", args.radius)):
        if value is not None:
            raise ParameterError(flag, value, "the wall (on y = 0) takes no size")
    return make_model(name, boundary=boundary), {"boundary": boundary}


def run(args: argparse.Namespace) -> int:
    sensor = sensor_from_args(args)
    model, parameters = _model(args)
    poses = np.array(args.pose, dtype=float)
    extra = {}
    if args.model == "bem" and parameters.get("scene_model") == "fast":
        images = model.image(sensor, poses)
    elif args.model == "bem":
        from ..field.bem import in_phase

        complex_image = model.complex_image(sensor, poses)
        images = in_phase(complex_image, model.water_admittivity)
        extra = {"images_quadrature": in_phase(-1j * complex_image, model.water_admittivity)}
    else:
        images = model.image(sensor, poses)
    if args.json:
        print_json(
            {
                "model": args.model,
                "parameters": parameters,
                "sensor": {
                    "receptors": sensor.receptors,
                    "radius": sensor.radius,
                    "current": sensor.current,
                },
                "gamma": sensor.gamma,
                "poses": poses,
                "images": images,
                **extra,
                "units": {"gamma": "rad", "poses": ["m", "m", "rad"], "images": "V",
                          **({"images_quadrature": "V"} if extra else {})},
            }
        )
        return 0
    header = ["k", "gamma (deg)"] + [f"pose {i + 1} (mV)" for i in range(len(poses))]
    if args.model == "bem" and parameters["scene_model"] == "fast":
        print(f"bem image of scene {parameters['scene']!r} ({parameters['dimension']}, fast "
              f"model: {parameters['cells']} cells, {parameters['nodes']} nodes): amplitude "
              "(in-phase) image")
    elif args.model == "bem":
        print(f"bem image of scene {parameters['scene']!r} ({parameters['dimension']}, "
              f"{parameters['electrodes']} electrodes, {parameters['panels']} panels, "
              f"{parameters['wavenumbers']} wavenumbers): amplitude (in-phase) image")
    else:
        print(f"{args.model} image, {parameters['boundary']} boundary" + "".join(
            f", {key} = {value:g} m" for key, value in parameters.items() if key != "boundary"))
    for i, pose in enumerate(poses):
        print(f"  pose {i + 1}: x = {pose[0]:g} m, y = {pose[1]:g} m, theta = {pose[2]:g} rad")
    print("  ".join(f"{h:>14}" for h in header))
    for k, gamma in enumerate(sensor.gamma):
        cells = [f"{k:>14d}", f"{np.degrees(gamma):>14.2f}"]
        cells += [f"{1e3 * images[i, k]:>14.6f}" for i in range(len(poses))]
        print("  ".join(cells))
    return 0
