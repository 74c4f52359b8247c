"""The field-model interface shared by analytic and numerical forward models."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from ..geometry import Pose
from ..sensor import RingSensor

__all__ = ["FieldModel", "free_space_potential"]


@runtime_checkable
class FieldModel(Protocol):
    """Anything that maps sensor poses to electric images.

    An electric image is the perturbation of the receptor potentials caused by the environment
    (total minus free-space potential), in volts, one value per receptor.
    """

    def image(self, sensor: RingSensor, poses: Pose | np.ndarray) -> np.ndarray:
        """Electric image, shape ``(..., m)`` for poses of batch shape ``(...)``, in volts.

        Parameters
        ----------
        sensor : RingSensor
            The sensor (its ``m`` receptors and electrodes).
        poses : Pose or array_like, shape ``(..., 3)``
            Sensor poses (m, m, rad).

        Returns
        -------
        ndarray, shape ``(..., m)``
            Image, V.
        """
        ...

    def clearance(self, poses: Pose | np.ndarray, radius: float) -> np.ndarray:
        """Distance in metres from a disc of ``radius`` at each pose to the nearest boundary.

        Negative where the disc overlaps a boundary. Shape ``(...)``.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Poses (m, m, rad).
        radius : float
            Disc radius, m.

        Returns
        -------
        ndarray, shape ``(...)``
            Clearance, m.
        """
        ...


def free_space_potential(
    sensor: RingSensor, poses: Pose | np.ndarray, points: np.ndarray, conductivity: float
) -> np.ndarray:
    """Potential (V) of the sensor's electrodes alone in unbounded water.

    Parameters
    ----------
    sensor : RingSensor
        The sensor (electrode positions and currents).
    poses : Pose or array_like, batch shape ``(...)``
        Sensor poses (m, m, rad).
    points : array_like, shape ``(..., P, 2)`` or ``(..., P, 3)``
        Evaluation points in metres (in-plane, or 3D with the sensor in ``z = 0``).
    conductivity : float
        Water conductivity σ in S/m.

    Returns
    -------
    numpy.ndarray, shape ``(..., P)``
        ``Σ_j I_j / (4π σ |x − c_j|)``.
    """
    electrodes = sensor.electrode_positions(poses)  # (..., J, 2)
    points = np.asarray(points, dtype=float)
    if points.shape[-1] == 3:
        electrodes = np.concatenate([electrodes, np.zeros_like(electrodes[..., :1])], axis=-1)
    diff = points[..., :, None, :] - electrodes[..., None, :, :]
    distance = np.sqrt(np.sum(diff * diff, axis=-1))
    return (1.0 / distance) @ sensor.electrode_currents / (4.0 * np.pi * conductivity)
