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
        """Relative states ``(y, θ)`` of poses.

        Parameters
        ----------
        poses : array_like, shape ``(..., 3)``
            Inertial poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., 2)``
            ``y`` to the left of the path (m) and ``θ`` relative to its direction (rad).
        """
        raise NotImplementedError

    @property
    def operating_point(self) -> Pose:  # pragma: no cover - interface
        """A pose on the path, heading along it: where the estimator is designed."""
        raise NotImplementedError

    def turn_rate(self, speed: float) -> float:
        """Turn rate (rad/s) that keeps a vehicle at ``speed`` on the path (0 for lines).

        Parameters
        ----------
        speed : float
            Forward speed, m/s.

        Returns
        -------
        float
            Turn rate, rad/s.
        """
        return 0.0


@dataclass(frozen=True)
class LineReference(Reference):
    """A straight path through ``(x0, y0)`` with direction ``heading`` (the tunnel centreline).

    Parameters
    ----------
    y0 : float, default 0
        y of a point on the path, m.
    heading : float, default 0
        Direction of the path, rad.
    x0 : float, default 0
        x of that point, m.
    """

    y0: float = 0.0
    heading: float = 0.0
    x0: float = 0.0

    def states(self, poses: np.ndarray) -> np.ndarray:
        """Relative states ``(y, θ)`` of poses ``(..., 3)``.

        Parameters
        ----------
        poses : array_like, shape ``(..., 3)``
            Inertial poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., 2)``
            Signed distance to the left of the line (m) and wrapped relative heading (rad).
        """
        poses = np.asarray(poses, dtype=float)
        dx = poses[..., 0] - self.x0
        dy = poses[..., 1] - self.y0
        lateral = -dx * np.sin(self.heading) + dy * np.cos(self.heading)
        return np.stack([lateral, wrap_angle(poses[..., 2] - self.heading)], axis=-1)

    @property
    def operating_point(self) -> Pose:
        """``(x0, y0, heading)``."""
        return Pose(self.x0, self.y0, self.heading)


@dataclass(frozen=True)
class CircleReference(Reference):
    """A circle of ``radius`` about ``centre``, travelled ``"ccw"`` or ``"cw"``.

    Counter-clockwise the centre is on the left, so ``y > 0`` means inside the circle.

    Parameters
    ----------
    radius : float
        Circle radius, m (> 0).
    centre : (float, float), default (0, 0)
        Centre, m.
    direction : {"ccw", "cw"}, default "ccw"
        Sense of travel.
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
        """Relative states ``(y, θ)`` of poses ``(..., 3)``.

        Parameters
        ----------
        poses : array_like, shape ``(..., 3)``
            Inertial poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., 2)``
            ``y`` = radius − distance from the centre (negated for ``"cw"``), m, and the
            heading relative to the circle's tangent in the direction of travel, rad.
        """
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
        """The point east of the centre, heading along the direction of travel."""
        return Pose(self.centre[0] + self.radius, self.centre[1], self._sign * np.pi / 2)

    def turn_rate(self, speed: float) -> float:
        """Turn rate ``±speed / radius`` (rad/s; positive counter-clockwise).

        Parameters
        ----------
        speed : float
            Forward speed, m/s.

        Returns
        -------
        float
            Turn rate, rad/s.
        """
        return self._sign * speed / self.radius


@dataclass(frozen=True)
class NoReference(Reference):
    """No steady state (an obstacle field with many co-existing loci, §4.3.3).

    The actual relative states are undefined (NaN) and only the estimates are meaningful.

    Parameters
    ----------
    point : (float, float, float), default (0, 0, 0)
        The pose the estimator was designed at (m, m, rad), reported as the operating point.
    """

    point: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def states(self, poses: np.ndarray) -> np.ndarray:
        """NaN relative states.

        Parameters
        ----------
        poses : array_like, shape ``(..., 3)``
            Inertial poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., 2)``
            All NaN.
        """
        poses = np.asarray(poses, dtype=float)
        return np.full((*poses.shape[:-1], 2), np.nan)

    @property
    def operating_point(self) -> Pose:
        """``point`` as a :class:`Pose`."""
        return Pose(*self.point)
