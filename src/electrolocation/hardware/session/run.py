"""Run the rig for every trial and write the results folder (``electrolocation rig run``).

The folder's contents and the order they are written in are described in
:mod:`electrolocation.hardware.session`.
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
from ...scenario import dump_scenario
from ..clock import RealClock, SimulatedClock
from ..config import RigConfig, dump_rig_config
from ..faults import Fault
from ..rig import RigFault, RigResult, run_rig
from ..runlog import RunLog
from .calibrate import _calibration_for, _write_atomic, save_calibration
from .rigsetup import STREAMS, RigSetup, set_up

__all__ = ["SessionResult", "run_session", "timing_table"]


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def _last_pose(result: RigResult) -> list | None:
    poses = result.trajectories.poses.reshape(-1, 3)
    valid = poses[np.isfinite(poses[:, 0])]
    return valid[-1].tolist() if valid.size else None


@dataclass
class SessionResult:
    """What :func:`run_session` produced."""

    setup: RigSetup
    result: RigResult
    summary: dict
    out: Path


def timing_table(timing: dict) -> str:
    """The per-phase timing table (median seconds per phase, share of the loop)."""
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


def run_session(config: RigConfig, out: Path, *, real_time: bool = False,
                calibration: Path | None = None, trials: Sequence[int] | None = None,
                faults: Sequence[Fault] = (), figures: bool = True,
                setup: RigSetup | None = None) -> SessionResult:
    """Run the rig (every trial) and write the results folder ``out``.

    Parameters
    ----------
    config : RigConfig
    out : Path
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
    setup : RigSetup, optional
        Already built devices (tests inspect them afterwards); closed at the end either way.

    Raises
    ------
    RigFault
        After a fault; ``state.json`` and the log record it, the hardware was made safe.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "rig.toml").write_text(dump_rig_config(config), encoding="utf-8")
    started = time.perf_counter()
    if setup is None:
        clock = (RealClock() if real_time else SimulatedClock()) if config.simulated \
            else RealClock()
        setup = set_up(config, clock=clock, faults=faults)
    clock = setup.devices.clock
    try:
        scenario = setup.scenario
        (out / "scenario.toml").write_text(dump_scenario(scenario), encoding="utf-8")
        file = calibration if calibration is not None else (
            Path(config.calibration.file) if config.calibration.file else None)
        nominal, source = _calibration_for(setup, file)
        save_calibration(out / "calibration.json", nominal)
        poses = np.asarray(scenario.simulation.initial_poses, dtype=float)
        chosen = trials if trials is not None else config.control.trials
        if chosen is not None:
            bad = [i for i in chosen if not 0 <= i < len(poses)]
            if bad:
                raise ConfigError("--trial", str(bad), f"the scenario has {len(poses)} "
                                  f"initial poses (0 … {len(poses) - 1})")
            poses = poses[list(chosen)]
        with RunLog(out / "log.jsonl", fsync=config.log.fsync) as log:
            log.write("start", t=clock.now(), rig=config.model_dump(mode="json"),
                      scenario=scenario.model_dump(mode="json"), seed=setup.seed,
                      streams=STREAMS, devices=setup.devices.describe(),
                      calibration=source, faults=[str(f) for f in faults],
                      created=datetime.now(timezone.utc).isoformat(timespec="seconds"),
                      electrolocation_version=__version__)
            try:
                result = run_rig(setup.assembly, setup.devices, setup.chain, nominal,
                                 setup.settings, log, poses)
            except RigFault as fault:
                _write_atomic(out / "state.json", json.dumps(_plain({
                    "status": "interrupted" if fault.exit_status == 130 else "fault",
                    "fault": fault.kind, "message": str(fault.cause) or fault.kind,
                    "where": fault.where, "check": fault.check, "motors": fault.safe.motors,
                    "stage": fault.safe.stage, "notes": list(fault.safe.notes),
                    "iterations": fault.result.iterations, "last_pose": _last_pose(fault.result),
                    "log": "log.jsonl", "log_records": log.records,
                }), indent=2))
                raise
            log.write("end", t=clock.now(), iterations=result.iterations)
            records = log.records
        _write_atomic(out / "state.json", json.dumps(_plain({
            "status": "completed", "motors": "off", "stage": "idle",
            "iterations": result.iterations, "last_pose": _last_pose(result),
            "log": "log.jsonl", "log_records": records,
        }), indent=2))
        summary = _summary(setup, result, time.perf_counter() - started, source, faults)
        _write_results(setup, result, summary, out, figures)
        return SessionResult(setup=setup, result=result, summary=summary, out=out)
    finally:
        setup.close()


def _summary(setup: RigSetup, result: RigResult, seconds: float, source: str,
             faults: Sequence[Fault]) -> dict:
    from ...runner import build_summary, metrics_with_convergence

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
    return _plain(summary)


def _write_results(setup: RigSetup, result: RigResult, summary: dict, out: Path,
                   figures: bool) -> None:
    from ...runner import trajectories_dataset

    attrs = {"scenario": setup.scenario.name, "seed": setup.seed, "world": "rig",
             "electrolocation_version": __version__, "created": summary["created"]}
    trajectories_dataset(result.trajectories, attrs).to_netcdf(out / "trajectories.nc")
    (out / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    if not figures:
        return
    from ...plots._style import save
    from ...plots.navigation import (
        command_figure,
        composite_figure,
        states_figure,
        trajectory_figure,
    )
    from ...plots.rig import reading_figure, timing_figure

    a, t = setup.assembly, result.trajectories
    save(trajectory_figure(t, a.model, a.reference, title=f"{setup.scenario.name} on the rig"),
         out / "trajectories.png")
    save(states_figure(t), out / "states.png")
    save(command_figure(t), out / "command.png")
    save(composite_figure(t, a.model, a.reference, title=f"rig: {setup.scenario.description}"),
         out / "composite.png")
    save(timing_figure(result.per_iteration), out / "timing.png")
    if result.example:
        save(reading_figure(result.example, setup.chain), out / "reading.png")
