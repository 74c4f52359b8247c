"""Running one cell: one scenario, simulated without writing a folder, reduced to scalars.

:func:`run_cell` is the only place the sweep touches the simulation API; :func:`evaluate` wraps
it for the execution backends (single-threaded numerics, timing, errors caught and recorded).
"""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
import warnings
from dataclasses import dataclass

import numpy as np

from ..scenario import Scenario

__all__ = ["METRICS", "CellOutcome", "CellTask", "evaluate", "reduce_metrics", "run_cell",
           "warm_up"]

#: The per-cell metrics: name → (units, description). Every value is a float; NaN where a
#: metric is undefined (no reference to converge to, no finish line), +inf for a settling
#: time of a trajectory that never settles.
METRICS: dict[str, tuple[str, str]] = {
    "converged_fraction": ("1", "fraction of trajectories whose final errors are within the "
                                "tolerances, not collided"),
    "collided_fraction": ("1", "fraction of trajectories that collided"),
    "any_collided": ("1", "1 if any trajectory collided, else 0"),
    "finished_fraction": ("1", "fraction of trajectories that crossed simulation.finish_x"),
    "settling_time_median": ("s", "median settling time over trajectories (inf: never)"),
    "settling_time_max": ("s", "largest settling time over trajectories (inf: one never "
                               "settled)"),
    "final_lateral_error_max": ("m", "largest |final lateral error| over trajectories"),
    "final_heading_error_max": ("rad", "largest |final heading error| over trajectories"),
    "steady_state_offset_mean": ("m", "mean lateral offset over the last 2 s, over the "
                                      "trajectories that did not collide"),
    "min_clearance": ("m", "smallest sensor-to-obstacle clearance over all trajectories"),
    "k_y": ("rad/(m s)", "lateral gain"),
    "k_theta": ("1/s", "heading gain"),
    "pole_real_max": ("1/s", "largest real part of the nominal closed-loop poles"),
    "warnings": ("1", "number of warnings raised while the cell ran"),
}


def _finite_or_nan(values: list) -> np.ndarray:
    return np.array([np.nan if v is None else float(v) for v in values], dtype=float)


def reduce_metrics(rows: list[dict], *, reference: bool, finish_line: bool) -> dict[str, float]:
    """Reduce per-trajectory metrics (``runner.metrics_with_convergence``) to a cell's scalars.

    Parameters
    ----------
    rows : list of dict
        One row per trajectory.
    reference : bool
        Whether the scenario has a steady state to converge to (errors, settling defined).
    finish_line : bool
        Whether the scenario has a finish line.

    Returns
    -------
    dict of str to float
        The trajectory-derived entries of :data:`METRICS`.
    """
    if not rows:
        raise ValueError("a cell needs at least one trajectory")
    nan = math.nan
    collided = np.array([bool(row["collided"]) for row in rows])
    out = {
        "collided_fraction": float(collided.mean()),
        "any_collided": float(collided.any()),
        "finished_fraction": (float(np.mean([bool(row["finished"]) for row in rows]))
                              if finish_line else nan),
        "min_clearance": float(np.nanmin(_finite_or_nan([row["min_clearance"] for row in rows]))),
    }
    if reference:
        settling = np.array([math.inf if row["settling_time"] is None else row["settling_time"]
                             for row in rows], dtype=float)
        lateral = np.abs(_finite_or_nan([row["final_lateral_error"] for row in rows]))
        heading = np.abs(_finite_or_nan([row["final_heading_error"] for row in rows]))
        offsets = [row["steady_state_offset"] for row in rows
                   if row["steady_state_offset"] is not None]
        out.update({
            "converged_fraction": float(np.mean([bool(row["converged"]) for row in rows])),
            "settling_time_median": float(np.median(settling)),
            "settling_time_max": float(settling.max()),
            "final_lateral_error_max": float(lateral.max()) if np.isfinite(lateral).all()
            else nan,
            "final_heading_error_max": float(heading.max()) if np.isfinite(heading).all()
            else nan,
            "steady_state_offset_mean": float(np.mean(offsets)) if offsets else nan,
        })
    else:
        out.update(dict.fromkeys(("converged_fraction", "settling_time_median",
                                  "settling_time_max", "final_lateral_error_max",
                                  "final_heading_error_max", "steady_state_offset_mean"), nan))
    return out


def run_cell(scenario: Scenario) -> dict[str, float]:
    """Simulate ``scenario`` (no results folder, no progress bar) and reduce it to scalars.

    Parameters
    ----------
    scenario : Scenario
        A complete scenario (the cell's values and seed applied).

    Returns
    -------
    dict of str to float
        One value for each entry of :data:`METRICS`.
    """
    from ..assembly import assemble
    from ..results.metrics import metrics_with_convergence

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assembly = assemble(scenario, progress=False)
        trajectories = assembly.loop.simulate(
            np.array(scenario.simulation.initial_poses, dtype=float),
            scenario.simulation.duration, record_images=False,
        )
        rows = metrics_with_convergence(trajectories)
    out = reduce_metrics(rows, reference=scenario.reference.kind != "none",
                         finish_line=scenario.simulation.finish_x is not None)
    gains = assembly.controller.gains
    out["k_y"] = float(gains.k_y)
    out["k_theta"] = float(gains.k_theta)
    poles = np.asarray(assembly.poles)
    out["pole_real_max"] = float(np.max(poles.real)) if poles.size else math.nan
    out["warnings"] = float(len(caught))
    return {name: out[name] for name in METRICS}


def warm_up() -> None:
    """Import what :func:`run_cell` needs (a worker does this once, at start-up)."""
    from .. import assembly  # noqa: F401
    from ..results import metrics  # noqa: F401


@dataclass(frozen=True)
class CellTask:
    """What a worker needs to run one cell.

    Parameters
    ----------
    id : int
        The cell's id in its sweep.
    scenario : Scenario
        The cell's complete scenario.
    """

    id: int
    scenario: Scenario


@dataclass(frozen=True)
class CellOutcome:
    """The result of one cell.

    Parameters
    ----------
    id : int
        The cell's id.
    status : str
        ``"done"`` or ``"failed"``.
    metrics : dict of str to float
        The metrics (empty when failed).
    error : str
        The error (``"Type: message"``; empty when done).
    seconds : float
        Wall time of the cell in its worker (s).
    cpu_seconds : float
        CPU time of the cell's process while it ran (s); below ``seconds`` when the core
        is shared.
    attempts : int
        How many times the cell was started (more than one after a worker died).
    worker : str
        ``host:pid`` of the worker that ran it.
    """

    id: int
    status: str
    metrics: dict[str, float]
    error: str = ""
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    attempts: int = 1
    worker: str = ""


def evaluate(task: CellTask) -> CellOutcome:
    """Run one cell with single-threaded numerics; an exception becomes a failed outcome.

    Single-threaded BLAS keeps results independent of how many cells share a machine (and
    avoids oversubscribing its cores).

    Parameters
    ----------
    task : CellTask
        The cell to run.

    Returns
    -------
    CellOutcome
    """
    from threadpoolctl import threadpool_limits

    worker = f"{socket.gethostname()}:{os.getpid()}"
    start, cpu = time.perf_counter(), time.process_time()
    try:
        with threadpool_limits(limits=1):
            metrics = run_cell(task.scenario)
    except Exception as error:  # recorded, not raised: one bad cell must not stop a sweep
        last = traceback.extract_tb(error.__traceback__)[-1:] if error.__traceback__ else []
        where = f" [{last[0].filename.rsplit('/', 1)[-1]}:{last[0].lineno}]" if last else ""
        return CellOutcome(task.id, "failed", {}, f"{type(error).__name__}: {error}{where}",
                           time.perf_counter() - start, time.process_time() - cpu,
                           worker=worker)
    return CellOutcome(task.id, "done", metrics, "", time.perf_counter() - start,
                       time.process_time() - cpu, worker=worker)
