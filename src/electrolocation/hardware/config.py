"""The rig configuration (``RIG.toml``): devices, workspace, control step, signal chain.

Validated like scenarios (unknown keys rejected with the nearest valid key suggested; errors name
the file, the dotted key and the value; ``--rig-set section.key=value`` overrides). The scenario
it names supplies the world the estimator and controller are designed for; the rig's
``[control]`` speed and step, when given, are applied to that scenario before the design
(``vehicle.speed`` and ``simulation.control_period``), so the navigation objects are the ones
the simulation of the same settings would build. Example (the dissertation's rig)::

    scenario = "tunnel"

    [control]
    speed = 0.05            # m/s (2 in/s)
    step = 0.0125           # m per iteration (0.5 in): control period 0.25 s

    [workspace]             # stage coordinates, m
    x = [0.0, 1.05]
    y = [0.0, 1.05]

    [frame]                 # where the scenario's origin and heading 0 are on the stage
    origin = [0.08, 0.52]
    yaw_offset = 0.0

    [daq]
    driver = "nidaqmx"
    channels = "Dev1/ai0:15"

    [stage]
    driver = "grbl"
    port = "/dev/ttyACM0"

    [relay]
    driver = "serial"
    port = "/dev/ttyUSB0"

    [calibration]
    file = "calibration.json"
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..errors import ConfigError
from ..scenario import READING_SAMPLES, _convert, apply_overrides, receptor_noise_field

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["RigConfig", "dump_rig_config", "load_rig_config", "parse_rig_config"]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ControlSection(_Section):
    """The control step; unset values come from the scenario."""

    speed: float | None = Field(None, gt=0, description="forward speed U, m/s")
    step: float | None = Field(None, gt=0, description="advance per iteration, m")
    control_period: float | None = Field(None, gt=0, description="s (or give step)")
    duration: float | None = Field(None, gt=0, description="navigation time per trial, s")
    trials: list[int] | None = Field(None, description="indices of the scenario's initial poses")

    @model_validator(mode="after")
    def _one_period(self) -> ControlSection:
        if self.step is not None and self.control_period is not None:
            raise ValueError("give step or control_period, not both")
        return self


class WorkspaceSection(_Section):
    """Where the sensor centre may go, in stage coordinates (m); unset: derived (simulated)."""

    x: tuple[float, float] | None = None
    y: tuple[float, float] | None = None


class FrameSection(_Section):
    origin: tuple[float, float] = Field((0.0, 0.0), description="stage x, y of world origin, m")
    yaw_offset: float = Field(0.0, description="stage yaw at world heading 0, rad")


class DaqSection(_Section):
    driver: Literal["nidaqmx", "simulated"] = "simulated"
    channels: str = Field("Dev1/ai0:15", description="DAQmx physical channels, receptor order")
    terminal: Literal["RSE", "NRSE", "DIFF", "PSEUDO_DIFF"] = "RSE"
    range: float = Field(5.0, gt=0, description="input range ±V")
    sample_rate: float = Field(15625.0, gt=0, description="per channel, Hz")
    samples: int = Field(READING_SAMPLES, ge=8, description="per channel per reading")
    convert_rate: float | None = Field(250_000.0, gt=0, description="multiplexer, Hz")
    timeout: float = Field(1.0, gt=0, description="driver wait beyond the acquisition, s")
    resolution_bits: int = Field(16, ge=2, description="ADC resolution")


class SignalSection(_Section):
    drive_frequency: float = Field(100.0, gt=0, description="Hz")
    cutoff: float | None = Field(500.0, gt=0, description="low-pass cut-off, Hz")
    settle: float = Field(8.0, ge=0, description="filter time constants dropped")
    fit: Literal["three", "four"] = "three"
    max_residual: float = Field(0.005, gt=0, description="residual RMS / sine RMS")
    frequency_tolerance: float = Field(1.0, gt=0, description="Hz")
    compensate: bool = True
    on_flag: Literal["hold", "record", "fault"] = Field(
        "hold", description="on a quality flag: hold the last command (the flagged reading "
        "never drives the controller), record it and act on it, or stop with a fault")


class StageSection(_Section):
    driver: Literal["grbl", "linuxcnc", "simulated"] = "simulated"
    port: str = Field("/dev/ttyACM0", description="pyserial URL or device path")
    baudrate: int = Field(115200, gt=0)
    yaw_axis: str = Field("auto", pattern=r"^(auto|[A-Za-z])$",
                          description='yaw axis letter; "auto": A if present, else Z')
    axes: str = Field("auto", pattern=r"^(auto|[A-Za-z]{3,})$",
                      description='axis order in status reports; "auto": from the first')
    home_on_start: bool = False
    travel_feed: float = Field(0.05, gt=0, description="feed to each trial's start, m/s")
    position_tolerance: float = Field(2.5e-4, gt=0, description="m")
    yaw_tolerance: float = Field(5e-3, gt=0, description="rad")
    max_speed: float = Field(0.2, gt=0, description="simulated stage, m/s")
    acceleration: float = Field(1.0, gt=0, description="simulated stage, m/s^2")
    max_yaw_rate: float = Field(math.pi / 2, gt=0, description="rad/s")
    latency: float = Field(0.02, ge=0, description="simulated stage, s per move")
    poll_interval: float = Field(0.05, gt=0, description="s")
    reply_timeout: float = Field(2.0, gt=0, description="s")
    home_timeout: float = Field(120.0, gt=0, description="s")
    startup_delay: float = Field(2.0, ge=0, description="s after waking GRBL")


class RelaySection(_Section):
    driver: Literal["serial", "simulated", "none"] = "simulated"
    port: str = Field("/dev/ttyUSB0", description="pyserial URL or device path")
    baudrate: int = Field(9600, gt=0)
    timeout: float = Field(1.0, gt=0, description="acknowledgement wait, s")
    latency: float = Field(0.02, ge=0, description="simulated relay, s")


class WatchdogSection(_Section):
    """Deadlines of device calls (wall-clock and rig-clock seconds)."""

    relay: float = Field(2.0, gt=0, description="s per relay command")
    acquire_margin: float = Field(1.5, gt=0, description="s beyond the acquisition time")
    move_factor: float = Field(3.0, ge=1, description="× the planned move time")
    move_margin: float = Field(3.0, gt=0, description="s added to it")
    stop: float = Field(2.0, gt=0, description="s for the feed hold and motor cut-off")
    home: float = Field(180.0, gt=0, description="s for homing")


class SimulationSection(_Section):
    """The simulated devices' signal model (see ``WaveformModel``).

    ``noise`` and ``gain_tolerance`` are the receptor-noise terms shared with the simulation's
    ``[sensor.noise]`` (:data:`electrolocation.scenario.RECEPTOR_NOISE_TERMS`, preset
    ``"rig"``: on by default, where the simulation's preset is off). The other terms are the raw
    waveform's own — DC offsets and drift (which the sine fit removes), mains hum, motor
    interference — and exist only here.
    """

    seed: int | None = Field(None, ge=0, description="default: the scenario's seed")
    nominal_rms: float = Field(0.625, gt=0, description="V")
    frequency_error: float = Field(0.0, description="Hz")
    gain_tolerance: float = receptor_noise_field("gain_tolerance", "rig")
    offset_spread: float = Field(0.01, ge=0, description="V, DC offsets of the raw waveform")
    drift_rate: float = Field(1e-4, ge=0, description="V/s, DC drift of the raw waveform")
    noise: float = receptor_noise_field("noise", "rig")
    hum: float = Field(5e-4, ge=0, description="V")
    mains_frequency: float = Field(60.0, gt=0, description="Hz")
    emi: float = Field(0.1, ge=0, description="V")
    emi_rate: float = Field(2000.0, gt=0, description="stepper pulses per second")
    emi_ringing: float = Field(3000.0, gt=0, description="ringing of each pulse, Hz")
    latency: float = Field(0.005, ge=0, description="s per acquisition")


class CalibrationSection(_Section):
    file: str | None = Field(None, description="calibration JSON (relative to RIG.toml)")
    readings: int = Field(50, ge=1, description="acquisitions averaged for V_nom")


class LogSection(_Section):
    fsync: bool = True


class RigConfig(_Section):
    """A complete, validated rig configuration."""

    name: str = "rig"
    description: str = ""
    scenario: str = Field("tunnel", description="built-in name or TOML path")
    scenario_overrides: list[str] = Field(default_factory=list,
                                          description="section.key=value for the scenario")
    control: ControlSection = ControlSection()
    workspace: WorkspaceSection = WorkspaceSection()
    frame: FrameSection = FrameSection()
    daq: DaqSection = DaqSection()
    signal: SignalSection = SignalSection()
    stage: StageSection = StageSection()
    relay: RelaySection = RelaySection()
    watchdog: WatchdogSection = WatchdogSection()
    simulation: SimulationSection = SimulationSection()
    calibration: CalibrationSection = CalibrationSection()
    log: LogSection = LogSection()

    @model_validator(mode="after")
    def _real_stage_needs_workspace(self) -> RigConfig:
        if self.stage.driver != "simulated" and (self.workspace.x is None
                                                 or self.workspace.y is None):
            raise ValueError("a real stage needs [workspace] x and y limits (m)")
        for name in ("x", "y"):
            limits = getattr(self.workspace, name)
            if limits is not None and not limits[0] < limits[1]:
                raise ValueError(f"workspace.{name} must be [low, high] with low < high")
        return self

    @property
    def simulated(self) -> bool:
        """Whether every device is simulated."""
        return (self.daq.driver == "simulated" and self.stage.driver == "simulated"
                and self.relay.driver == "simulated")

    def all_simulated(self) -> RigConfig:
        """The same configuration with every device replaced by its simulated twin."""
        return self.model_copy(update={
            "daq": self.daq.model_copy(update={"driver": "simulated"}),
            "stage": self.stage.model_copy(update={"driver": "simulated"}),
            "relay": self.relay.model_copy(update={"driver": "simulated"}),
        })


def parse_rig_config(data: dict, source: str = "<rig config>") -> RigConfig:
    """Validate a rig configuration given as a dictionary (the parsed TOML).

    Parameters
    ----------
    data : dict
        The parsed TOML (sections as nested dictionaries).
    source : str, default "<rig config>"
        Where it came from, for error messages.

    Returns
    -------
    RigConfig

    Raises
    ------
    ConfigError
        When a section or value is invalid (with the key's path and suggestions).
    """
    try:
        return RigConfig.model_validate(data)
    except ValidationError as error:
        raise _convert(error, source, data, RigConfig) from None


def load_rig_config(path: str | Path | None, overrides: list[str] | None = None,
                    *, scenario: str | None = None) -> RigConfig:
    """Load ``RIG.toml`` (or the defaults when ``path`` is None) with overrides.

    A relative ``scenario`` path or ``calibration.file`` in the file is resolved against the
    file's folder. ``scenario`` (the CLI's ``--simulated``) replaces the file's scenario.

    Parameters
    ----------
    path : str or Path or None
        The rig's TOML file; None for the defaults (all devices simulated).
    overrides : list of str, optional
        ``section.key=value`` overrides (TOML values), applied after the file (``--rig-set``).
    scenario : str, optional
        A scenario name or path that replaces the file's ``scenario``.

    Returns
    -------
    RigConfig

    Raises
    ------
    ConfigError
        When the file is missing, not TOML, or invalid.
    """
    data: dict = {}
    source = "<default rig>"
    if path is not None:
        file = Path(path)
        if not file.is_file():
            raise ConfigError(str(file), "", "no such rig configuration file")
        source = str(file)
        try:
            data = tomllib.loads(file.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as error:
            raise ConfigError(source, "", f"not valid TOML: {error}") from None
        folder = file.resolve().parent
        named = data.get("scenario")
        if isinstance(named, str) and named.endswith(".toml") and not Path(named).is_absolute():
            data["scenario"] = str(folder / named)
        calibration = data.get("calibration")
        if isinstance(calibration, dict) and isinstance(calibration.get("file"), str):
            if not Path(calibration["file"]).is_absolute():
                calibration["file"] = str(folder / calibration["file"])
    if overrides:
        data = apply_overrides(data, overrides, source="--rig-set")
        source = f"{source} (with --rig-set {' '.join(overrides)})"
    if scenario is not None:
        data["scenario"] = scenario
    return parse_rig_config(data, source)


def dump_rig_config(config: RigConfig) -> str:
    """The resolved configuration as TOML (defaults filled in; loadable again).

    Parameters
    ----------
    config : RigConfig
        The configuration (unset optional values are left out).

    Returns
    -------
    str
        TOML text.
    """
    return tomli_w.dumps(config.model_dump(mode="json", exclude_none=True))
