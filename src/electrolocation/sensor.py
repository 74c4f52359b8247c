"""The ring electro-sensor of Chapter 2 and its electrode model.

A central source electrode injects a current ``I``; the ``m`` receptors on a ring of radius ``R``
each return ``I/m`` to ground (10 kΩ resistors on the rig, §5.2). In electrostatic language
(Eq. 2.1) these are the charges ``Q`` and ``−Q/m``; in a conductor the potential of a point current
is ``I / (4π σ r)``. Receptor ``k`` (``k = 0 … m−1``) sits at ``γ_k = 2πk/m`` counter-clockwise from
the heading.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_int_at_least, check_positive
from .errors import ParameterError
from .geometry import Pose, as_pose

__all__ = ["MAX_RECEPTORS", "RingSensor"]

#: Most receptors a :class:`RingSensor` may have. The rig has 16; images, designs and the
#: boundary-element systems grow with the count (a design's ``C`` is ``m × 2``, a BEM solve
#: per receptor), and past a few hundred receptors on a ring of centimetres the electrodes
#: overlap any physical size. The bound keeps a mistyped count from running without end.
MAX_RECEPTORS = 1024


@dataclass(frozen=True)
class RingSensor:
    """A central source with ``m`` receptors on a ring (Figure 2.1).

    Parameters
    ----------
    receptors : int, default 16
        Number of receptors ``m`` (at least 3, at most :data:`MAX_RECEPTORS` = 1024).
    radius : float, default 0.0375
        Ring radius ``R`` in metres (the rig's sensor, §5.2).
    current : float, default 1e-3
        Source current ``I`` in amperes, returned in equal parts ``I/m`` through the receptors.
        The images scale linearly with it.
    """

    receptors: int = 16
    radius: float = 0.0375
    current: float = 1e-3

    def __post_init__(self) -> None:
        object.__setattr__(self, "receptors", check_int_at_least("receptors", self.receptors, 3))
        if self.receptors > MAX_RECEPTORS:
            raise ParameterError("receptors", self.receptors,
                                 f"must be at most {MAX_RECEPTORS} (MAX_RECEPTORS)")
        object.__setattr__(self, "radius", check_positive("sensor radius", self.radius))
        object.__setattr__(self, "current", check_positive("current", self.current))

    @property
    def gamma(self) -> np.ndarray:
        """Receptor angles ``γ_k = 2πk/m`` in radians, shape ``(m,)``."""
        return 2.0 * np.pi * np.arange(self.receptors) / self.receptors

    @property
    def electrode_currents(self) -> np.ndarray:
        """Currents of the electrodes ``[source, receptor 0 … m−1]`` in A, shape ``(m+1,)``."""
        currents = np.full(self.receptors + 1, -self.current / self.receptors)
        currents[0] = self.current
        return currents

    def receptor_positions(self, poses: Pose | object) -> np.ndarray:
        """Receptor positions in the inertial frame.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).

        Returns
        -------
        numpy.ndarray, shape ``(..., m, 2)``
            Receptor coordinates in metres.
        """
        pose = as_pose(poses)
        angle = pose.theta[..., None] + self.gamma
        return np.stack(
            [
                pose.x[..., None] + self.radius * np.cos(angle),
                pose.y[..., None] + self.radius * np.sin(angle),
            ],
            axis=-1,
        )

    def electrode_positions(self, poses: Pose | object) -> np.ndarray:
        """Positions of ``[source, receptors …]``, shape ``(..., m+1, 2)``, in metres.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad); the source sits at the pose's centre.

        Returns
        -------
        ndarray, shape ``(..., m+1, 2)``
            The source, then the receptors, m.
        """
        pose = as_pose(poses)
        centre = np.stack([pose.x, pose.y], axis=-1)[..., None, :]
        return np.concatenate([centre, self.receptor_positions(pose)], axis=-2)
