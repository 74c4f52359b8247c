"""Time series of a batch of closed-loop runs, and the buffers a run fills as it goes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Recording", "Trajectories"]


@dataclass(frozen=True)
class Trajectories:
    """Time series of a batch of closed-loop runs (``T`` samples, ``N`` trajectories).

    Samples after a trajectory stopped (collision, finish line, fault) are NaN.

    Parameters
    ----------
    time : ndarray, shape ``(T,)``
        Sample times, s.
    poses : ndarray, shape ``(T, N, 3)``
        Poses (m, m, rad).
    states : ndarray, shape ``(T, N, 2)``
        Actual relative states against the reference (m, rad).
    estimates : ndarray, shape ``(T, N, 2)``
        Estimated relative states (m, rad).
    commands : ndarray, shape ``(T, N)``
        Applied (limited) turn rate, rad/s.
    clearance : ndarray, shape ``(T, N)``
        Gap between the sensor disc and the boundary, m.
    images : ndarray, shape ``(T, N, m)``, or None
        Electric images, V.
    collided : ndarray of bool, shape ``(N,)``
        The sensor disc touched a boundary.
    finished : ndarray of bool, shape ``(N,)``, optional
        Crossed the finish line (all False without one).
    uncertainty : ndarray, shape ``(T, N, 2)``, optional
        Standard deviations of the estimates, m and rad (the navigator's
        :attr:`~electrolocation.navigate.Navigator.uncertainty`; NaN where the estimator
        reports none). None: not recorded.
    """

    time: np.ndarray
    poses: np.ndarray
    states: np.ndarray
    estimates: np.ndarray
    commands: np.ndarray
    clearance: np.ndarray
    images: np.ndarray | None
    collided: np.ndarray
    finished: np.ndarray | None = None
    uncertainty: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.finished is None:
            object.__setattr__(self, "finished", np.zeros_like(self.collided, dtype=bool))

    @property
    def count(self) -> int:
        """Number of trajectories ``N``."""
        return self.poses.shape[1]

    def select(self, index: int | slice | np.ndarray) -> Trajectories:
        """A subset of the trajectories (same time base).

        Parameters
        ----------
        index : int, slice or ndarray
            Which trajectories.

        Returns
        -------
        Trajectories
        """
        index = np.atleast_1d(np.arange(self.count)[index])
        return Trajectories(
            time=self.time,
            poses=self.poses[:, index],
            states=self.states[:, index],
            estimates=self.estimates[:, index],
            commands=self.commands[:, index],
            clearance=self.clearance[:, index],
            images=None if self.images is None else self.images[:, index],
            collided=self.collided[index],
            finished=self.finished[index],
            uncertainty=None if self.uncertainty is None else self.uncertainty[:, index],
        )


@dataclass
class Recording:
    """Buffers filled sample by sample while :func:`~electrolocation.navigate.drive` runs.

    A run that stops with an exception (a rig fault) leaves everything recorded so far here.

    Parameters
    ----------
    poses : ndarray, shape ``(T, N, 3)``
        Poses, m and rad.
    estimates : ndarray, shape ``(T, N, 2)``
        Estimated relative states.
    commands : ndarray, shape ``(T, N)``
        Limited turn rates, rad/s.
    clearance : ndarray, shape ``(T, N)``
        Clearances, m.
    images : ndarray, shape ``(T, N, m)``, or None
        Images, V.
    collided, finished : ndarray of bool, shape ``(N,)``
        How each trajectory ended.
    uncertainty : ndarray, shape ``(T, N, 2)``, optional
        Standard deviations of the estimates, m and rad (None: not recorded).
    """

    poses: np.ndarray
    estimates: np.ndarray
    commands: np.ndarray
    clearance: np.ndarray
    images: np.ndarray | None
    collided: np.ndarray
    finished: np.ndarray
    uncertainty: np.ndarray | None = None

    @classmethod
    def allocate(cls, samples: int, count: int, receptors: int, *,
                 record_images: bool = True) -> Recording:
        """NaN-filled buffers for ``samples`` samples of ``count`` trajectories.

        Parameters
        ----------
        samples : int
            Samples per trajectory ``T``.
        count : int
            Trajectories ``N``.
        receptors : int
            Receptors ``m``.
        record_images : bool
            Keep a ``(T, N, m)`` image buffer.

        Returns
        -------
        Recording
            With an uncertainty buffer ``(T, N, 2)``.
        """
        return cls(
            poses=np.full((samples, count, 3), np.nan),
            estimates=np.full((samples, count, 2), np.nan),
            commands=np.full((samples, count), np.nan),
            clearance=np.full((samples, count), np.nan),
            images=np.full((samples, count, receptors), np.nan) if record_images else None,
            collided=np.zeros(count, dtype=bool),
            finished=np.zeros(count, dtype=bool),
            uncertainty=np.full((samples, count, 2), np.nan),
        )

    @property
    def samples_recorded(self) -> int:
        """Samples with at least one recorded pose."""
        valid = np.isfinite(self.poses[:, :, 0]).any(axis=1)
        return int(np.flatnonzero(valid)[-1] + 1) if valid.any() else 0

    def trajectories(self, time: np.ndarray, states: np.ndarray) -> Trajectories:
        """The recording as :class:`Trajectories`.

        Parameters
        ----------
        time : ndarray, shape ``(T,)``
            Sample times, s.
        states : ndarray, shape ``(T, N, 2)``
            Actual relative states (from the reference).

        Returns
        -------
        Trajectories
        """
        return Trajectories(time=time, poses=self.poses, states=states,
                            estimates=self.estimates, commands=self.commands,
                            clearance=self.clearance, images=self.images,
                            collided=self.collided.copy(), finished=self.finished.copy(),
                            uncertainty=self.uncertainty)
