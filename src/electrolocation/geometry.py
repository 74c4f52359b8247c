"""Poses and angles in the inertial frame.

Frame convention: x forward along a tunnel, y to the left, θ counter-clockwise from +x, all in
metres and radians. Angles are wrapped to (−π, π].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import as_finite_array
from .errors import ParameterError

__all__ = ["Pose", "as_pose", "wrap_angle"]


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles to the interval (−π, π].

    Parameters
    ----------
    angle : array_like
        Angles in radians, any shape.

    Returns
    -------
    numpy.ndarray
        Wrapped angles, same shape.
    """
    wrapped = np.mod(np.asarray(angle, dtype=float) + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


@dataclass(frozen=True)
class Pose:
    """Planar pose (x, y, θ), scalar or batched.

    The three components broadcast against each other; the batch shape is their common shape.

    Parameters
    ----------
    x, y : array_like
        Position in metres.
    theta : array_like
        Heading in radians, counter-clockwise from +x (wrapped to (−π, π]).

    Examples
    --------
    >>> Pose(0.0, 0.03, 0.1).shape
    ()
    >>> Pose.from_array([[0, 0, 0], [0, 0.01, 0.2]]).shape
    (2,)
    """

    x: np.ndarray
    y: np.ndarray
    theta: np.ndarray

    def __post_init__(self) -> None:
        x = as_finite_array("x", self.x)
        y = as_finite_array("y", self.y)
        theta = as_finite_array("theta", self.theta)
        try:
            x, y, theta = np.broadcast_arrays(x, y, theta)
        except ValueError:
            raise ParameterError(
                "pose", (x.shape, y.shape, theta.shape), "x, y and theta do not broadcast"
            ) from None
        object.__setattr__(self, "x", np.array(x))
        object.__setattr__(self, "y", np.array(y))
        object.__setattr__(self, "theta", wrap_angle(theta))

    @classmethod
    def from_array(cls, array: object, *, parameter: str = "poses") -> Pose:
        """Build a pose from an array of shape ``(..., 3)`` holding ``[x, y, theta]``.

        Parameters
        ----------
        array : array_like, shape ``(..., 3)``
            Poses (m, m, rad), finite.
        parameter : str, default "poses"
            The argument's name, for error messages.

        Returns
        -------
        Pose
            Batch shape ``(...)``.
        """
        values = as_finite_array(parameter, array, last_dim=3)
        return cls(values[..., 0], values[..., 1], values[..., 2])

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape."""
        return self.x.shape

    def as_array(self) -> np.ndarray:
        """Return the poses as an array of shape ``(..., 3)``."""
        return np.stack([self.x, self.y, self.theta], axis=-1)

    def reshape(self, *shape: int) -> Pose:
        """Return the same poses with another batch shape."""
        return Pose(self.x.reshape(*shape), self.y.reshape(*shape), self.theta.reshape(*shape))

    def __getitem__(self, index: object) -> Pose:
        return Pose(self.x[index], self.y[index], self.theta[index])


def as_pose(poses: Pose | object, *, parameter: str = "poses") -> Pose:
    """Accept a :class:`Pose` or anything array-like of shape ``(..., 3)``.

    Parameters
    ----------
    poses : Pose or array_like, shape ``(..., 3)``
        Poses ``(x, y, θ)`` (m, m, rad).
    parameter : str, default "poses"
        The argument's name, for error messages.

    Returns
    -------
    Pose
        ``poses`` itself if already a :class:`Pose`, else a new one.
    """
    if isinstance(poses, Pose):
        return poses
    return Pose.from_array(poses, parameter=parameter)
