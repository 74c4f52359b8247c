"""A simulated closed loop: one field model, one navigator, a batch of start poses.

:class:`ClosedLoop` is a convenience that puts a :class:`~electrolocation.navigate.Navigator`
in a :class:`~electrolocation.navigate.SimulatedWorld` and runs
:func:`~electrolocation.navigate.drive` — the same loop the rig runs.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._validation import as_finite_array, check_positive, check_real
from ..control.course import CourseGovernor
from ..control.guard import NearestImageGuard
from ..field.base import FieldModel
from ..noise import SensorNoise
from ..sensor import RingSensor
from ..vehicle import Unicycle
from ..wfi import Estimator as WfiEstimator
from .loop import control_steps, drive
from .navigator import Navigator
from .protocols import Controller, Estimator
from .reference import Reference
from .trajectories import Trajectories
from .world import SimulatedWorld

__all__ = ["ClosedLoop", "Trajectories"]


@dataclass(frozen=True)
class ClosedLoop:
    """One navigation loop: a world (field model) and the navigation objects.

    Parameters
    ----------
    model : FieldModel
        Supplies images and clearances.
    sensor : RingSensor
        The vehicle's sensor.
    estimator : Estimator or electrolocation.wfi.Estimator
        The navigator's estimator (a plain WFI estimator is wrapped).
    controller : Controller
        E.g. :class:`~electrolocation.control.StaticFeedback`.
    vehicle : Unicycle
        Speed and turn-rate limit.
    reference : Reference
        The desired steady state, for the actual relative states and the metrics.
    control_period : float
        Seconds between samples (the control rate is its inverse).
    finish_x : float, optional
        A trajectory ends (``finished``) at the first sample with ``x ≥ finish_x`` (m).
    noise : SensorNoise, optional
        Sensor noise applied to every reading (``[sensor.noise]``); seeded by its own seed, so
        a run repeats exactly.
    course : CourseGovernor, optional
        The navigator's bound on the heading off the course (``[controller] heading_limit``).
    guard : NearestImageGuard, optional
        The navigator's check of each command against the image's nearest stored distance
        field (``[controller.guard]``).
    """

    model: FieldModel
    sensor: RingSensor
    estimator: Estimator | WfiEstimator
    controller: Controller
    vehicle: Unicycle
    reference: Reference
    control_period: float = 0.05
    finish_x: float | None = None
    noise: SensorNoise | None = None
    course: CourseGovernor | None = None
    guard: NearestImageGuard | None = None

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "control_period", check_positive("control_period", self.control_period)
        )
        if self.finish_x is not None:
            object.__setattr__(self, "finish_x", check_real("finish_x", self.finish_x))

    @property
    def navigator(self) -> Navigator:
        """A navigator of this loop's estimator, controller and vehicle."""
        return Navigator(self.estimator, self.controller, self.vehicle, course=self.course,
                         guard=self.guard)

    def simulate(
        self,
        initial_poses: np.ndarray,
        duration: float,
        *,
        record_images: bool = True,
        progress: Callable[[int], None] | None = None,
    ) -> Trajectories:
        """Run all trajectories for ``duration`` seconds.

        Parameters
        ----------
        initial_poses : array_like, shape ``(N, 3)``
            Start poses (m, m, rad).
        duration : float
            Simulated time in s; ``round(duration / control_period)`` steps.
        record_images : bool
            Keep the images (``T × N × m`` floats); turn off for very large batches.
        progress : callable, optional
            Called with the number of samples completed, e.g. a tqdm bar's ``update``.

        Returns
        -------
        Trajectories
        """
        start = as_finite_array("initial_poses", initial_poses, last_dim=3).reshape(-1, 3)
        duration = check_positive("duration", duration)
        steps = control_steps(duration, self.control_period)
        source = (None if self.noise is None
                  else self.noise.source(start.shape[0], self.sensor.receptors,
                                         self.control_period))
        world = SimulatedWorld(self.model, self.sensor, self.vehicle, start, noise=source)
        recording = drive(self.navigator, world, steps=steps, dt=self.control_period,
                          finish_x=self.finish_x, record_images=record_images,
                          on_sample=progress)
        time = self.control_period * np.arange(steps + 1)
        return recording.trajectories(time, self.reference.states(recording.poses))
