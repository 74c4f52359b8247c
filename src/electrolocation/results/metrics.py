"""Per-trajectory metrics of closed-loop runs."""

from __future__ import annotations

import numpy as np

from ..navigate.trajectories import Trajectories

__all__ = [
    "HEADING_TOLERANCE",
    "LATERAL_TOLERANCE",
    "metrics_with_convergence",
    "trajectory_metrics",
]

#: A run has converged when its final lateral error is below this, m.
LATERAL_TOLERANCE = 5e-3
#: ... and its final heading error below this, rad (2°).
HEADING_TOLERANCE = float(np.radians(2.0))


def trajectory_metrics(
    trajectories: Trajectories,
    *,
    lateral_tolerance: float = 5e-3,
    heading_tolerance: float = np.radians(2.0),
    window: float = 2.0,
) -> list[dict]:
    """Metrics of every trajectory.

    Parameters
    ----------
    trajectories : Trajectories
        The runs.
    lateral_tolerance : float, default 5 mm
        Settling band on the lateral error, m.
    heading_tolerance : float, default 2°
        Settling band on the heading error, rad.
    window : float, default 2 s
        Final time window over which the steady-state offset is averaged.

    Returns
    -------
    list of dict
        Per trajectory: ``initial_pose`` ``[x, y, θ]``, ``collided``, ``collision_time`` (s or
        None), ``finished`` (crossed the finish line), ``end_time`` (s, the last sample),
        ``min_clearance`` (m), ``final_lateral_error`` (m), ``final_heading_error`` (rad),
        ``settling_time`` (s, or None if it never settles or collides) and
        ``steady_state_offset`` (m, mean lateral error over the last ``window`` of the
        trajectory; None if collided). Errors are relative to the reference steady state at
        the trajectory's last sample; they are None where the actual states are undefined
        (a reference of kind ``"none"``, as in an obstacle field).
    """
    time = trajectories.time
    results = []
    for i in range(trajectories.count):
        states = trajectories.states[:, i]
        last = int(np.flatnonzero(np.isfinite(trajectories.poses[:, i, 0]))[-1])
        collided = bool(trajectories.collided[i])
        row = {
            "initial_pose": trajectories.poses[0, i].tolist(),
            "collided": collided,
            "collision_time": float(time[last]) if collided else None,
            "finished": bool(trajectories.finished[i]),
            "end_time": float(time[last]),
            "min_clearance": float(np.nanmin(trajectories.clearance[:, i])),
            "final_lateral_error": None,
            "final_heading_error": None,
            "settling_time": None,
            "steady_state_offset": None,
        }
        results.append(row)
        if not np.all(np.isfinite(states[last])):
            continue  # no reference here (an obstacle field), or the pose left the reference
        upto = slice(0, last + 1)
        inside = (np.abs(states[upto, 0]) < lateral_tolerance) & (
            np.abs(states[upto, 1]) < heading_tolerance
        )
        if not collided and inside[-1]:
            outside = np.flatnonzero(~inside)
            row["settling_time"] = float(time[outside[-1] + 1]) if outside.size else float(time[0])
        tail = (time >= time[last] - window - 1e-12) & (time <= time[last])
        row["final_lateral_error"] = float(states[last, 0])
        row["final_heading_error"] = float(states[last, 1])
        if not collided:
            row["steady_state_offset"] = float(np.nanmean(states[tail, 0]))
    return results


def metrics_with_convergence(trajectories: Trajectories) -> list[dict]:
    """Per-trajectory metrics plus ``converged`` (final errors within the tolerances).

    Parameters
    ----------
    trajectories : Trajectories
        A simulated or rig run.

    Returns
    -------
    list of dict
        One row per trajectory (:func:`trajectory_metrics`), with ``converged`` added: None
        where there is no steady state to converge to.
    """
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
