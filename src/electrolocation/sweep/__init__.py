"""Parameter sweeps: one spec, many scenario runs, one xarray dataset in a Zarr store.

A spec (:mod:`.spec`) names a base scenario, grid axes, seeded random samples, replicated seeds
and fixed overrides; :func:`plan_sweep` expands it into cells; :func:`run_sweep` runs the cells
not yet stored on a backend (this process, local worker processes, or a Dask cluster) and
streams each to the folder's store (:mod:`.store`) as it finishes. See ``docs/sweeps.md``.
"""

from __future__ import annotations

from .cell import METRICS, CellOutcome, CellTask, evaluate, reduce_metrics, run_cell
from .cells import Cell, SweepPlan, plan_sweep
from .engine import (
    DaskBackend,
    ProcessBackend,
    SerialBackend,
    SweepReport,
    make_backend,
    run_sweep,
)
from .spec import SweepSpec, builtin_sweeps, load_sweep_spec, parse_sweep_spec
from .store import STATUS, SweepStore, build_dataset, check_out, open_sweep

__all__ = [
    "METRICS",
    "STATUS",
    "Cell",
    "CellOutcome",
    "CellTask",
    "DaskBackend",
    "ProcessBackend",
    "SerialBackend",
    "SweepPlan",
    "SweepReport",
    "SweepSpec",
    "SweepStore",
    "build_dataset",
    "builtin_sweeps",
    "check_out",
    "evaluate",
    "load_sweep_spec",
    "make_backend",
    "open_sweep",
    "parse_sweep_spec",
    "plan_sweep",
    "reduce_metrics",
    "run_cell",
    "run_sweep",
]
