"""Checking a scenario's initial poses before a run: finite, in the water, clear of obstacles.

A start pose whose sensor disc already overlaps a wall or an obstacle would be reported as a
collision at ``t = 0`` (the run's own result, exit 1), while ``electrolocation image`` refuses
the same pose as bad input. :func:`check_initial_poses` makes the run refuse it too, as a
configuration error naming the entry.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import ConfigError

__all__ = ["check_initial_poses"]


def check_initial_poses(model: Any, sensor: Any, poses: Any, *,
                        source: str = "<scenario>",
                        key: str = "simulation.initial_poses") -> np.ndarray:
    """Refuse initial poses that are not finite or whose sensor disc touches a boundary.

    The criterion is the navigation's collision test: the disc of the sensor's ring radius at
    the pose must keep a positive clearance (``model.clearance(poses, sensor.radius) > 0``)
    from every wall and obstacle, so a pose accepted here does not collide at ``t = 0``.

    Parameters
    ----------
    model : FieldModel
        The environment (anything with ``clearance(poses, radius)``).
    sensor : RingSensor
        The sensor (its ``radius`` is the disc's).
    poses : array_like, shape ``(n, 3)``
        The initial poses ``[x, y, theta]`` (m, m, rad).
    source : str, default "<scenario>"
        The scenario file or name, for the message.
    key : str, default "simulation.initial_poses"
        The dotted key of the poses; the message names ``key[i]``.

    Returns
    -------
    numpy.ndarray, shape ``(n, 3)``
        The poses as floats.

    Raises
    ------
    ConfigError
        The poses are not an ``(n, 3)`` array of finite numbers, or pose ``i`` lies outside
        the environment or overlaps an obstacle (message: ``simulation.initial_poses[i]``, the
        pose and its clearance).
    """
    try:
        array = np.asarray(poses, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(source, key, "must be a list of [x, y, theta] poses (numbers)") from None
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] == 0:
        raise ConfigError(source, key, f"must be a non-empty list of [x, y, theta] poses "
                          f"(got shape {array.shape})")
    for index, pose in enumerate(array):
        if not np.all(np.isfinite(pose)):
            raise ConfigError(source, f"{key}[{index}]",
                              f"{_show(pose)}: x, y and theta must be finite")
    gaps = np.asarray(model.clearance(array, sensor.radius), dtype=float).reshape(-1)
    for index, gap in enumerate(gaps):
        if not gap > 0.0:  # NaN counts as a failure too
            raise ConfigError(
                source, f"{key}[{index}]",
                f"{_show(array[index])}: the sensor (ring radius {sensor.radius:g} m) "
                "touches or overlaps a wall or an obstacle, or lies "
                f"outside the environment (clearance {gap:.4g} m); a start must be in the "
                "water, clear of every boundary")
    return array


def _show(pose: np.ndarray) -> str:
    return "[" + ", ".join(f"{value:.6g}" for value in pose) + "]"
