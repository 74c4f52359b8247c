"""Set up a rig from its configuration: the scenario, the run settings, the devices, the chain.

Simulated devices draw from random streams derived from one seed (:data:`STREAMS`); real
adapters are built only for the drivers the configuration names.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...assembly import Assembly, assemble
from ...hardware.clock import Clock, RealClock, SimulatedClock
from ...hardware.config import RigConfig
from ...hardware.daq import AcquisitionSettings, NidaqDaq, SimulatedDaq, WaveformModel
from ...hardware.faults import Fault
from ...hardware.relay import NoRelay, SerialRelay, SimulatedRelay
from ...hardware.rig import Devices, Frame, RigSettings, Workspace
from ...hardware.signal import SignalChain
from ...hardware.stage import GrblStage, LinuxCncStage, SimulatedStage
from ...noise import image_noise
from ...scenario import RECEPTOR_NOISE_TERMS, Scenario, load_scenario

__all__ = ["STREAMS", "RigSetup", "resolve_scenario", "set_up", "warn_ignored_sensor_noise"]

#: Spawn keys of the random streams derived from the seed (recorded with every result).
STREAMS = {"sensor hardware": 0, "run noise": 1, "calibration noise": 2, "check noise": 3}


def _rng(seed: int, stream: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(STREAMS[stream],)))


def resolve_scenario(config: RigConfig) -> Scenario:
    """The config's scenario with its ``[control]`` speed, period and duration applied.

    On a simulated DAQ, a model-based estimator without ``measurement_noise`` is told the image
    noise of the simulated chain (:func:`~electrolocation.noise.image_noise` of
    ``simulation.noise`` over ``daq.samples``).

    The typed values replace the scenario's with ``model_copy(update=...)`` and the result is
    validated again (a period longer than the duration is refused as in any scenario).

    Parameters
    ----------
    config : RigConfig
        The rig configuration.

    Returns
    -------
    Scenario
    """
    base = load_scenario(config.scenario, list(config.scenario_overrides))
    control = config.control
    vehicle = {} if control.speed is None else {"speed": control.speed}
    speed = vehicle.get("speed", base.vehicle.speed)
    simulation: dict = {}
    if control.step is not None:
        simulation["control_period"] = control.step / speed
    elif control.control_period is not None:
        simulation["control_period"] = control.control_period
    if control.duration is not None:
        simulation["duration"] = control.duration
    estimator: dict = {}
    if (config.daq.driver == "simulated" and base.estimator.kind != "wfi"
            and base.estimator.measurement_noise is None):
        # the model-based filters need the image noise: the simulated DAQ's white noise per
        # sample, averaged over a reading's samples by the sine fit
        estimator["measurement_noise"] = image_noise(config.simulation.noise, config.daq.samples)
    if not vehicle and not simulation and not estimator:
        return base
    updated = base.model_copy(update={
        "vehicle": base.vehicle.model_copy(update=vehicle),
        "simulation": base.simulation.model_copy(update=simulation),
        "estimator": base.estimator.model_copy(update=estimator),
    })
    return type(base).model_validate(updated.model_dump())


#: ``[sensor.noise]`` terms that add noise (``samples`` and ``seed`` only shape it).
_SENSOR_NOISE_TERMS = ("noise", "gain_tolerance", "offset_spread", "drift_rate", "quantum")


def warn_ignored_sensor_noise(scenario: Scenario) -> str | None:
    """Warn that a rig run ignores the scenario's ``[sensor.noise]``, if it sets any term.

    The rig's readings carry the DAQ's own noise — on a simulated DAQ, that of the rig
    config's ``[simulation]`` (``noise`` and ``gain_tolerance`` are the terms the two sections
    share) — so a non-zero ``[sensor.noise]`` term would silently do nothing.

    Parameters
    ----------
    scenario : Scenario
        The scenario the rig runs.

    Returns
    -------
    str or None
        The warning's message, or None when every term is zero (no warning).

    Warns
    -----
    UserWarning
        Naming the non-zero ``[sensor.noise]`` terms and the ``--rig-set simulation.…``
        options that set the shared ones on the simulated DAQ.
    """
    section = scenario.sensor.noise
    set_terms = {name: getattr(section, name) for name in _SENSOR_NOISE_TERMS
                 if getattr(section, name)}
    if not set_terms:
        return None
    listed = ", ".join(f"{name}={value:g}" for name, value in set_terms.items())
    shared = {name: value for name, value in set_terms.items() if name in RECEPTOR_NOISE_TERMS}
    options = " ".join(f"--rig-set simulation.{name}={value:g}"
                       for name, value in shared.items()) or "--rig-set simulation.noise=..."
    others = [name for name in set_terms if name not in RECEPTOR_NOISE_TERMS]
    message = (
        f"the scenario's [sensor.noise] ({listed}) is ignored by `electrolocation rig run`: the "
        "rig's readings carry the DAQ's own noise, which on a simulated DAQ is the rig "
        f"config's [simulation] noise; set it there instead, e.g. {options}"
        + (f" ({', '.join(others)} of [sensor.noise] act on simulated images only and have no "
           "rig counterpart)" if others else "")
    )
    warnings.warn(message, UserWarning, stacklevel=2)
    return message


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
    """Everything a rig command needs, built from a configuration.

    Parameters
    ----------
    config : RigConfig
        The rig configuration it was built from.
    scenario : Scenario
        The configured scenario, ``[control]`` settings applied (see :func:`resolve_scenario`).
    assembly : Assembly
        The scenario's navigation objects (field model, sensor, estimator, controller …).
    settings : RigSettings
        How the rig runs: time base, workspace, frame, stage and watchdog settings.
    devices : Devices
        The DAQ, stage, relay and clock.
    chain : SignalChain
        Samples → image, matched to the DAQ's settings.
    seed : int
        Seed of the simulated devices' random streams (see :data:`STREAMS`).
    """

    config: RigConfig
    scenario: Scenario
    assembly: Assembly
    settings: RigSettings
    devices: Devices
    chain: SignalChain
    seed: int

    def close(self) -> None:
        """Close the devices."""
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
        The rig configuration.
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
    settings = RigSettings(
        control_period=scenario.simulation.control_period,
        duration=scenario.simulation.duration, workspace=workspace, frame=frame,
        stage=config.stage, watchdog=config.watchdog, on_flag=config.signal.on_flag,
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
