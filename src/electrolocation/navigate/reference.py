"""Desired steady states and the actual relative states measured against them.

A reference turns inertial poses into the relative states ``(y, θ)`` the estimator estimates:
``y`` the displacement to the left of the reference path (m), ``θ`` the heading relative to the
path's direction (rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validation import check_choice, check_positive
from ..geometry import Pose, wrap_angle

__all__ = ["CircleReference", "LineReference", "NoReference", "Reference"]


class Reference:
    """Interface: ``states(poses) -> (..., 2)``, ``operating_point``, ``turn_rate(speed)``."""

    def states(self, poses: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    @property
    def operating_point(self) -> Pose:  # pragma: no cover - interface
        raise NotImplementedError

    def turn_rate(self, speed: float) -> float:
        """Turn rate (rad/s) that keeps a vehicle at ``speed`` on the path (0 for lines)."""
        return 0.0


@dataclass(frozen=True)
class LineReference(Reference):
    """A straight path through ``(x0, y0)`` with direction ``heading`` (the tunnel centreline)."""

    y0: float = 0.0
    heading: float = 0.0
    x0: float = 0.0

    def states(self, poses: np.ndarray) -> np.ndarray:
        """Relative states ``(y, θ)`` of poses ``(..., 3)``."""
        poses = np.asarray(poses, dtype=float)
        dx = poses[..., 0] - self.x0
        dy = poses[..., 1] - self.y0
        lateral = -dx * np.sin(self.heading) + dy * np.cos(self.heading)
        return np.stack([lateral, wrap_angle(poses[..., 2] - self.heading)], axis=-1)

    @property
    def operating_point(self) -> Pose:
        return Pose(self.x0, self.y0, self.heading)


@dataclass(frozen=True)
class CircleReference(Reference):
    """A circle of ``radius`` about ``centre``, travelled ``"ccw"`` or ``"cw"``.

    Counter-clockwise the centre is on the left, so ``y > 0`` means inside the circle.
    """

    radius: float
    centre: tuple[float, float] = (0.0, 0.0)
    direction: str = "ccw"

    def __post_init__(self) -> None:
        object.__setattr__(self, "radius", check_positive("radius", self.radius))
        check_choice("direction", self.direction, ("ccw", "cw"))

    @property
    def _sign(self) -> float:
        return 1.0 if self.direction == "ccw" else -1.0

    def states(self, poses: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, dtype=float)
        dx = poses[..., 0] - self.centre[0]
        dy = poses[..., 1] - self.centre[1]
        r = np.hypot(dx, dy)
        phi = np.arctan2(dy, dx)
        lateral = self._sign * (self.radius - r)
        heading = wrap_angle(poses[..., 2] - (phi + self._sign * np.pi / 2))
        return np.stack([lateral, heading], axis=-1)

    @property
    def operating_point(self) -> Pose:
        return Pose(self.centre[0] + self.radius, self.centre[1], self._sign * np.pi / 2)

    def turn_rate(self, speed: float) -> float:
        return self._sign * speed / self.radius


@dataclass(frozen=True)
class NoReference(Reference):
    """No steady state (an obstacle field with many co-existing loci, §4.3.3): the actual
    relative states are undefined (NaN) and only the estimates are meaningful.

    ``point`` is the pose the estimator was designed at, reported as the operating point.
    """

    point: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def states(self, poses: np.ndarray) -> np.ndarray:
        poses = np.asarray(poses, dtype=float)
        return np.full((*poses.shape[:-1], 2), np.nan)

    @property
    def operating_point(self) -> Pose:
        return Pose(*self.point)
