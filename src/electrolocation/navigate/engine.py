"""The closed-loop engine: image → estimate → command → move, batched over trajectories.

All trajectories advance together, one control period per step, with NumPy over the batch (no
Python loop per trajectory). A trajectory stops when any part of the sensor disc touches a
boundary (clearance ≤ 0), or when it crosses the finish line ``x = finish_x`` if one is given (the
end of a corridor); its later samples are NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from .._validation import as_finite_array, check_positive, check_real
from ..control.feedback import StaticFeedback
from ..field.base import FieldModel
from ..sensor import RingSensor
from ..vehicle import Unicycle
from ..wfi import Estimator
from .reference import Reference

__all__ = ["ClosedLoop", "Trajectories"]


@dataclass(frozen=True)
class Trajectories:
    """Time series of a batch of closed-loop runs (``T`` samples, ``N`` trajectories).

    Attributes
    ----------
    time : ndarray, shape ``(T,)``, s
    poses : ndarray, shape ``(T, N, 3)`` (m, m, rad)
    states : ndarray, shape ``(T, N, 2)`` — actual relative states against the reference
    estimates : ndarray, shape ``(T, N, 2)`` — estimated relative states
    commands : ndarray, shape ``(T, N)`` — applied (limited) turn rate, rad/s
    clearance : ndarray, shape ``(T, N)`` — gap between the sensor disc and the boundary, m
    images : ndarray, shape ``(T, N, m)`` or None — electric images, V
    collided : ndarray of bool, shape ``(N,)``
    finished : ndarray of bool, shape ``(N,)`` — crossed the finish line (all False without one)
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

    def __post_init__(self) -> None:
        if self.finished is None:
            object.__setattr__(self, "finished", np.zeros_like(self.collided, dtype=bool))

    @property
    def count(self) -> int:
        """Number of trajectories ``N``."""
        return self.poses.shape[1]

    def select(self, index: int | slice | np.ndarray) -> Trajectories:
        """A subset of the trajectories (same time base)."""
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
        )


@dataclass(frozen=True)
class ClosedLoop:
    """One navigation loop: a world (field model) and the navigation objects.

    Parameters
    ----------
    model : FieldModel
        Supplies images and clearances.
    sensor : RingSensor
    estimator : Estimator
    controller : StaticFeedback
    vehicle : Unicycle
    reference : Reference
        The desired steady state, for the actual relative states and the metrics.
    control_period : float
        Seconds between samples (the control rate is its inverse).
    finish_x : float, optional
        A trajectory ends (``finished``) at the first sample with ``x ≥ finish_x`` (m).
    """

    model: FieldModel
    sensor: RingSensor
    estimator: Estimator
    controller: StaticFeedback
    vehicle: Unicycle
    reference: Reference
    control_period: float = 0.05
    finish_x: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "control_period", check_positive("control_period", self.control_period)
        )
        if self.finish_x is not None:
            object.__setattr__(self, "finish_x", check_real("finish_x", self.finish_x))

    def simulate(
        self,
        initial_poses: np.ndarray,
        duration: float,
        *,
        record_images: bool = True,
        progress: bool = False,
        description: str = "simulating",
    ) -> Trajectories:
        """Run all trajectories for ``duration`` seconds.

        Parameters
        ----------
        initial_poses : array_like, shape ``(N, 3)``
        duration : float
            Simulated time in s; ``round(duration / control_period)`` steps.
        record_images : bool
            Keep the images (``T × N × m`` floats); turn off for very large batches.
        progress : bool
            Show a progress bar (it appears only if the run lasts more than 2 s).
        """
        start = as_finite_array("initial_poses", initial_poses, last_dim=3).reshape(-1, 3)
        duration = check_positive("duration", duration)
        steps = max(1, round(duration / self.control_period))
        n, m = start.shape[0], self.sensor.receptors
        samples = steps + 1
        poses = np.full((samples, n, 3), np.nan)
        estimates = np.full((samples, n, 2), np.nan)
        commands = np.full((samples, n), np.nan)
        clearance = np.full((samples, n), np.nan)
        images = np.full((samples, n, m), np.nan) if record_images else None
        integral = np.zeros(n)
        current = start.copy()
        active = np.ones(n, dtype=bool)
        collided = np.zeros(n, dtype=bool)
        finished = np.zeros(n, dtype=bool)
        with tqdm(total=samples, desc=description, disable=not progress, delay=2.0,
                  unit="step", leave=False) as bar:
            for k in range(samples):
                poses[k, active] = current[active]
                gap = self.model.clearance(current[active], self.sensor.radius)
                clearance[k, active] = gap
                hit = np.flatnonzero(active)[gap <= 0.0]
                collided[hit] = True
                active[hit] = False
                if self.finish_x is not None:
                    done = np.flatnonzero(active & (current[:, 0] >= self.finish_x))
                    finished[done] = True
                    active[done] = False
                if not active.any():
                    bar.update(samples - k)
                    break
                image = self.model.image(self.sensor, current[active])
                estimate = self.estimator(image)
                command = self.vehicle.limit(
                    self.controller.command(estimate, integral[active])
                )
                integral[active] += estimate[:, 0] * self.control_period
                if images is not None:
                    images[k, active] = image
                estimates[k, active] = estimate
                commands[k, active] = command
                if k < steps:
                    current[active] = self.vehicle.step(
                        current[active], command, self.control_period
                    )
                bar.update(1)
        time = self.control_period * np.arange(samples)
        return Trajectories(
            time=time,
            poses=poses,
            states=self.reference.states(poses),
            estimates=estimates,
            commands=commands,
            clearance=clearance,
            images=images,
            collided=collided,
            finished=finished,
        )
