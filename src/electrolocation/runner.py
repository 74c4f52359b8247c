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
import re
import time
import warnings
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
        if row["final_lateral_error"] is None:
            row["converged"] = None  # no steady state to converge to (an obstacle field)
            continue
        row["converged"] = bool(
            not row["collided"]
            and abs(row["final_lateral_error"]) < LATERAL_TOLERANCE
            and abs(row["final_heading_error"]) < HEADING_TOLERANCE
        )
    return rows


def _warning_summary(caught: list[warnings.WarningMessage]) -> list[dict]:
    """Group warnings by category and first words: a navigation run can raise hundreds."""
    groups: dict[tuple[str, str], dict] = {}
    for item in caught:
        text = str(item.message)
        # the same warning at another pose or distance: numbers and quoted names masked
        shape = re.sub(r"'[^']*'|-?\d[\d.,e+-]*", "#", text)
        key = (item.category.__name__, " ".join(shape.split()[:12]))
        entry = groups.setdefault(key, {"category": key[0], "count": 0, "first": text})
        entry["count"] += 1
    return list(groups.values())


def _steady_state_summary(assembly: Assembly) -> dict | None:
    steady = assembly.steady_state
    if steady is None:
        return None
    return {
        "stations": [float(steady.stations[0]), float(steady.stations[-1]),
                     len(steady.stations)],
        "branches": [
            {"label": b.label, "x_range": [float(steady.stations[b.valid][0]),
                                           float(steady.stations[b.valid][-1])],
             "points": int(b.valid.sum())}
            for b in steady.branches
        ],
        "missing": [{"x": float(x), "reason": reason} for x, reason in steady.missing],
        "evaluations": int(steady.evaluations),
        "report": steady.report(),
    }


def build_summary(
    scenario: Scenario, assembly: Assembly, rows: list[dict], seconds: float,
    caught: list[warnings.WarningMessage] | None = None,
) -> dict:
    """The ``summary.json`` payload of a run (see the module notes).

    Besides the per-trajectory metrics: ``settled_offset`` (m, the mean over trajectories of
    the lateral offset over each one's last 2 s, where defined — the off-centre settling of a
    mixed tunnel), the steady-state trajectory's branches (Algorithm 2) and the warnings
    raised during the run, grouped.
    """
    design = assembly.design
    gains = assembly.controller.gains
    offsets = [row["steady_state_offset"] for row in rows
               if row["steady_state_offset"] is not None]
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
        "reference": scenario.reference.kind,
        "all_converged": (all(row["converged"] for row in rows)
                          if scenario.reference.kind != "none" else None),
        "any_collided": any(row["collided"] for row in rows),
        "all_finished": (all(row["finished"] for row in rows)
                         if scenario.simulation.finish_x is not None else None),
        "settled_offset": float(np.mean(offsets)) if offsets else None,
        "settled_offset_spread": float(np.ptp(offsets)) if offsets else None,
        "steady_state": _steady_state_summary(assembly),
        "warnings": _warning_summary(caught or []),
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
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assembly = assemble(scenario, progress=progress)
        trajectories = assembly.loop.simulate(
            np.array(scenario.simulation.initial_poses), scenario.simulation.duration,
            progress=progress, description=scenario.name,
        )
    seconds = time.perf_counter() - start
    for entry in _warning_summary(caught):
        message = entry["first"] + (f" (and {entry['count'] - 1} more like it)"
                                    if entry["count"] > 1 else "")
        warnings.warn(message, _category(entry["category"]), stacklevel=2)
    rows = metrics_with_convergence(trajectories)
    summary = build_summary(scenario, assembly, rows, seconds, caught)
    attrs = {"scenario": scenario.name, "seed": scenario.simulation.seed,
             "electrolocation_version": __version__, "created": summary["created"]}
    trajectories_dataset(trajectories, attrs).to_netcdf(out / "trajectories.nc")
    (out / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    if figures:
        circle = scenario.reference.kind == "circle"
        scene = scenario.environment.model == "scene"
        save(trajectory_figure(trajectories, assembly.model, assembly.reference,
                               title=f"{scenario.name}: trajectories"), out / "trajectories.png")
        save(states_figure(trajectories), out / "states.png")
        save(command_figure(trajectories), out / "command.png")
        save(composite_figure(trajectories, assembly.model, assembly.reference, rates=circle,
                              velocities=scene, title=scenario.description),
             out / "composite.png")
    return RunResult(assembly=assembly, trajectories=trajectories, summary=summary, out=out)


def _category(name: str) -> type[Warning]:
    from . import errors

    found = getattr(errors, name, None)
    return found if isinstance(found, type) and issubclass(found, Warning) else UserWarning


def summary_table(summary: dict) -> str:
    """A short plain-text table of the per-trajectory metrics."""
    head = (f"{'#':>2} {'x0 (cm)':>8} {'y0 (cm)':>8} {'θ0 (deg)':>9} {'collided':>8} "
            f"{'min gap (cm)':>12} {'final y (mm)':>12} {'final θ (deg)':>13} "
            f"{'settled (s)':>11}")
    lines = [head, "-" * len(head)]
    for i, row in enumerate(summary["trajectories"]):
        x0, y0, t0 = row["initial_pose"]
        settled = "-" if row["settling_time"] is None else f"{row['settling_time']:.2f}"
        final_y = ("-" if row["final_lateral_error"] is None
                   else f"{1e3 * row['final_lateral_error']:.3f}")
        final_t = ("-" if row["final_heading_error"] is None
                   else f"{np.degrees(row['final_heading_error']):.3f}")
        lines.append(
            f"{i:>2} {100 * x0:>8.2f} {100 * y0:>8.2f} {np.degrees(t0):>9.1f} "
            f"{row['collided']!s:>8} "
            f"{100 * row['min_clearance']:>12.2f} {final_y:>12} {final_t:>13} {settled:>11}"
        )
    if summary.get("all_converged") is None:
        verdict = "no steady state to converge to (estimates only)"
    else:
        verdict = "all converged" if summary["all_converged"] else "NOT all converged"
        verdict += (f" (|y| < {1e3 * summary['tolerances']['lateral']:g} mm, "
                    f"|θ| < {np.degrees(summary['tolerances']['heading']):g} deg at the end)")
    lines.append(verdict)
    if summary.get("settled_offset") is not None:
        lines.append(f"settled lateral offset from the reference: "
                     f"{1e3 * summary['settled_offset']:+.2f} mm (mean over trajectories)")
    if summary.get("any_collided"):
        lines.append("COLLISION in at least one trajectory")
    return "\n".join(lines)
