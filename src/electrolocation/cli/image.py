"""``electrolocation image``: electric images of the analytic environments."""

from __future__ import annotations

import argparse

import numpy as np

from ._common import parse_pose, print_json, sensor_arguments, sensor_from_args

__all__ = ["register"]

_MODELS = ("wall", "tunnel", "arena")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "image",
        help="electric image of an environment at one or more poses",
        description=(
            "Electric image (perturbation potential at each receptor, volts) of a wall on "
            "y = 0, a tunnel with walls at y = ±A, or a spherical arena of radius A centred "
            "at the origin."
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
        "--boundary", default="conductor", help="boundary material: conductor or insulator"
    )
    parser.add_argument("--rtol", type=float, default=1e-6, help="tunnel series tolerance")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    sensor_arguments(parser)
    parser.set_defaults(handler=run)


def _model(args: argparse.Namespace):
    from .._validation import check_choice
    from ..errors import ParameterError
    from ..field.analytic import make_model

    name = check_choice("--model", args.model, _MODELS)
    if name == "tunnel":
        if args.radius is not None:
            raise ParameterError("--radius", args.radius, "the tunnel takes --half-width")
        half_width = 0.15 if args.half_width is None else args.half_width
        return make_model(name, half_width=half_width, boundary=args.boundary, rtol=args.rtol), {
            "half_width": half_width
        }
    if name == "arena":
        if args.half_width is not None:
            raise ParameterError("--half-width", args.half_width, "the arena takes --radius")
        radius = 0.5 if args.radius is None else args.radius
        return make_model(name, radius=radius, boundary=args.boundary), {"radius": radius}
    for flag, value in (("--half-width", args.half_width), ("--radius", args.radius)):
        if value is not None:
            raise ParameterError(flag, value, "the wall (on y = 0) takes no size")
    return make_model(name, boundary=args.boundary), {}


def run(args: argparse.Namespace) -> int:
    sensor = sensor_from_args(args)
    model, sizes = _model(args)
    poses = np.array(args.pose, dtype=float)
    images = model.image(sensor, poses)
    if args.json:
        print_json(
            {
                "model": args.model,
                "parameters": {"boundary": args.boundary, **sizes},
                "sensor": {
                    "receptors": sensor.receptors,
                    "radius": sensor.radius,
                    "current": sensor.current,
                },
                "gamma": sensor.gamma,
                "poses": poses,
                "images": images,
                "units": {"gamma": "rad", "poses": ["m", "m", "rad"], "images": "V"},
            }
        )
        return 0
    header = ["k", "gamma (deg)"] + [f"pose {i + 1} (mV)" for i in range(len(poses))]
    print(f"{args.model} image, {args.boundary} boundary" + "".join(
        f", {key} = {value:g} m" for key, value in sizes.items()))
    for i, pose in enumerate(poses):
        print(f"  pose {i + 1}: x = {pose[0]:g} m, y = {pose[1]:g} m, theta = {pose[2]:g} rad")
    print("  ".join(f"{h:>14}" for h in header))
    for k, gamma in enumerate(sensor.gamma):
        cells = [f"{k:>14d}", f"{np.degrees(gamma):>14.2f}"]
        cells += [f"{1e3 * images[i, k]:>14.6f}" for i in range(len(poses))]
        print("  ".join(cells))
    return 0
