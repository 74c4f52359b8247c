"""Run the rig for every trial and write the results folder (``electrolocation rig run``).

The folder's contents and the order they are written in are described in
:mod:`electrolocation.jobs.rig`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from ... import __version__
from ...errors import ConfigError
from ...hardware.clock import RealClock, SimulatedClock
from ...hardware.config import RigConfig, dump_rig_config
from ...hardware.faults import Fault
from ...hardware.rig import RigFault, RigResult, run_rig
from ...hardware.runlog import RunLog
from ...navigate._start import check_initial_poses
from ...results import build_summary, metrics_with_convergence, plain, trajectories_dataset
from ...results.folder import ResultsFolder
from ...scenario import dump_scenario
from .calibrate import _calibration_for
from .rigsetup import STREAMS, RigSetup, set_up, warn_ignored_sensor_noise

__all__ = ["RIG_FILES", "SessionResult", "check_trials", "run_session", "timing_table"]


def _last_pose(result: RigResult) -> list | None:
    poses = result.trajectories.poses.reshape(-1, 3)
    valid = poses[np.isfinite(poses[:, 0])]
    return valid[-1].tolist() if valid.size else None


@dataclass
class SessionResult:
    """What :func:`run_session` produced.

    Parameters
    ----------
    setup : RigSetup
        The rig that ran (its devices closed).
    result : RigResult
        Trajectories and timings of every trial run.
    summary : dict
        The run's summary, as written to the results folder.
    out : Path
        The results folder.
    """

    setup: RigSetup
    result: RigResult
    summary: dict
    out: Path


def timing_table(timing: dict) -> str:
    """The per-phase timing table (median seconds per phase, share of the loop).

    Parameters
    ----------
    timing : dict
        Median seconds per phase and ``"iteration"``, with ``"process_share"`` (as from
        :meth:`RigResult.median_timing`) and optionally ``"clock"`` (its kind, for the
        footnote).

    Returns
    -------
    str
        The table, one line per phase, in milliseconds and percent of the iteration.
    """
    names = {"stop": "stop motors", "acquire": "acquire", "process": "process",
             "start": "start motors", "move": "move", "iteration": "whole iteration"}
    loop = timing.get("iteration") or float("nan")
    lines = [f"{'phase':<16} {'median (ms)':>11} {'share':>7}", "-" * 36]
    for key, label in names.items():
        value = timing.get(key)
        if value is None:
            continue
        lines.append(f"{label:<16} {1e3 * value:>11.3f} {100 * value / loop:>6.1f}%")
    lines.append(f"processing's share of the loop: {100 * timing['process_share']:.2f} % "
                 f"({timing.get('clock', '?')} clock; process is measured CPU time)")
    return "\n".join(lines)


#: What ``electrolocation rig run`` writes into its folder (what ``--overwrite`` may replace).
RIG_FILES = ("rig.toml", "scenario.toml", "calibration.json", "log.jsonl", "state.json",
             "trajectories.nc", "summary.json", "trajectories.png", "states.png",
             "command.png", "composite.png", "timing.png", "reading.png", "traceback.txt")


def check_trials(config: RigConfig, trials: Sequence[int] | None) -> list[int] | None:
    """The trials to run, checked against the scenario's initial poses (before any work).

    Parameters
    ----------
    config : RigConfig
        The rig configuration (its scenario and ``[control] trials``).
    trials : sequence of int, optional
        ``--trial`` values (default: ``[control] trials``, else every initial pose).

    Returns
    -------
    list of int or None
        The chosen indices, or None for every initial pose.

    Raises
    ------
    ConfigError
        An index is not one of the scenario's initial poses.
    """
    from .rigsetup import resolve_scenario

    chosen = trials if trials is not None else config.control.trials
    if chosen is None:
        return None
    count = len(resolve_scenario(config).simulation.initial_poses)
    bad = [i for i in chosen if not 0 <= i < count]
    if bad:
        raise ConfigError("--trial", str(bad), f"the scenario has {count} initial poses "
                          f"(0 … {count - 1})")
    return list(chosen)


def _state(folder: ResultsFolder, payload: dict) -> None:
    folder.write_text("state.json", json.dumps(plain(payload), indent=2))


def run_session(config: RigConfig, out: Path | ResultsFolder, *, real_time: bool = False,
                calibration: Path | None = None, trials: Sequence[int] | None = None,
                faults: Sequence[Fault] = (), figures: bool = True,
                setup: RigSetup | None = None, overwrite: bool = False,
                interrupts: Any = None) -> SessionResult:
    """Run the rig (every trial) and write the results folder ``out``.

    Parameters
    ----------
    config : RigConfig
        The rig configuration.
    out : Path or ResultsFolder
        The results folder; a path is checked first (new or empty unless ``overwrite``; see
        :func:`~electrolocation.results.folder.prepare_output`). The run log is created fresh:
        a run never appends to another run's log.
    real_time : bool
        Pace simulated devices on the real clock.
    calibration : Path, optional
        Nominal calibration file (default: ``[calibration] file``, else recorded in the
        simulated world's free water; a real DAQ needs one).
    trials : sequence of int, optional
        Indices of the scenario's initial poses to run (default: all, or ``[control] trials``).
    faults : sequence of Fault
        Injected into simulated devices.
    figures : bool
        Write the PNG figures.
    setup : RigSetup, optional
        Already built devices (tests inspect them afterwards); closed at the end either way.
    overwrite : bool, default False
        Replace an earlier rig run's files in a non-empty ``out`` (a path only).
    interrupts : SignalGuard, optional
        The command line's signal guard: each log record is written whole (its ``deferred``
        section); signals are raised at once everywhere else, so a feed hold is never delayed.

    Returns
    -------
    SessionResult
        The set-up, the rig's result, the summary and the folder.

    Raises
    ------
    OutputError
        ``out`` cannot be used (before any device is touched).
    RigFault
        After a fault or a signal; ``state.json`` and the log record it, the hardware was made
        safe. The folder's ``manifest.json`` is written then too (``meta.status``).
    """
    chosen = check_trials(config, trials)
    folder = out if isinstance(out, ResultsFolder) else ResultsFolder(
        out, overwrite=overwrite, owned=RIG_FILES)
    out = folder.path
    folder.write_text("rig.toml", dump_rig_config(config))
    started = time.perf_counter()
    if setup is None:
        clock = (RealClock() if real_time else SimulatedClock()) if config.simulated \
            else RealClock()
        setup = set_up(config, clock=clock, faults=faults)
    clock = setup.devices.clock
    shield = getattr(interrupts, "deferred", None)
    try:
        scenario = setup.scenario
        warn_ignored_sensor_noise(scenario)
        # the starts must be in the water, as for a simulated run (exit 2, naming the entry)
        check_initial_poses(setup.assembly.model, setup.assembly.sensor,
                            scenario.simulation.initial_poses, source=scenario.name)
        folder.write_text("scenario.toml", dump_scenario(scenario))
        file = calibration if calibration is not None else (
            Path(config.calibration.file) if config.calibration.file else None)
        nominal, source = _calibration_for(setup, file)
        folder.write_text("calibration.json", json.dumps(nominal.to_dict(), indent=2))
        poses = np.asarray(scenario.simulation.initial_poses, dtype=float)
        if chosen is not None:
            poses = poses[chosen]
        with RunLog(out / "log.jsonl", fsync=config.log.fsync, shield=shield) as log:
            folder.add("log.jsonl")
            try:
                log.write("start", t=clock.now(), rig=config.model_dump(mode="json"),
                          scenario=scenario.model_dump(mode="json"), seed=setup.seed,
                          streams=STREAMS, devices=setup.devices.describe(),
                          calibration=source, faults=[str(f) for f in faults],
                          created=datetime.now(timezone.utc).isoformat(timespec="seconds"),
                          electrolocation_version=__version__)
                a = setup.assembly
                navigator = a.navigator
                result = run_rig(navigator, a.model, a.sensor, a.reference, setup.devices,
                                 setup.chain, nominal, setup.settings, log, poses)
            except RigFault as fault:
                _state(folder, {
                    "status": "interrupted" if fault.interrupted else "fault",
                    "fault": fault.kind, "message": str(fault.cause) or fault.kind,
                    "where": fault.where, "check": fault.check, "motors": fault.safe.motors,
                    "stage": fault.safe.stage, "notes": list(fault.safe.notes),
                    "iterations": fault.result.iterations, "last_pose": _last_pose(fault.result),
                    "log": "log.jsonl", "log_records": log.records,
                })
                folder.finish(command="rig run", status="interrupted" if fault.interrupted
                              else "fault", electrolocation_version=__version__)
                raise
            except KeyboardInterrupt:
                # between the start record and the sequence: nothing has moved yet
                log.write("fault", t=clock.now(), fault="interrupted", where="start",
                          message="interrupted before the first trial", motors="not started",
                          stage="not started", notes=[], iterations=0, traceback=None)
                _state(folder, {"status": "interrupted", "fault": "interrupted",
                                "where": "start", "motors": "not started",
                                "stage": "not started", "iterations": 0, "last_pose": None,
                                "log": "log.jsonl", "log_records": log.records})
                folder.finish(command="rig run", status="interrupted",
                              electrolocation_version=__version__)
                raise
            log.write("end", t=clock.now(), iterations=result.iterations)
            records = log.records
        _state(folder, {
            "status": "completed", "motors": "off", "stage": "idle",
            "iterations": result.iterations, "last_pose": _last_pose(result),
            "log": "log.jsonl", "log_records": records,
        })
        summary = _summary(setup, result, time.perf_counter() - started, source, faults)
        _write_results(setup, result, summary, folder, figures)
        folder.finish(command="rig run", status="completed", scenario=scenario.name,
                      seed=setup.seed, electrolocation_version=__version__)
        return SessionResult(setup=setup, result=result, summary=summary, out=out)
    except KeyboardInterrupt:
        if not (out / "state.json").exists():  # during the set-up: nothing has moved
            _state(folder, {"status": "interrupted", "fault": "interrupted", "where": "set-up",
                            "motors": "not started", "stage": "not started", "iterations": 0,
                            "last_pose": None, "log": None})
            folder.finish(command="rig run", status="interrupted",
                          electrolocation_version=__version__)
        raise
    finally:
        setup.close()


def _summary(setup: RigSetup, result: RigResult, seconds: float, source: str,
             faults: Sequence[Fault]) -> dict:
    rows = metrics_with_convergence(result.trajectories)
    summary = build_summary(setup.scenario, setup.assembly, rows, seconds)
    summary["seed"] = setup.seed
    timing = result.median_timing()
    summary["timing"] = {**timing, "unit": "s", "statistic": "median",
                         "clock": "simulated" if setup.devices.clock.simulated else "real",
                         "iterations": result.iterations}
    s = setup.settings
    summary["rig"] = {
        "name": setup.config.name, "devices": setup.devices.describe(),
        "speed": setup.assembly.vehicle.speed, "control_period": s.control_period,
        "step": setup.assembly.vehicle.speed * s.control_period,
        "workspace": {"x": list(s.workspace.x), "y": list(s.workspace.y)},
        "frame": {"origin": list(s.frame.origin), "yaw_offset": s.frame.yaw_offset},
        "calibration": source, "signal_fit": setup.chain.fit, "streams": STREAMS,
        "faults_injected": [str(f) for f in faults],
    }
    return plain(summary)


def _write_results(setup: RigSetup, result: RigResult, summary: dict, folder: ResultsFolder,
                   figures: bool) -> None:
    attrs = {"scenario": setup.scenario.name, "seed": setup.seed, "world": "rig",
             "electrolocation_version": __version__, "created": summary["created"]}
    with folder.file("trajectories.nc") as temporary:
        trajectories_dataset(result.trajectories, attrs).to_netcdf(temporary)
    folder.write_text("summary.json", json.dumps(summary, indent=2))
    if not figures:
        return
    from ...plots._style import save
    from ...plots.navigation import navigation_figures
    from ...plots.rig import reading_figure, timing_figure

    a, t = setup.assembly, result.trajectories
    drawn = dict(navigation_figures(
        t, a.model, a.reference, title=f"{setup.scenario.name} on the rig",
        composite_title=f"rig: {setup.scenario.description}"))
    drawn["timing.png"] = timing_figure(result.per_iteration)
    if result.example:
        drawn["reading.png"] = reading_figure(result.example, setup.chain)
    for name, figure in drawn.items():
        with folder.file(name) as temporary:
            save(figure, temporary)
