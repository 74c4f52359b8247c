"""The protocols the navigation loop is written against: estimators, controllers, worlds.

A :class:`~electrolocation.navigate.Navigator` owns one :class:`Estimator` and one
:class:`Controller` and drives any :class:`World` (:func:`~electrolocation.navigate.drive`):
the simulated one (a field model and a unicycle) or the tank rig
(:class:`electrolocation.hardware.rig.RigWorld`). Every method is batched over trajectories:
``count`` trajectories are reset together and each call advances the ``K`` of them named by
``index`` (an integer array into ``0 … count − 1``), so trajectories that have stopped keep
their state while the others go on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Controller", "Estimator", "Observation", "World"]


@runtime_checkable
class Estimator(Protocol):
    """Electric images → relative states ``(ŷ, θ̂)``, with any state of its own.

    Optionally, an estimator reports its uncertainty as an attribute or property
    ``uncertainty``: an array ``(N, 2)`` of the standard deviations ``σ_y`` (m) and ``σ_θ``
    (rad) of every trajectory's latest estimate (NaN where it has none). It is not part of the
    protocol's required members; :attr:`~electrolocation.navigate.Navigator.uncertainty` reads
    it where present (the filters of :mod:`electrolocation.estimation`) and gives NaN otherwise,
    and a run writes it as ``sigma_y``, ``sigma_theta``.
    """

    def reset(self, count: int) -> None:
        """Forget all state and prepare for ``count`` trajectories.

        Parameters
        ----------
        count : int
            Number of trajectories stepped together.
        """
        ...

    def estimate(self, images: np.ndarray, *, dt: float, index: np.ndarray,
                 previous_commands: np.ndarray) -> np.ndarray:
        """Estimate the relative states of the trajectories ``index``.

        Parameters
        ----------
        images : ndarray, shape ``(K, m)``
            Electric images, V.
        dt : float
            Control period, s.
        index : ndarray of int, shape ``(K,)``
            Which trajectories the rows belong to.
        previous_commands : ndarray, shape ``(K,)``
            Limited turn rate applied over the last period, rad/s (0 at the first step).

        Returns
        -------
        ndarray, shape ``(K, 2)``
            ``[ŷ (m), θ̂ (rad)]``.
        """
        ...


@runtime_checkable
class Controller(Protocol):
    """Relative-state estimates → turn-rate commands, with any state of its own."""

    def reset(self, count: int) -> None:
        """Forget all state (integrators, filters) and prepare for ``count`` trajectories.

        Parameters
        ----------
        count : int
            Number of trajectories stepped together.
        """
        ...

    def command(self, estimates: np.ndarray, *, dt: float, index: np.ndarray) -> np.ndarray:
        """Turn-rate commands for the trajectories ``index``, before the vehicle's limit.

        Parameters
        ----------
        estimates : ndarray, shape ``(K, 2)``
            ``[ŷ (m), θ̂ (rad)]``.
        dt : float
            Control period, s (the time the command will be held).
        index : ndarray of int, shape ``(K,)``
            Which trajectories the rows belong to.

        Returns
        -------
        ndarray, shape ``(K,)``
            Turn rates, rad/s.
        """
        ...


@dataclass(frozen=True)
class Observation:
    """What a world's sensors returned for ``K`` trajectories.

    Parameters
    ----------
    images : ndarray, shape ``(K, m)``
        Electric images, V.
    valid : ndarray of bool, shape ``(K,)``
        False where the reading was flagged (clipped, noisy, off-frequency): a flagged image
        never drives the controller (see :class:`~electrolocation.navigate.Navigator`).
    """

    images: np.ndarray
    valid: np.ndarray


@runtime_checkable
class World(Protocol):
    """Where a navigator's commands are carried out: a simulation or the tank rig."""

    @property
    def count(self) -> int:
        """Number of trajectories ``N``."""
        ...

    @property
    def poses(self) -> np.ndarray:
        """Current poses, shape ``(N, 3)`` (m, m, rad); rows of stopped trajectories are stale."""
        ...

    def clearance(self, index: np.ndarray) -> np.ndarray:
        """Gap (m) between the sensor disc and the nearest boundary, shape ``(K,)``.

        Parameters
        ----------
        index : ndarray of int, shape ``(K,)``
            The trajectories asked about.

        Returns
        -------
        ndarray, shape ``(K,)``
            Negative or zero where the disc touches a boundary (a collision).
        """
        ...

    def sense(self, index: np.ndarray) -> Observation:
        """Read the sensor of the trajectories ``index``.

        Parameters
        ----------
        index : ndarray of int, shape ``(K,)``
            The trajectories read.

        Returns
        -------
        Observation
        """
        ...

    def execute(self, commands: np.ndarray, dt: float, index: np.ndarray) -> None:
        """Hold the turn rates ``commands`` for ``dt`` seconds (move the vehicles).

        Parameters
        ----------
        commands : ndarray, shape ``(K,)``
            Limited turn rates, rad/s.
        dt : float
            Control period, s.
        index : ndarray of int, shape ``(K,)``
            The trajectories moved.
        """
        ...

    def end_step(self, sample: int, estimates: np.ndarray, commands: np.ndarray,
                 index: np.ndarray) -> None:
        """Called once per sample after the move (or instead of it, at the last sample).

        Parameters
        ----------
        sample : int
            Sample number ``k``.
        estimates : ndarray, shape ``(K, 2)``
            The navigator's estimates at this sample.
        commands : ndarray, shape ``(K,)``
            The commands it gave.
        index : ndarray of int, shape ``(K,)``
            The trajectories stepped.
        """
        ...
