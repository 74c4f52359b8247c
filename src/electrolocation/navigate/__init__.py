"""Closed-loop navigation: the batched engine, references (steady states) and metrics."""

from .engine import ClosedLoop, Trajectories
from .metrics import trajectory_metrics
from .reference import CircleReference, LineReference, NoReference, Reference
from .steady import (
    SteadyState,
    SteadyStateBranch,
    SteadyStateReference,
    steady_state_from_model,
    steady_state_trajectory,
)

__all__ = [
    "CircleReference",
    "ClosedLoop",
    "LineReference",
    "NoReference",
    "Reference",
    "SteadyState",
    "SteadyStateBranch",
    "SteadyStateReference",
    "Trajectories",
    "steady_state_from_model",
    "steady_state_trajectory",
    "trajectory_metrics",
]
