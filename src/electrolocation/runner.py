"""Run a scenario and write its results folder.

A run writes, in this order (so that a crash leaves what was done readable):

1. ``scenario.toml`` — the resolved scenario (defaults filled in; re-runnable);
2. ``trajectories.nc`` — time series as NetCDF (xarray): poses, actual and estimated relative
   states, commands, clearance and images, with units as attributes;
3. ``summary.json`` — design, gains, poles, and per trajectory its initial condition and
   metrics;
4. figures (PNG): ``trajectories.png``, ``states.png``, ``command.png``, ``composite.png``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import xarray as xr

from . import __version__
from .assembly import Assembly, assemble
from .navigate.engine import Trajectories
from .navigate.metrics import trajectory_metrics
from .scenario import Scenario, dump_scenario

__all__ = [
    "RunResult",
    "build_summary",
    "metrics_with_convergence",
    "run_scenario",
    "summary_table",
    "trajectories_dataset",
]

LATERAL_TOLERANCE = 5e-3
HEADING_TOLERANCE = np.radians(2.0)


@dataclass(frozen=True)
class RunResult:
    """What a run produced."""

    assembly: Assembly
    trajectories: Trajectories
    summary: dict
    out: Path


def trajectories_dataset(trajectories: Trajectories, attrs: dict) -> xr.Dataset:
    """The time series as an :class:`xarray.Dataset` with units."""
    dims = ("time", "trajectory")
    data = {
        "x": (dims, trajectories.poses[..., 0], {"units": "m"}),
        "y": (dims, trajectories.poses[..., 1], {"units": "m"}),
        "theta": (dims, trajectories.poses[..., 2], {"units": "rad"}),
        "lateral": (dims, trajectories.states[..., 0],
                    {"units": "m", "long_name": "actual relative lateral state"}),
        "heading": (dims, trajectories.states[..., 1],
                    {"units": "rad", "long_name": "actual relative heading state"}),
        "lateral_estimate": (dims, trajectories.estimates[..., 0], {"units": "m"}),
        "heading_estimate": (dims, trajectories.estimates[..., 1], {"units": "rad"}),
        "command": (dims, trajectories.commands, {"units": "rad/s"}),
        "clearance": (dims, trajectories.clearance, {"units": "m"}),
        "collided": (("trajectory",), trajectories.collided.astype(np.int8)),
    }
    if trajectories.images is not None:
        data["image"] = ((*dims, "receptor"), trajectories.images, {"units": "V"})
    return xr.Dataset(
        data, coords={"time": ("time", trajectories.time, {"units": "s"})}, attrs=attrs
    )


def metrics_with_convergence(trajectories: Trajectories) -> list[dict]:
    """Per-trajectory metrics plus ``converged`` (final errors within the tolerances)."""
    rows = trajectory_metrics(
        trajectories, lateral_tolerance=LATERAL_TOLERANCE, heading_tolerance=HEADING_TOLERANCE
    )
    for row in rows:
        row["converged"] = bool(
            not row["collided"]
            and abs(row["final_lateral_error"]) < LATERAL_TOLERANCE
            and abs(row["final_heading_error"]) < HEADING_TOLERANCE
        )
    return rows


def build_summary(
    scenario: Scenario, assembly: Assembly, rows: list[dict], seconds: float
) -> dict:
    """The ``summary.json`` payload of a run (see the module notes)."""
    design = assembly.design
    gains = assembly.controller.gains
    return {
        "scenario": scenario.name,
        "description": scenario.description,
        "source": scenario.source,
        "seed": scenario.simulation.seed,
        "electrolocation_version": __version__,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "wall_time_s": seconds,
        "design": {
            "harmonics": list(design.basis.names),
            "C": design.C.tolist(),
            "operating_point": design.operating_point.as_array().tolist(),
            "extraction": assembly.estimator.kind,
            "rectify": design.rectify,
        },
        "controller": {
            "k_y": gains.k_y,
            "k_theta": gains.k_theta,
            "feedforward": assembly.controller.feedforward,
            "integral": assembly.controller.integral,
            "nominal_poles": [[float(p.real), float(p.imag)] for p in assembly.poles],
        },
        "tolerances": {"lateral": LATERAL_TOLERANCE, "heading": float(HEADING_TOLERANCE)},
        "all_converged": all(row["converged"] for row in rows),
        "any_collided": any(row["collided"] for row in rows),
        "trajectories": rows,
    }


def run_scenario(scenario: Scenario, out: Path, *, progress: bool = True,
                 figures: bool = True) -> RunResult:
    """Simulate ``scenario`` and write the results folder ``out``."""
    from .plots._style import save
    from .plots.navigation import (
        command_figure,
        composite_figure,
        states_figure,
        trajectory_figure,
    )

    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.toml").write_text(dump_scenario(scenario), encoding="utf-8")
    start = time.perf_counter()
    assembly = assemble(scenario)
    trajectories = assembly.loop.simulate(
        np.array(scenario.simulation.initial_poses), scenario.simulation.duration,
        progress=progress, description=scenario.name,
    )
    seconds = time.perf_counter() - start
    rows = metrics_with_convergence(trajectories)
    summary = build_summary(scenario, assembly, rows, seconds)
    attrs = {"scenario": scenario.name, "seed": scenario.simulation.seed,
             "electrolocation_version": __version__, "created": summary["created"]}
    trajectories_dataset(trajectories, attrs).to_netcdf(out / "trajectories.nc")
    (out / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    if figures:
        circle = scenario.reference.kind == "circle"
        save(trajectory_figure(trajectories, assembly.model, assembly.reference,
                               title=f"{scenario.name}: trajectories"), out / "trajectories.png")
        save(states_figure(trajectories), out / "states.png")
        save(command_figure(trajectories), out / "command.png")
        save(composite_figure(trajectories, assembly.model, assembly.reference, rates=circle,
                              title=scenario.description), out / "composite.png")
    return RunResult(assembly=assembly, trajectories=trajectories, summary=summary, out=out)


def summary_table(summary: dict) -> str:
    """A short plain-text table of the per-trajectory metrics."""
    head = (f"{'#':>2} {'x0 (cm)':>8} {'y0 (cm)':>8} {'θ0 (deg)':>9} {'collided':>8} "
            f"{'min gap (cm)':>12} {'final y (mm)':>12} {'final θ (deg)':>13} "
            f"{'settled (s)':>11}")
    lines = [head, "-" * len(head)]
    for i, row in enumerate(summary["trajectories"]):
        x0, y0, t0 = row["initial_pose"]
        settled = "-" if row["settling_time"] is None else f"{row['settling_time']:.2f}"
        lines.append(
            f"{i:>2} {100 * x0:>8.2f} {100 * y0:>8.2f} {np.degrees(t0):>9.1f} "
            f"{row['collided']!s:>8} "
            f"{100 * row['min_clearance']:>12.2f} {1e3 * row['final_lateral_error']:>12.3f} "
            f"{np.degrees(row['final_heading_error']):>13.3f} {settled:>11}"
        )
    verdict = "all converged" if summary["all_converged"] else "NOT all converged"
    lines.append(f"{verdict} (|y| < {1e3 * summary['tolerances']['lateral']:g} mm, "
                 f"|θ| < {np.degrees(summary['tolerances']['heading']):g} deg at the end)")
    return "\n".join(lines)
