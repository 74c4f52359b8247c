"""The vehicle: a unicycle at constant speed with a turn-rate limit (Eq. 3.6)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_positive
from .geometry import wrap_angle

__all__ = ["Unicycle"]


@dataclass(frozen=True)
class Unicycle:
    """``ẋ = U cos θ, ẏ = U sin θ, θ̇ = u`` with ``|u| ≤ turn_rate_limit``.

    Parameters
    ----------
    speed : float
        Forward speed ``U`` in m/s.
    turn_rate_limit : float, default π/2
        Largest turn rate in rad/s (90°/s, the gantry's limit).
    """

    speed: float = 0.15
    turn_rate_limit: float = np.pi / 2

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", check_positive("speed", self.speed))
        object.__setattr__(
            self, "turn_rate_limit", check_positive("turn_rate_limit", self.turn_rate_limit)
        )

    def limit(self, turn_rate: np.ndarray) -> np.ndarray:
        """Clip commands to ``±turn_rate_limit``.

        Parameters
        ----------
        turn_rate : array_like
            Commanded turn rates, rad/s, any shape.

        Returns
        -------
        ndarray
            The clipped turn rates, rad/s, same shape.
        """
        return np.clip(turn_rate, -self.turn_rate_limit, self.turn_rate_limit)

    def step(self, poses: np.ndarray, turn_rate: np.ndarray, duration: float) -> np.ndarray:
        """Integrate exactly over ``duration`` seconds with a constant (limited) turn rate.

        Parameters
        ----------
        poses : ndarray, shape ``(..., 3)``
            Poses (m, m, rad).
        turn_rate : ndarray, shape ``(...)``
            Commanded turn rate in rad/s (clipped to the limit).
        duration : float
            Control period in s.

        Returns
        -------
        ndarray, shape ``(..., 3)``
            Poses after the step (θ wrapped).
        """
        omega = self.limit(np.asarray(turn_rate, dtype=float))
        x, y, theta = poses[..., 0], poses[..., 1], poses[..., 2]
        turn = omega * duration
        # chord of the arc: length U·dt·sinc(turn/2), direction θ + turn/2 (exact, and regular
        # at zero turn rate)
        chord = self.speed * duration * np.sinc(turn / (2.0 * np.pi))
        direction = theta + 0.5 * turn
        return np.stack(
            [
                x + chord * np.cos(direction),
                y + chord * np.sin(direction),
                wrap_angle(theta + turn),
            ],
            axis=-1,
        )
