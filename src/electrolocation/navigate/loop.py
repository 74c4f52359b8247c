"""The one navigation loop: sense → estimate → command → move, for any world.

:func:`drive` steps a :class:`~electrolocation.navigate.Navigator` through a
:class:`~electrolocation.navigate.World` — the simulation and the tank rig run exactly this
code. All trajectories advance together, one control period per sample, with NumPy over the
batch. A trajectory stops when any part of the sensor disc touches a boundary (clearance ≤ 0:
``collided``), or when it reaches the finish line ``x ≥ finish_x`` if one is given
(``finished``); its later samples stay NaN.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .._validation import check_int_at_least, check_positive, check_real
from .navigator import Navigator
from .protocols import World
from .trajectories import Recording

__all__ = ["control_steps", "drive"]


def control_steps(duration: float, control_period: float) -> int:
    """Control periods in ``duration`` seconds: ``round(duration / control_period)``, at least 1.

    The one rule for the simulation and the rig; a run has ``control_steps(...) + 1`` samples.

    Parameters
    ----------
    duration : float
        Navigation time, s.
    control_period : float
        Seconds per control period.

    Returns
    -------
    int
    """
    return max(1, round(check_positive("duration", duration)
                        / check_positive("control_period", control_period)))


def drive(navigator: Navigator, world: World, *, steps: int, dt: float,
          finish_x: float | None = None, recording: Recording | None = None,
          record_images: bool = True,
          on_sample: Callable[[int], None] | None = None,
          stop_when: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> Recording:
    """Run ``steps`` control periods (``steps + 1`` samples) of every trajectory of ``world``.

    At each sample ``k``: record the poses; ask the world for clearances (stop collided
    trajectories) and stop those past the finish line; sense; let the navigator estimate and
    command (recording the estimates, their uncertainty and the commands); move (except after
    the last sample); then ``world.end_step``.

    Parameters
    ----------
    navigator : Navigator
        Reset here for ``world.count`` trajectories.
    world : World
        Supplies poses, clearances and images, and carries out the commands.
    steps : int
        Control periods; the run has ``steps + 1`` samples.
    dt : float
        Control period, s.
    finish_x : float, optional
        Finish line, m.
    recording : Recording, optional
        Buffers to fill (allocated here if not given); a caller that keeps it sees what was
        recorded even when the world raises.
    record_images : bool
        Keep every image (``(steps + 1) × N × m`` floats) when the recording is allocated here.
    on_sample : callable, optional
        Called with the number of samples just completed (a progress bar's ``update``).
    stop_when : callable, optional
        ``stop_when(index, poses) -> bool array (K,)``, asked at every sample (after the
        collision and finish checks) with the active trajectories and their poses ``(K, 3)``:
        True stops a trajectory there, neither collided nor finished (an evaluation that has
        already counted it as failed, e.g. turned back). It may keep state of its own.

    Returns
    -------
    Recording
        The filled buffers.
    """
    steps = check_int_at_least("steps", steps, 1)
    dt = check_positive("dt", dt)
    if finish_x is not None:
        finish_x = check_real("finish_x", finish_x)
    n = world.count
    samples = steps + 1
    navigator.reset(n)
    if recording is None:
        receptors = getattr(navigator.estimator, "receptors", None)
        if record_images and receptors is None:
            record_images = False
        recording = Recording.allocate(samples, n, receptors or 0,
                                       record_images=record_images)
    rec = recording
    active = np.ones(n, dtype=bool)
    for k in range(samples):
        index = np.flatnonzero(active)
        poses = world.poses
        rec.poses[k, index] = poses[index]
        gap = world.clearance(index)
        rec.clearance[k, index] = gap
        hit = index[gap <= 0.0]
        rec.collided[hit] = True
        active[hit] = False
        if finish_x is not None:
            done = np.flatnonzero(active & (poses[:, 0] >= finish_x))
            rec.finished[done] = True
            active[done] = False
        if stop_when is not None and active.any():
            index = np.flatnonzero(active)
            stop = np.asarray(stop_when(index, poses[index]), dtype=bool).reshape(index.shape)
            active[index[stop]] = False
        if not active.any():
            if on_sample is not None:
                on_sample(samples - k)
            break
        index = np.flatnonzero(active)
        observation = world.sense(index)
        commands = navigator.step(observation.images, dt, index=index,
                                  valid=observation.valid)
        estimates = navigator.estimates[index]
        if rec.images is not None:
            rec.images[k, index] = observation.images
        rec.estimates[k, index] = estimates
        if rec.uncertainty is not None:
            rec.uncertainty[k, index] = navigator.uncertainty[index]
        rec.commands[k, index] = commands
        if k < steps:
            world.execute(commands, dt, index)
        world.end_step(k, estimates, commands, index)
        if on_sample is not None:
            on_sample(1)
    return rec
