"""Argument types and helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

__all__ = ["parse_pose", "print_json", "sensor_arguments", "sensor_from_args"]


def parse_pose(text: str) -> tuple[float, float, float]:
    """Parse ``X,Y,THETA`` (metres, metres, radians) for ``--pose``."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(
            f"--pose {text!r}: expected X,Y,THETA (three comma-separated numbers, m, m, rad)"
        )
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"--pose {text!r}: X,Y,THETA must be numbers (m, m, rad)"
        ) from None
    if not all(math.isfinite(value) for value in values):
        raise argparse.ArgumentTypeError(f"--pose {text!r}: values must be finite")
    return values  # type: ignore[return-value]


def sensor_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--receptors``, ``--sensor-radius`` and ``--current``."""
    group = parser.add_argument_group("sensor")
    group.add_argument("--receptors", type=int, default=16, metavar="M", help="receptor count")
    group.add_argument(
        "--sensor-radius", type=float, default=0.0375, metavar="R", help="ring radius (m)"
    )
    group.add_argument(
        "--current", type=float, default=1e-3, metavar="I", help="source current (A)"
    )


def sensor_from_args(args: argparse.Namespace):
    """Build the :class:`~electrolocation.sensor.RingSensor` the arguments describe."""
    from ..sensor import RingSensor

    return RingSensor(receptors=args.receptors, radius=args.sensor_radius, current=args.current)


def _default(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def print_json(payload: object) -> None:
    """Print ``payload`` as indented JSON (NumPy arrays become lists)."""
    print(json.dumps(payload, indent=2, default=_default))
