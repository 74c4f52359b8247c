"""Run a scenario and write its results folder (``electrolocation run``).

A run writes, in this order (so that a crash leaves what was done readable):

1. ``scenario.toml`` — the resolved scenario (defaults filled in; re-runnable), once the
   scenario has assembled and its initial poses and memory estimate have been checked;
2. ``trajectories.nc`` — time series as NetCDF (xarray): poses, actual and estimated relative
   states, commands, clearance and images, with units as attributes;
3. ``summary.json`` — design, gains, poles, and per trajectory its initial condition and
   metrics;
4. figures (PNG): ``trajectories.png``, ``states.png``, ``command.png``, ``composite.png``;
5. ``manifest.json`` — last: every file's size and SHA-256 (a folder without it is the remains
   of an interrupted run).

Every file is written atomically through :class:`~electrolocation.results.folder.ResultsFolder`
(temporary name, fsync, rename), so a crash or ``kill -9`` leaves complete files or none.

Memory
------
Before anything is simulated, the run estimates the memory of its recording
(:func:`recording_bytes`): 8 bytes × samples × trajectories × (receptors + 14). The images
(receptors × samples × trajectories floats) are not recorded when they alone would exceed
:data:`IMAGE_LIMIT` (1 GiB; ``summary.json`` says ``"images_recorded": false`` and
``trajectories.nc`` has no ``image``); a run whose recording would still exceed half the
machine's physical memory (three copies are alive while the NetCDF file is written) is refused
with a :class:`~electrolocation.errors.ConfigError` naming ``simulation.initial_poses``, before
any file is written.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from tqdm.auto import tqdm

from .. import __version__
from ..assembly import Assembly, assemble
from ..errors import ConfigError
from ..navigate._start import check_initial_poses
from ..navigate.loop import control_steps
from ..navigate.trajectories import Trajectories
from ..results.dataset import trajectories_dataset
from ..results.folder import ResultsFolder
from ..results.metrics import metrics_with_convergence
from ..results.summary import build_summary, warning_summary
from ..scenario import Scenario, dump_scenario

__all__ = ["IMAGE_LIMIT", "RUN_FILES", "Interrupts", "RunResult", "recording_bytes",
           "run_scenario", "simulate_scenario"]

#: What ``electrolocation run`` writes into its folder (what ``--overwrite`` may replace).
RUN_FILES = ("scenario.toml", "trajectories.nc", "summary.json", "trajectories.png",
             "states.png", "command.png", "composite.png", "traceback.txt")

#: Images are not recorded when they alone would take more than this many bytes.
IMAGE_LIMIT = 1 << 30

#: Floats recorded per sample and trajectory besides the image (poses, estimates and their
#: standard deviations, command, clearance, states and the dataset's derived variables).
_PER_SAMPLE = 14


class Interrupts(Protocol):
    """Where a run may be stopped by a signal (the command line's ``SignalGuard``)."""

    def deferred(self) -> contextlib.AbstractContextManager[Any]:
        """A section a signal does not interrupt (raised when it ends or at ``check``)."""

    def check(self) -> None:
        """Raise the pending interrupt, if any."""


def recording_bytes(samples: int, trajectories: int, receptors: int, *,
                    images: bool = True) -> int:
    """Bytes of a run's recording (one copy).

    Parameters
    ----------
    samples : int
        Samples per trajectory (``steps + 1``).
    trajectories : int
        Number of trajectories.
    receptors : int
        Receptors of the sensor.
    images : bool, default True
        Whether the images are recorded.

    Returns
    -------
    int
        ``8 · samples · trajectories · (receptors·images + 14)``.
    """
    per = (receptors if images else 0) + _PER_SAMPLE
    return 8 * int(samples) * int(trajectories) * per


def _memory_budget() -> int | None:
    """Half the machine's physical memory, or None where it cannot be read."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE") // 2
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return None


def _plan_memory(scenario: Scenario, receptors: int) -> bool:
    """Whether to record images; raises ConfigError when the run cannot fit in memory."""
    sim = scenario.simulation
    samples = control_steps(sim.duration, sim.control_period) + 1
    count = len(sim.initial_poses)
    images = recording_bytes(samples, count, receptors) - recording_bytes(
        samples, count, receptors, images=False) <= IMAGE_LIMIT
    needed = 3 * recording_bytes(samples, count, receptors, images=images)
    budget = _memory_budget()
    if budget is not None and needed > budget:
        raise ConfigError(
            scenario.name, "simulation.initial_poses",
            f"{count} trajectories × {samples} samples need about {needed / 2**30:.1f} GiB "
            f"(half this machine's memory is {budget / 2**30:.1f} GiB) even without "
            "recording images; run fewer trajectories at a time (a sweep splits them) or a "
            "shorter simulation.duration")
    return images


@contextlib.contextmanager
def _deferred(interrupts: Interrupts | None) -> Iterator[None]:
    if interrupts is None:
        yield
        return
    with interrupts.deferred():
        yield


@dataclass(frozen=True)
class RunResult:
    """What a run produced.

    Parameters
    ----------
    assembly : Assembly
        The scenario's navigation objects.
    trajectories : Trajectories
        The simulated time series.
    summary : dict
        The ``summary.json`` payload.
    out : Path or None
        The results folder (None when nothing was written).
    """

    assembly: Assembly
    trajectories: Trajectories
    summary: dict
    out: Path | None


def simulate_scenario(scenario: Scenario, *, progress: bool = False,
                      interrupts: Interrupts | None = None,
                      on_ready: Callable[[Assembly], None] | None = None) -> RunResult:
    """Assemble and simulate ``scenario`` without writing anything.

    The initial poses are checked against the assembled environment
    (:func:`~electrolocation.navigate._start.check_initial_poses`) and the recording's memory
    is estimated (module docstring) before the simulation starts.

    Parameters
    ----------
    scenario : Scenario
        The resolved scenario.
    progress : bool
        Show progress bars (steady-state search, simulation).
    interrupts : Interrupts, optional
        The command line's signal guard: the simulation runs in its deferred section and checks
        for a signal between samples, so a signal never lands inside a compiled kernel.
    on_ready : callable, optional
        Called with the assembly once the checks have passed, before the simulation (a
        caller writes ``scenario.toml`` here).

    Returns
    -------
    RunResult
        With ``out`` None.

    Raises
    ------
    ConfigError
        An initial pose lies outside the environment or overlaps an obstacle (naming
        ``simulation.initial_poses[i]``), or the run would not fit in memory.
    """
    start = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assembly = assemble(scenario, progress=progress)
        sim = scenario.simulation
        poses = check_initial_poses(assembly.model, assembly.sensor, sim.initial_poses,
                                    source=scenario.name)
        record_images = _plan_memory(scenario, assembly.sensor.receptors)
        if on_ready is not None:
            on_ready(assembly)
        samples = control_steps(sim.duration, sim.control_period) + 1
        with tqdm(total=samples, desc=scenario.name, disable=not progress, delay=2.0,
                  unit="step", leave=False) as bar, _deferred(interrupts):
            def tick(count: int) -> None:
                bar.update(count)
                if interrupts is not None:
                    interrupts.check()

            trajectories = assembly.loop.simulate(poses, sim.duration, progress=tick,
                                                  record_images=record_images)
    seconds = time.perf_counter() - start
    for entry in warning_summary(caught):
        message = entry["first"] + (f" (and {entry['count'] - 1} more like it)"
                                    if entry["count"] > 1 else "")
        warnings.warn(message, _category(entry["category"]), stacklevel=2)
    rows = metrics_with_convergence(trajectories)
    summary = build_summary(scenario, assembly, rows, seconds, caught)
    summary["images_recorded"] = record_images
    return RunResult(assembly=assembly, trajectories=trajectories, summary=summary, out=None)


def run_scenario(scenario: Scenario, out: Path | ResultsFolder, *, progress: bool = True,
                 figures: bool = True, overwrite: bool = False,
                 interrupts: Interrupts | None = None) -> RunResult:
    """Simulate ``scenario`` and write the results folder ``out``.

    Parameters
    ----------
    scenario : Scenario
        The resolved scenario.
    out : Path or ResultsFolder
        The results folder; a path is checked first (see
        :func:`~electrolocation.results.folder.prepare_output`).
    progress : bool
        Show progress bars.
    figures : bool
        Write the PNG figures.
    overwrite : bool, default False
        Replace an earlier run's files in a non-empty ``out`` (a path only).
    interrupts : Interrupts, optional
        The command line's signal guard (see :func:`simulate_scenario`).

    Returns
    -------
    RunResult
        With ``out`` the folder.

    Raises
    ------
    OutputError
        ``out`` cannot be used (before any work).
    ConfigError
        See :func:`simulate_scenario`; nothing is written then.
    """
    from ..plots._style import save
    from ..plots.navigation import navigation_figures

    folder = out if isinstance(out, ResultsFolder) else ResultsFolder(
        out, overwrite=overwrite, owned=RUN_FILES)
    result = simulate_scenario(
        scenario, progress=progress, interrupts=interrupts,
        on_ready=lambda _: folder.write_text("scenario.toml", dump_scenario(scenario)))
    summary, trajectories, assembly = result.summary, result.trajectories, result.assembly
    attrs = {"scenario": scenario.name, "seed": scenario.simulation.seed,
             "electrolocation_version": __version__, "created": summary["created"]}
    with folder.file("trajectories.nc") as temporary:
        trajectories_dataset(trajectories, attrs).to_netcdf(temporary)
    folder.write_text("summary.json", json.dumps(summary, indent=2))
    if figures:
        for name, figure in navigation_figures(
            trajectories, assembly.model, assembly.reference,
            title=f"{scenario.name}: trajectories", composite_title=scenario.description,
            rates=scenario.reference.kind == "circle",
            velocities=scenario.environment.model == "scene",
        ).items():
            with folder.file(name) as temporary:
                save(figure, temporary)
    folder.finish(command="run", scenario=scenario.name, seed=scenario.simulation.seed,
                  electrolocation_version=__version__)
    return RunResult(assembly=assembly, trajectories=trajectories, summary=summary,
                     out=folder.path)


def _category(name: str) -> type[Warning]:
    from .. import errors

    found = getattr(errors, name, None)
    return found if isinstance(found, type) and issubclass(found, Warning) else UserWarning
