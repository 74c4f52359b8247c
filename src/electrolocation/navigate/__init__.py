"""Closed-loop navigation: the batched engine, references (steady states) and metrics."""

from .engine import ClosedLoop, Trajectories
from .metrics import trajectory_metrics
from .reference import CircleReference, LineReference, Reference

__all__ = [
    "CircleReference",
    "ClosedLoop",
    "LineReference",
    "Reference",
    "Trajectories",
    "trajectory_metrics",
]
