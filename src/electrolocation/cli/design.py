"""``electrolocation design``: the WFI design (C, C†, extraction functions) of a model."""

from __future__ import annotations

import argparse

import numpy as np

from ._common import print_json, sensor_arguments, sensor_from_args

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``design`` command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The command line's sub-commands.
    """
    parser = subparsers.add_parser(
        "design",
        help="WFI design: C, its pseudo-inverse and the state-extraction functions",
        description="Linearise the WFI outputs of an analytic model about an operating point "
        "(Algorithm 1) and print C, C† and the state-extraction functions.",
    )
    parser.add_argument("--model", default="tunnel",
                        help="analytic model: wall, tunnel (default) or arena")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--half-width", type=float, metavar="A", help="tunnel half-width (m)")
    size.add_argument("--radius", type=float, metavar="A", help="arena radius (m)")
    parser.add_argument("--boundary", default=None,
                        help="conductor (default) or insulator")
    parser.add_argument("--harmonics", type=int, default=4, help="highest Fourier order n")
    parser.add_argument("--operating-point", default=None, metavar="X,Y,THETA",
                        help="operating pose (m, m, rad); default: tunnel centre, wall at "
                        "0.1 m, arena circle at 80%% of the radius heading counter-clockwise")
    parser.add_argument("--rectify", action="store_true",
                        help="design on absolute-valued images (§3.6.2)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    sensor_arguments(parser)
    parser.set_defaults(handler=run)


#: The models ``design`` linearises (closed-form images; a scene needs ``scenario``'s
#: ``[estimator] design`` instead).
_DESIGN_MODELS = ("wall", "tunnel", "arena")


def _operating_point(text: str) -> tuple[float, float, float]:
    """Parse ``--operating-point X,Y,THETA``; errors name the option."""
    from ..errors import ParameterError
    from ._common import parse_pose

    try:
        return parse_pose(text)
    except argparse.ArgumentTypeError as error:
        # parse_pose words its message for --pose: keep only the reason
        reason = str(error).split(": ", 1)[-1]
        raise ParameterError("--operating-point", text, reason) from None


def run(args: argparse.Namespace) -> int:
    """Run ``electrolocation design``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed command line.

    Returns
    -------
    int
        The exit status.
    """
    from .._validation import check_choice
    from ..errors import ParameterError
    from ..wfi import design
    from .image import _model

    if args.model == "bem":
        raise ParameterError("--model", "bem", "design linearises the analytic models (wall, "
                             "tunnel, arena); to design on a scene, run a scenario with an "
                             "[estimator] design environment")
    check_choice("--model", args.model, _DESIGN_MODELS)
    point = None if args.operating_point is None else _operating_point(args.operating_point)
    args.pose = None
    args.rtol = 1e-9
    model, sizes = _model(args)
    sensor = sensor_from_args(args)
    if point is None and args.model == "arena":
        point = (0.8 * sizes["radius"], 0.0, np.pi / 2)
    elif point is None and args.model == "wall":
        point = (0.0, 0.1, 0.0)
    elif point is None:
        point = (0.0, 0.0, 0.0)
    result = design(model, sensor, point, harmonics=args.harmonics, rectify=args.rectify)
    extraction = result.extraction
    payload = {
        "model": args.model,
        "parameters": sizes,
        "harmonics": list(result.basis.names),
        "C": result.C,
        "C_pinv": result.C_pinv,
        "extraction": {"y": extraction[0], "theta": extraction[1]},
        "operating_point": [point[1], point[2]],
        "operating_pose": list(point),
        "v0": result.v0,
        "gamma": result.basis.gamma,
        "units": {
            "C": ["V rad/m", "V"],
            "C_pinv": ["m/(V rad)", "1/V"],
            "extraction": {"y": "m/(V rad)", "theta": "1/V"},
            "operating_point": ["m", "rad"],
        },
    }
    if args.json:
        print_json(payload)
        return 0
    np.set_printoptions(precision=4, suppress=False)
    print(f"WFI design for {args.model} at pose {point}")
    print(f"{'harmonic':>8} {'C_y (V rad/m)':>16} {'C_theta (V)':>14}")
    for name, row in zip(result.basis.names, result.C, strict=True):
        print(f"{name:>8} {row[0]:>16.4e} {row[1]:>14.4e}")
    return 0
