"""The ``summary.json`` of a run — simulated or on the rig — and its plain-text table."""

from __future__ import annotations

import re
import warnings
from datetime import datetime, timezone
from typing import Any

import numpy as np

from .. import __version__
from .metrics import HEADING_TOLERANCE, LATERAL_TOLERANCE

__all__ = ["build_summary", "plain", "summary_table", "warning_summary"]


def plain(value: Any) -> Any:
    """``value`` with NumPy arrays and scalars turned into JSON types (non-finite → None).

    Parameters
    ----------
    value : object
        Nested dicts, lists, tuples, arrays and scalars.

    Returns
    -------
    object
        The same structure in plain Python types.
    """
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def warning_summary(caught: list[warnings.WarningMessage]) -> list[dict]:
    """Group warnings by category and shape: a navigation run can raise hundreds.

    Parameters
    ----------
    caught : list of warnings.WarningMessage
        As recorded by :func:`warnings.catch_warnings`.

    Returns
    -------
    list of dict
        ``category``, ``count`` and the ``first`` message of each group.
    """
    groups: dict[tuple[str, str], dict] = {}
    for item in caught:
        text = str(item.message)
        # the same warning at another pose or distance: numbers and quoted names masked
        shape = re.sub(r"'[^']*'|-?\d[\d.,e+-]*", "#", text)
        key = (item.category.__name__, " ".join(shape.split()[:12]))
        entry = groups.setdefault(key, {"category": key[0], "count": 0, "first": text})
        entry["count"] += 1
    return list(groups.values())


def _steady_state_summary(steady: Any) -> dict | None:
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
    scenario: Any, assembly: Any, rows: list[dict], seconds: float,
    caught: list[warnings.WarningMessage] | None = None,
) -> dict:
    """The ``summary.json`` payload of a run (see the module notes).

    Besides the per-trajectory metrics: ``settled_offset`` (m, the mean over trajectories of
    the lateral offset over each one's last 2 s, where defined — the off-centre settling of a
    mixed tunnel), the steady-state trajectory's branches (Algorithm 2) and the warnings
    raised during the run, grouped.

    Parameters
    ----------
    scenario : Scenario
        The resolved scenario.
    assembly : Assembly
        Its navigation objects (design, controller, reference).
    rows : list of dict
        :func:`~electrolocation.results.metrics.metrics_with_convergence` of the run.
    seconds : float
        Wall time of the run, s.
    caught : list of warnings.WarningMessage, optional
        Warnings raised during the run.

    Returns
    -------
    dict
        The JSON-ready summary.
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
        "steady_state": _steady_state_summary(assembly.steady_state),
        "warnings": warning_summary(caught or []),
        "trajectories": rows,
    }


def summary_table(summary: dict) -> str:
    """A short plain-text table of the per-trajectory metrics.

    Parameters
    ----------
    summary : dict
        A run's summary (:func:`build_summary`).

    Returns
    -------
    str
    """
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
