"""Per-trajectory metrics of closed-loop runs."""

from __future__ import annotations

import numpy as np

from .engine import Trajectories

__all__ = ["trajectory_metrics"]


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
        None), ``min_clearance`` (m), ``final_lateral_error`` (m), ``final_heading_error``
        (rad), ``settling_time`` (s, or None if it never settles or collides) and
        ``steady_state_offset`` (m, mean lateral error over the last ``window``; None if
        collided). Errors are relative to the reference steady state.
    """
    time = trajectories.time
    tail = time >= time[-1] - window - 1e-12
    results = []
    for i in range(trajectories.count):
        states = trajectories.states[:, i]
        valid = np.isfinite(states[:, 0])
        last = int(np.flatnonzero(valid)[-1])
        collided = bool(trajectories.collided[i])
        inside = (np.abs(states[:, 0]) < lateral_tolerance) & (
            np.abs(states[:, 1]) < heading_tolerance
        )
        settling = None
        if not collided and inside[-1]:
            outside = np.flatnonzero(~inside)
            settling = float(time[outside[-1] + 1]) if outside.size else float(time[0])
        results.append(
            {
                "initial_pose": trajectories.poses[0, i].tolist(),
                "collided": collided,
                "collision_time": float(time[last]) if collided else None,
                "min_clearance": float(np.nanmin(trajectories.clearance[:, i])),
                "final_lateral_error": float(states[last, 0]),
                "final_heading_error": float(states[last, 1]),
                "settling_time": settling,
                "steady_state_offset": None if collided else float(np.mean(states[tail, 0])),
            }
        )
    return results
