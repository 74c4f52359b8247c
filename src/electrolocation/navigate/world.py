"""The simulated world: a batched field model and a unicycle per trajectory."""

from __future__ import annotations

import numpy as np

from .._validation import as_finite_array
from ..errors import ParameterError
from ..field.base import FieldModel
from ..noise import NoiseSource
from ..sensor import RingSensor
from ..vehicle import Unicycle
from .protocols import Observation

__all__ = ["SimulatedWorld"]


class SimulatedWorld:
    """:class:`~electrolocation.navigate.World` of ``N`` vehicles in one field model.

    Images come from ``model.image`` for all stepped trajectories in one batched call, and
    every reading is valid; moves integrate the unicycle exactly over the control period.

    Parameters
    ----------
    model : FieldModel
        Supplies images and clearances.
    sensor : RingSensor
        The sensor every vehicle carries.
    vehicle : Unicycle
        Speed and turn-rate limit.
    initial_poses : array_like, shape ``(N, 3)``
        Start poses (m, m, rad).
    noise : NoiseSource, optional
        Sensor noise applied to every reading (:meth:`electrolocation.noise.SensorNoise.source`
        for the ``N`` trajectories); default: none.
    """

    def __init__(self, model: FieldModel, sensor: RingSensor, vehicle: Unicycle,
                 initial_poses: np.ndarray, *, noise: NoiseSource | None = None) -> None:
        if not isinstance(model, FieldModel):
            raise ParameterError("model", type(model).__name__,
                                 "must implement image(sensor, poses) and clearance(poses, r)")
        self.model = model
        self.sensor = sensor
        self.vehicle = vehicle
        self.noise = noise
        self.reset(initial_poses)

    def reset(self, initial_poses: np.ndarray) -> None:
        """Put the vehicles back at ``initial_poses``.

        Parameters
        ----------
        initial_poses : array_like, shape ``(N, 3)``
            Start poses (m, m, rad).
        """
        poses = as_finite_array("initial_poses", initial_poses, last_dim=3).reshape(-1, 3)
        if poses.shape[0] == 0:
            raise ParameterError("initial_poses", "[]", "must hold at least one pose")
        self._poses = poses.copy()

    @property
    def count(self) -> int:
        """Number of vehicles ``N``."""
        return self._poses.shape[0]

    @property
    def poses(self) -> np.ndarray:
        """Current poses, shape ``(N, 3)``."""
        return self._poses

    def clearance(self, index: np.ndarray) -> np.ndarray:
        """Gap between each sensor disc and the nearest boundary, m.

        Parameters
        ----------
        index : ndarray of int, shape ``(K,)``
            The vehicles asked about.

        Returns
        -------
        ndarray, shape ``(K,)``
        """
        return np.asarray(self.model.clearance(self._poses[index], self.sensor.radius))

    def sense(self, index: np.ndarray) -> Observation:
        """Images at the current poses (all valid).

        Parameters
        ----------
        index : ndarray of int, shape ``(K,)``
            The vehicles read.

        Returns
        -------
        Observation
        """
        images = self.model.image(self.sensor, self._poses[index])
        if self.noise is not None:
            images = self.noise.apply(images, index)
        return Observation(images=images, valid=np.ones(images.shape[0], dtype=bool))

    def execute(self, commands: np.ndarray, dt: float, index: np.ndarray) -> None:
        """Move the vehicles ``index`` for ``dt`` seconds at the turn rates ``commands``.

        Parameters
        ----------
        commands : ndarray, shape ``(K,)``
            Turn rates, rad/s.
        dt : float
            Control period, s.
        index : ndarray of int, shape ``(K,)``
            The vehicles moved.
        """
        self._poses[index] = self.vehicle.step(self._poses[index], commands, dt)

    def end_step(self, sample: int, estimates: np.ndarray, commands: np.ndarray,
                 index: np.ndarray) -> None:
        """Nothing to record beyond what :func:`~electrolocation.navigate.drive` keeps.

        Parameters
        ----------
        sample : int
            Sample number ``k``.
        estimates : ndarray, shape ``(K, 2)``
            The navigator's estimates.
        commands : ndarray, shape ``(K,)``
            Its commands.
        index : ndarray of int, shape ``(K,)``
            The vehicles stepped.
        """
