"""Set up a rig from its configuration and run, calibrate or check it (the CLI's back end).

A rig run writes a results folder, in this order (a crash leaves what was done readable):

1. ``rig.toml`` and ``scenario.toml`` — the resolved configuration and scenario;
2. ``calibration.json`` — the nominal readings used (copied, or recorded in the simulated
   world's obstacle-free water);
3. ``log.jsonl`` — the append-only run log (:mod:`.runlog`), one record per iteration;
4. ``state.json`` — how the run ended (``completed``, ``fault`` or ``interrupted``), what the rig
   did about it, the last reported pose; rewritten atomically;
5. on completion: ``trajectories.nc``, ``summary.json`` (the format of ``electrolocation run``
   plus ``timing`` and ``rig``), and figures.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..assembly import Assembly, assemble
from ..errors import CalibrationError, ConfigError, HardwareError
from ..scenario import Scenario, dump_scenario, load_scenario
from .clock import Clock, RealClock, SimulatedClock
from .config import RigConfig, dump_rig_config
from .daq import AcquisitionSettings, NidaqDaq, SimulatedDaq, WaveformModel
from .faults import Fault
from .relay import NoRelay, SerialRelay, SimulatedRelay
from .rig import Devices, Frame, RigFault, RigResult, RigSettings, Workspace, run_rig
from .runlog import RunLog
from .signal import Calibration, SignalChain
from .stage import GrblStage, LinuxCncStage, SimulatedStage
from .watchdog import Watchdog

__all__ = [
    "STREAMS",
    "RigSetup",
    "SessionResult",
    "check_rig",
    "load_calibration",
    "record_calibration",
    "resolve_scenario",
    "run_session",
    "save_calibration",
    "set_up",
    "timing_table",
]

#: Spawn keys of the random streams derived from the seed (recorded with every result).
STREAMS = {"sensor hardware": 0, "run noise": 1, "calibration noise": 2, "check noise": 3}


def _rng(seed: int, stream: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STREAMS[stream],)))


def resolve_scenario(config: RigConfig) -> Scenario:
    """The config's scenario with its ``[control]`` speed and period applied."""
    overrides = list(config.scenario_overrides)
    control = config.control
    base = load_scenario(config.scenario, overrides)
    speed = control.speed if control.speed is not None else base.vehicle.speed
    if control.speed is not None:
        overrides.append(f"vehicle.speed={control.speed!r}")
    if control.step is not None:
        overrides.append(f"simulation.control_period={control.step / speed!r}")
    elif control.control_period is not None:
        overrides.append(f"simulation.control_period={control.control_period!r}")
    if control.duration is not None:
        overrides.append(f"simulation.duration={control.duration!r}")
    return load_scenario(config.scenario, overrides) if overrides else base


def _workspace(config: RigConfig, scenario: Scenario, frame: Frame) -> Workspace:
    limits = config.workspace
    if limits.x is not None and limits.y is not None:
        return Workspace(tuple(limits.x), tuple(limits.y))
    # simulated rigs without limits: room for every trial (initial poses ± the path length)
    reach = scenario.vehicle.speed * scenario.simulation.duration + 0.1
    corners = np.array([frame.to_stage(np.asarray(p, dtype=float))
                        for p in scenario.simulation.initial_poses])
    derived = [(float(corners[:, i].min() - reach), float(corners[:, i].max() + reach))
               for i in (0, 1)]
    return Workspace(tuple(limits.x or derived[0]), tuple(limits.y or derived[1]))


@dataclass
class RigSetup:
    """Everything a rig command needs, built from a configuration."""

    config: RigConfig
    scenario: Scenario
    assembly: Assembly
    settings: RigSettings
    devices: Devices
    chain: SignalChain
    seed: int

    def close(self) -> None:
        self.devices.close()


def _acquisition(config: RigConfig, channels: int) -> AcquisitionSettings:
    d = config.daq
    return AcquisitionSettings(channels=channels, sample_rate=d.sample_rate, samples=d.samples,
                               input_range=d.range, convert_rate=d.convert_rate,
                               timeout=d.timeout)


def _waveform(config: RigConfig) -> WaveformModel:
    s = config.simulation
    return WaveformModel(nominal_rms=s.nominal_rms, drive_frequency=config.signal.drive_frequency,
                         frequency_error=s.frequency_error, gain_tolerance=s.gain_tolerance,
                         offset_spread=s.offset_spread, drift_rate=s.drift_rate, noise=s.noise,
                         hum=s.hum, mains_frequency=s.mains_frequency, emi=s.emi,
                         latency=s.latency)


def _chain(config: RigConfig, daq: Any) -> SignalChain:
    sig = config.signal
    return SignalChain(
        sample_rate=daq.settings.sample_rate, samples=daq.settings.samples,
        drive_frequency=sig.drive_frequency, cutoff=sig.cutoff, settle=sig.settle, fit=sig.fit,
        time_offsets=np.asarray(daq.time_offsets), max_residual=sig.max_residual,
        input_range=(-daq.settings.input_range, daq.settings.input_range),
        frequency_tolerance=sig.frequency_tolerance, compensate=sig.compensate,
    )


def set_up(config: RigConfig, *, clock: Clock | None = None, faults: Sequence[Fault] = (),
           stream: str = "run noise", world: bool = True) -> RigSetup:
    """Build the scenario's navigation objects and the configured devices.

    Parameters
    ----------
    config : RigConfig
    clock : Clock, optional
        Default: simulated when every device is simulated, else real.
    faults : sequence of Fault
        Injected into the simulated devices.
    stream : str
        Which random stream the simulated DAQ's noise uses (see :data:`STREAMS`).
    world : bool
        False: the simulated DAQ reads obstacle-free water (calibration).
    """
    scenario = resolve_scenario(config)
    assembly = assemble(scenario)
    if clock is None:
        clock = SimulatedClock() if config.simulated else RealClock()
    seed = config.simulation.seed if config.simulation.seed is not None else \
        scenario.simulation.seed
    frame = Frame(tuple(config.frame.origin), config.frame.yaw_offset)
    workspace = _workspace(config, scenario, frame)
    st, wd = config.stage, config.watchdog
    settings = RigSettings(
        control_period=scenario.simulation.control_period,
        duration=scenario.simulation.duration, workspace=workspace, frame=frame,
        travel_feed=st.travel_feed, position_tolerance=st.position_tolerance,
        yaw_tolerance=st.yaw_tolerance, relay_timeout=wd.relay,
        acquire_margin=wd.acquire_margin, move_factor=wd.move_factor,
        move_margin=wd.move_margin, stop_timeout=wd.stop, home_timeout=wd.home,
        home_on_start=st.home_on_start, on_flag=config.signal.on_flag,
    )
    opened: list[Any] = []
    try:
        relay = _relay(config, clock, faults)
        opened.append(relay)
        stage = _stage(config, clock, faults, workspace, frame)
        opened.append(stage)
        daq = _daq(config, assembly, clock, faults, seed, stream, world, stage, relay, frame)
        opened.append(daq)
    except BaseException:
        for device in opened:
            device.close()
        raise
    devices = Devices(daq=daq, stage=stage, relay=relay, clock=clock)
    return RigSetup(config=config, scenario=scenario, assembly=assembly, settings=settings,
                    devices=devices, chain=_chain(config, daq), seed=seed)


def _relay(config: RigConfig, clock: Clock, faults: Sequence[Fault]) -> Any:
    r = config.relay
    if r.driver == "simulated":
        return SimulatedRelay(clock, latency=r.latency, faults=faults)
    if r.driver == "serial":
        return SerialRelay(r.port, r.baudrate, timeout=r.timeout)
    return NoRelay()


def _stage(config: RigConfig, clock: Clock, faults: Sequence[Fault], workspace: Workspace,
           frame: Frame) -> Any:
    st = config.stage
    if st.driver == "simulated":
        margin = 0.05
        return SimulatedStage(
            clock, start=frame.to_stage(np.zeros(3)), max_speed=st.max_speed,
            acceleration=st.acceleration, max_yaw_rate=st.max_yaw_rate, latency=st.latency,
            travel=((workspace.x[0] - margin, workspace.x[1] + margin),
                    (workspace.y[0] - margin, workspace.y[1] + margin)), faults=faults,
        )
    if st.driver == "grbl":
        return GrblStage(st.port, st.baudrate, yaw_axis=st.yaw_axis, axes=st.axes,
                         reply_timeout=st.reply_timeout, home_timeout=st.home_timeout,
                         poll_interval=st.poll_interval,
                         position_tolerance=st.position_tolerance,
                         yaw_tolerance=st.yaw_tolerance, max_yaw_rate=st.max_yaw_rate,
                         startup_delay=st.startup_delay)
    return LinuxCncStage(yaw_axis=st.yaw_axis, poll_interval=st.poll_interval,
                         position_tolerance=st.position_tolerance,
                         yaw_tolerance=st.yaw_tolerance, max_yaw_rate=st.max_yaw_rate)


def _daq(config: RigConfig, assembly: Assembly, clock: Clock, faults: Sequence[Fault], seed: int,
         stream: str, world: bool, stage: Any, relay: Any, frame: Frame) -> Any:
    channels = assembly.sensor.receptors
    if config.daq.driver == "nidaqmx":
        return NidaqDaq(config.daq.channels, _acquisition(config, channels),
                        terminal=config.daq.terminal)
    if isinstance(stage, SimulatedStage):
        def pose() -> np.ndarray:
            return frame.to_world(stage.physical_pose())
    else:  # a real stage with a simulated DAQ (a dry run): the last reported position
        def pose() -> np.ndarray:
            last = getattr(stage, "last_position", None)
            return frame.to_world(np.zeros(3) if last is None else last)
    if isinstance(relay, SimulatedRelay):
        def motors() -> bool:
            return relay.powered
    else:
        def motors() -> bool:
            return bool(relay.state()) if not isinstance(relay, NoRelay) else True
    return SimulatedDaq(
        assembly.sensor, assembly.model if world else None, pose, clock,
        hardware_rng=_rng(seed, "sensor hardware"), noise_rng=_rng(seed, stream),
        settings=_acquisition(config, channels), waveform=_waveform(config),
        motors_on=motors, faults=faults,
    )


# --- calibration ----------------------------------------------------------------------------


def save_calibration(path: Path, calibration: Calibration) -> Path:
    """Write a calibration as JSON (atomically)."""
    _write_atomic(Path(path), json.dumps(calibration.to_dict(), indent=2))
    return Path(path)


def load_calibration(path: Path) -> Calibration:
    """Read a calibration written by :func:`save_calibration`."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"no calibration file {str(path)!r}",
                               check="record one with 'electrolocation rig calibrate'")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise CalibrationError(f"{path} is not JSON: {error}",
                               check="re-record it with 'electrolocation rig calibrate'") from None
    return Calibration.from_dict(data, str(path))


def record_calibration(setup: RigSetup, readings: int) -> Calibration:
    """Motors off, then average ``readings`` acquisitions into a nominal calibration."""
    watchdog = Watchdog(setup.devices.clock)
    daq = setup.devices.daq
    try:
        watchdog.call("relay", "motors off", setup.devices.relay.motors_off,
                      timeout=setup.settings.relay_timeout)
        timeout = daq.settings.duration + setup.settings.acquire_margin + daq.settings.timeout
        rms = []
        for _ in range(readings):
            samples = watchdog.call("daq", "acquire", daq.acquire, timeout=timeout)
            rms.append(setup.chain.measure(samples).rms)
    finally:
        watchdog.close()
    metadata = {
        **setup.chain.metadata(), "channels": daq.settings.channels,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "device": daq.describe(), "seed": setup.seed if setup.config.daq.driver == "simulated"
        else None, "electrolocation_version": __version__,
    }
    return Calibration.from_readings(np.array(rms), metadata)


def _calibration_for(setup: RigSetup, file: Path | None) -> tuple[Calibration, str]:
    if file is not None:
        calibration = load_calibration(file)
        source = str(file)
    elif setup.config.daq.driver == "simulated":
        # record it in the simulated world's obstacle-free water, like an operator would
        free = set_up(setup.config.model_copy(update={"stage": setup.config.stage.model_copy(
            update={"driver": "simulated"}), "relay": setup.config.relay.model_copy(
            update={"driver": "simulated"})}), clock=SimulatedClock(),
            stream="calibration noise", world=False)
        try:
            calibration = record_calibration(free, setup.config.calibration.readings)
        finally:
            free.close()
        source = "recorded in obstacle-free simulated water"
    else:
        raise CalibrationError(
            "no nominal calibration for the real DAQ",
            check="take the obstacles out, run 'electrolocation rig calibrate --config RIG.toml "
            "--out calibration.json', and set [calibration] file",
        )
    calibration.check_matches({**setup.chain.metadata(),
                               "channels": setup.devices.daq.settings.channels}, source)
    return calibration, source


# --- results --------------------------------------------------------------------------------


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".tmp")
    with open(temporary, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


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
    from ..runner import build_summary, metrics_with_convergence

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
    from ..runner import trajectories_dataset

    attrs = {"scenario": setup.scenario.name, "seed": setup.seed, "world": "rig",
             "electrolocation_version": __version__, "created": summary["created"]}
    trajectories_dataset(result.trajectories, attrs).to_netcdf(out / "trajectories.nc")
    (out / "summary.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    if not figures:
        return
    from ..plots._style import save
    from ..plots.navigation import (
        command_figure,
        composite_figure,
        states_figure,
        trajectory_figure,
    )
    from ..plots.rig import reading_figure, timing_figure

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


# --- check ----------------------------------------------------------------------------------


def check_rig(config: RigConfig) -> list[dict]:
    """Talk to every device without moving anything; one row per device/check.

    Each row: ``{"device", "ok", "detail"}``. Never raises for device faults (they become
    failed rows); configuration and missing-driver errors do raise.
    """
    rows: list[dict] = []
    setup = set_up(config, stream="check noise")
    watchdog = Watchdog(setup.devices.clock)
    try:
        d = setup.devices

        def attempt(device: str, action: str, fn, describe) -> Any:
            try:
                value = watchdog.call(device, action, fn, timeout=5.0)
            except (HardwareError, OSError) as error:
                rows.append({"device": device, "ok": False, "detail": f"{action}: {error}"})
                return None
            rows.append({"device": device, "ok": True, "detail": describe(value)})
            return value

        attempt("relay", "state", d.relay.state,
                lambda v: f"motors {'on' if v else 'off' if v is not None else 'unknown'} "
                f"({d.relay.describe()['driver']})")
        attempt("stage", "position", d.stage.position,
                lambda v: f"at x={v[0]:.4f} m, y={v[1]:.4f} m, yaw={np.degrees(v[2]):.2f}° "
                f"({d.stage.describe()['driver']})")
        samples = attempt("daq", "acquire", d.daq.acquire,
                          lambda v: f"{v.shape[0]} channels × {v.shape[1]} samples")
        if samples is not None:
            reading = setup.chain.measure(samples)
            flags = reading.quality.as_dict()
            rms = reading.rms
            rows.append({"device": "signal", "ok": not reading.quality.any,
                         "detail": f"RMS {1e3 * rms.min():.2f}–{1e3 * rms.max():.2f} mV, "
                         f"flags {flags}"})
        file = config.calibration.file
        if file:
            try:
                cal = load_calibration(Path(file))
                cal.check_matches({**setup.chain.metadata(),
                                   "channels": d.daq.settings.channels}, file)
                rows.append({"device": "calibration", "ok": True,
                             "detail": f"{file}: {cal.readings} readings, "
                             f"{cal.metadata.get('created', '?')}"})
            except CalibrationError as error:
                rows.append({"device": "calibration", "ok": False, "detail": str(error)})
    finally:
        watchdog.close()
        setup.close()
    return rows
