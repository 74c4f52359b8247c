"""Closed-loop navigation: the navigator, the one loop, worlds, references and steady states.

* :class:`Navigator` — estimator + controller + command limit: the only navigation step.
* :func:`drive` — the loop, for any :class:`World` (:class:`SimulatedWorld`, the rig's world).
* :class:`Estimator`, :class:`Controller`, :class:`World` — the protocols to implement.
* :class:`ClosedLoop` — a navigator in a simulated world, for a batch of start poses.
"""

from .engine import ClosedLoop
from .loop import control_steps, drive
from .navigator import ON_INVALID, Navigator, StaticEstimator
from .protocols import Controller, Estimator, Observation, World
from .reference import CircleReference, LineReference, NoReference, Reference
from .steady import (
    SteadyState,
    SteadyStateBranch,
    SteadyStateReference,
    steady_state_from_model,
    steady_state_trajectory,
)
from .trajectories import Recording, Trajectories
from .world import SimulatedWorld

__all__ = [
    "ON_INVALID",
    "CircleReference",
    "ClosedLoop",
    "Controller",
    "Estimator",
    "LineReference",
    "Navigator",
    "NoReference",
    "Observation",
    "Recording",
    "Reference",
    "SimulatedWorld",
    "StaticEstimator",
    "SteadyState",
    "SteadyStateBranch",
    "SteadyStateReference",
    "Trajectories",
    "World",
    "control_steps",
    "drive",
    "steady_state_from_model",
    "steady_state_trajectory",
]
