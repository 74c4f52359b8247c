"""Data acquisition: the NI-DAQmx adapter and a simulated twin that synthesises the receptors.

Both deliver one reading per :meth:`~Daq.acquire`: an array ``(m, N)`` of volts, channels
first, ``N`` samples per channel at ``sample_rate``. A multiplexed board samples the channels of
one scan one after another; channel ``k`` lags channel 0 by ``time_offsets[k] = k /
convert_rate`` (4 µs on the rig's PCI-6224 at 250 kS/s), which the signal chain corrects.

:class:`NidaqDaq` runs a finite acquisition on nidaqmx-python with an explicit input range and
reads it with :class:`nidaqmx.stream_readers.AnalogMultiChannelReader` into a preallocated
NumPy buffer. :class:`SimulatedDaq` synthesises the 16 receptor waveforms of §5.2–5.3 from a
field model at the stage's current pose (see its notes for the signal model).
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from .._validation import check_int_at_least, check_nonnegative, check_positive
from ..errors import DaqError, DaqTimeoutError, DriverMissingError, ParameterError, ProtocolError
from ..field.base import FieldModel
from ..sensor import RingSensor
from .clock import Clock
from .config import DaqSection, SignalSection, SimulationSection
from .faults import Fault, FaultSchedule

__all__ = [
    "AcquisitionSettings",
    "Daq",
    "NidaqDaq",
    "SimulatedDaq",
    "WaveformModel",
    "expand_channels",
]

logger = logging.getLogger(__name__)


def _default(section: type, name: str) -> object:
    """The default of ``section.name``: the rig configuration is the one place it is written."""
    return section.model_fields[name].default


_INSTALL = "pip install 'electrolocation[hardware]' (or: pip install nidaqmx)"
_TIMEOUT_CODE = -200284  # DAQmx: some or all of the requested samples are not yet available


@dataclass(frozen=True)
class AcquisitionSettings:
    """What one reading is.

    Parameters
    ----------
    channels : int, default 16
        Number of channels (one per receptor).
    sample_rate : float, default 15625
        Samples per second per channel, Hz (250 kS/s aggregate over 16 channels).
    samples : int, default 781
        Samples per channel per reading (5 cycles of 100 Hz).
    input_range : float, default 5
        The ADC range is ``±input_range`` volts.
    convert_rate : float or None, default 250000
        Channel-to-channel conversion rate of a multiplexed board, Hz; None for simultaneous
        sampling (no skew).
    timeout : float, default 1
        Seconds the driver waits for the samples beyond the acquisition time.
    resolution_bits : int, default 16
        ADC resolution, bits (one step is ``2 · input_range / 2**resolution_bits`` V).
    """

    channels: int = 16
    sample_rate: float = _default(DaqSection, "sample_rate")
    samples: int = _default(DaqSection, "samples")
    input_range: float = _default(DaqSection, "range")
    convert_rate: float | None = _default(DaqSection, "convert_rate")
    timeout: float = _default(DaqSection, "timeout")
    resolution_bits: int = _default(DaqSection, "resolution_bits")

    def __post_init__(self) -> None:
        check_int_at_least("channels", self.channels, 1)
        check_positive("sample_rate", self.sample_rate)
        check_int_at_least("samples", self.samples, 8)
        check_positive("input_range", self.input_range)
        check_positive("timeout", self.timeout)
        check_int_at_least("resolution_bits", self.resolution_bits, 2)
        if self.convert_rate is not None:
            check_positive("convert_rate", self.convert_rate)
            if self.convert_rate < self.channels * self.sample_rate:
                raise ParameterError(
                    "convert_rate", self.convert_rate,
                    f"must be at least channels × sample_rate = "
                    f"{self.channels * self.sample_rate:g} Hz",
                )

    @property
    def duration(self) -> float:
        """Acquisition time of one reading, s."""
        return self.samples / self.sample_rate

    @property
    def time_offsets(self) -> np.ndarray:
        """Sampling delay of each channel behind channel 0, s, shape ``(channels,)``."""
        if self.convert_rate is None:
            return np.zeros(self.channels)
        return np.arange(self.channels) / self.convert_rate

    @property
    def lsb(self) -> float:
        """One ADC step, V."""
        return 2.0 * self.input_range / 2**self.resolution_bits


@runtime_checkable
class Daq(Protocol):
    """A data-acquisition device."""

    settings: AcquisitionSettings

    def acquire(self) -> np.ndarray:
        """One reading, shape ``(channels, samples)``, V."""
        ...

    def describe(self) -> dict:
        """What the device is (for logs and calibration metadata)."""
        ...

    def close(self) -> None:
        """Release the device."""
        ...


def expand_channels(spec: str) -> list[str]:
    """Physical channel names of a DAQmx list (``"Dev1/ai0:15"``, ``"Dev1/ai0, Dev1/ai3"``).

    Parameters
    ----------
    spec : str
        Comma-separated channels; ``PREFIXa:b`` is the range ``a … b`` inclusive (descending
        when ``b < a``).

    Returns
    -------
    list of str
        The channel names in order (``["Dev1/ai0", …, "Dev1/ai15"]``).

    Raises
    ------
    ParameterError
        When the list names no channel.
    """
    names: list[str] = []
    for part in (p.strip() for p in spec.split(",")):
        if not part:
            continue
        match = re.fullmatch(r"(.*?)(\d+):(\d+)", part)
        if match:
            prefix, first, last = match.group(1), int(match.group(2)), int(match.group(3))
            step = 1 if last >= first else -1
            names.extend(f"{prefix}{i}" for i in range(first, last + step, step))
        else:
            names.append(part)
    if not names:
        raise ParameterError("channels", spec, "names no physical channel")
    return names


class NidaqDaq:
    """NI-DAQmx finite multi-channel acquisition (nidaqmx-python ≥ 1.0).

    Parameters
    ----------
    channels : str, default "Dev1/ai0:15"
        Physical channels in DAQmx list syntax; the receptors in order k = 0 … m−1.
    settings : AcquisitionSettings, optional
        ``settings.channels`` is taken from the list.
    terminal : {"RSE", "NRSE", "DIFF", "PSEUDO_DIFF"}, default "RSE"
        Terminal configuration (the receptors' resistors go to ground: referenced single-ended).

    Raises
    ------
    DriverMissingError
        nidaqmx-python is not installed, or the NI-DAQmx runtime is not found.
    """

    def __init__(self, channels: str = "Dev1/ai0:15", settings: AcquisitionSettings | None = None,
                 *, terminal: str = "RSE") -> None:
        try:
            import nidaqmx
            import nidaqmx.errors
            from nidaqmx.constants import AcquisitionType, TerminalConfiguration
            from nidaqmx.stream_readers import AnalogMultiChannelReader
        except ImportError:
            raise DriverMissingError(
                "the NI DAQ adapter needs nidaqmx-python, which is not installed",
                device="daq", check=_INSTALL,
            ) from None
        names = expand_channels(channels)
        base = settings or AcquisitionSettings()
        self.settings = AcquisitionSettings(
            channels=len(names), sample_rate=base.sample_rate, samples=base.samples,
            input_range=base.input_range, convert_rate=base.convert_rate, timeout=base.timeout,
            resolution_bits=base.resolution_bits,
        )
        if terminal not in TerminalConfiguration.__members__:
            raise ParameterError("terminal", terminal,
                                 f"must be one of {sorted(TerminalConfiguration.__members__)}")
        self.channels = channels
        self._errors = nidaqmx.errors
        logger.info("daq: creating task for %s", channels)
        try:
            self._task = nidaqmx.Task()
        except nidaqmx.errors.DaqNotFoundError:
            raise DriverMissingError(
                "nidaqmx-python is installed but the NI-DAQmx driver (runtime) is not",
                device="daq", check="install NI-DAQmx from National Instruments, then check "
                "the board in NI MAX",
            ) from None
        try:
            s = self.settings
            self._task.ai_channels.add_ai_voltage_chan(
                channels, terminal_config=TerminalConfiguration[terminal],
                min_val=-s.input_range, max_val=s.input_range,
            )
            self._task.timing.cfg_samp_clk_timing(
                s.sample_rate, sample_mode=AcquisitionType.FINITE, samps_per_chan=s.samples,
            )
            if s.convert_rate is not None:
                self._task.timing.ai_conv_rate = s.convert_rate
            self._reader = AnalogMultiChannelReader(self._task.in_stream)
        except nidaqmx.errors.DaqError as error:
            self._task.close()
            raise DaqError(f"configuring {channels} failed: {error}", device="daq",
                           check="the channel names and range in NI MAX") from None
        self._buffer = np.zeros((s.channels, s.samples))

    @property
    def time_offsets(self) -> np.ndarray:
        """Per-channel sampling delays from the board's actual convert rate, s."""
        if self.settings.convert_rate is None:
            return np.zeros(self.settings.channels)
        rate = float(self._task.timing.ai_conv_rate)
        if not np.isfinite(rate) or rate <= 0:
            raise ProtocolError(f"the board reports a convert rate of {rate!r} Hz", device="daq")
        return np.arange(self.settings.channels) / rate

    def acquire(self) -> np.ndarray:
        """Start, read all samples, stop; returns a copy, shape ``(channels, samples)``, V."""
        s = self.settings
        logger.debug("daq: acquire %d × %d at %g Hz", s.channels, s.samples, s.sample_rate)
        try:
            self._task.start()
            try:
                count = self._reader.read_many_sample(
                    self._buffer, number_of_samples_per_channel=s.samples,
                    timeout=s.duration + s.timeout,
                )
            finally:
                self._task.stop()
        except self._errors.DaqError as error:
            if getattr(error, "error_code", None) == _TIMEOUT_CODE:
                raise DaqTimeoutError(
                    f"the DAQ delivered no complete reading within {s.duration + s.timeout:g} s",
                    device="daq", check="the sample clock and trigger settings, the board's "
                    "connection (NI MAX self-test)",
                ) from None
            raise DaqError(f"acquisition failed: {error}", device="daq",
                           check="NI MAX self-test; the channel list and range") from None
        if count is not None and int(count) != s.samples:
            raise ProtocolError(f"the DAQ returned {count} samples per channel, not {s.samples}",
                                device="daq")
        data = self._buffer.copy()
        if not np.all(np.isfinite(data)):
            raise ProtocolError("the DAQ returned non-finite samples", device="daq")
        return data

    def describe(self) -> dict:
        """What the device is (for logs and calibration metadata).

        Returns
        -------
        dict
            Driver, channel list, sample rate (Hz), samples, input range (V) and convert
            rate (Hz).
        """
        return {"driver": "nidaqmx", "channels": self.channels,
                "sample_rate": self.settings.sample_rate, "samples": self.settings.samples,
                "input_range": self.settings.input_range,
                "convert_rate": self.settings.convert_rate}

    def close(self) -> None:
        """Release the DAQmx task; a failure is logged, never raised."""
        logger.info("daq: closing task")
        try:
            self._task.close()
        except Exception as error:  # closing must not raise
            logger.warning("daq: closing the task failed: %s", error)


@dataclass(frozen=True)
class WaveformModel:
    """The simulated receptor signal (volts, seconds, hertz).

    Channel ``k`` at time ``t`` (its own sample time, including multiplex skew) reads ::

        g_k · √2 (V_nom + Φ_k) · cos(2π f_d t) + o_k + d_k t + h cos(2π f_h t + ψ)
            + EMI(t) [motors on] + white noise,

    quantised to the ADC's steps and clipped to its range. ``Φ`` is the field model's image at
    the stage's pose; the sensor's current is taken as an RMS value, so the RMS image of the
    chain equals the model's image (times the gain ``g_k``). The source and the mains run
    continuously, so their phases at each acquisition follow from the clock.

    The white noise and the gains are the receptor-noise terms shared with the simulation's
    image noise (:data:`electrolocation.scenario.RECEPTOR_NOISE_TERMS`; defaults: the
    ``"rig"`` preset, through the rig configuration's ``[simulation]``), which
    :class:`electrolocation.noise.SensorNoise` applies to the image as this chain passes them
    on (``noise / √samples``, ``g_k Φ_k``). The DC offsets, drift, hum and interference are
    terms of the raw waveform only: the sine fit removes the DC terms, and hum and
    interference leak into the fit in ways only the waveform shows.

    Parameters
    ----------
    nominal_rms : float, default 0.625
        Obstacle-free receptor RMS, V ((I/m) × 10 kΩ for 1 mA over 16 receptors).
    drive_frequency : float, default 100
        Frequency ``f_d`` of the sensor's source, Hz.
    frequency_error : float, default 0
        Offset of the actual source frequency from ``drive_frequency``, Hz.
    gain_tolerance : float, default 0.01
        Standard deviation of the per-channel gains ``g_k`` around 1 (resistor tolerance; a
        shared receptor-noise term).
    offset_spread : float, default 0.01
        Standard deviation of the per-channel DC offsets ``o_k``, V (raw waveform only).
    drift_rate : float, default 1e-4
        Standard deviation of the per-channel DC drift rates ``d_k``, V/s (raw waveform only).
    noise : float, default 1e-4
        White noise per sample, V RMS (a shared receptor-noise term; the order of an M-series
        board's input noise on its ±5 V range; with the 153 µV steps it dithers the
        quantisation).
    hum : float, default 5e-4
        Mains hum amplitude ``h`` (common to all channels), V.
    mains_frequency : float, default 60
        Mains frequency ``f_h`` of the hum, Hz.
    emi : float, default 0.1
        Peak of the stepper-motor interference while the motors run, V.
    emi_rate : float, default 2000
        Step pulses per second.
    emi_ringing : float, default 3000
        Ringing frequency of each pulse, Hz (decay time 0.2 ms).
    latency : float, default 0.005
        Start-up time of a finite acquisition, s.
    """

    nominal_rms: float = _default(SimulationSection, "nominal_rms")
    drive_frequency: float = _default(SignalSection, "drive_frequency")
    frequency_error: float = _default(SimulationSection, "frequency_error")
    gain_tolerance: float = _default(SimulationSection, "gain_tolerance")
    offset_spread: float = _default(SimulationSection, "offset_spread")
    drift_rate: float = _default(SimulationSection, "drift_rate")
    noise: float = _default(SimulationSection, "noise")
    hum: float = _default(SimulationSection, "hum")
    mains_frequency: float = _default(SimulationSection, "mains_frequency")
    emi: float = _default(SimulationSection, "emi")
    emi_rate: float = _default(SimulationSection, "emi_rate")
    emi_ringing: float = _default(SimulationSection, "emi_ringing")
    latency: float = _default(SimulationSection, "latency")

    def __post_init__(self) -> None:
        for name in ("nominal_rms", "drive_frequency", "mains_frequency", "emi_rate",
                     "emi_ringing"):
            check_positive(name, getattr(self, name))
        for name in ("gain_tolerance", "offset_spread", "drift_rate", "noise", "hum", "emi",
                     "latency"):
            check_nonnegative(name, getattr(self, name))


class SimulatedDaq:
    """A simulated 16-channel DAQ reading the receptors of a sensor in a field model.

    Parameters
    ----------
    sensor : RingSensor
        The sensor (its receptor count must equal ``settings.channels``).
    model : FieldModel or None
        The world; None is obstacle-free water (for calibration).
    pose : callable returning array_like ``(3,)``
        The sensor's current world pose (x, y, θ) in m, m, rad — the stage's actual position.
    clock : Clock
        Acquisitions take ``latency + samples / sample_rate`` on it.
    hardware_rng : numpy.random.Generator
        Draws the fixed per-channel gains, offsets and drift rates once (the sensor's
        hardware: give the same seed to the calibration and the run).
    noise_rng : numpy.random.Generator
        Draws noise and interference at every acquisition.
    settings : AcquisitionSettings, optional
        Acquisition settings (default: those of one channel per receptor).
    waveform : WaveformModel, optional
        The signal chain (default ``WaveformModel()``).
    motors_on : callable returning bool, optional
        Whether the stepper motors are powered (adds their interference); default: never.
    faults : sequence of Fault, optional
        Injected ``daq`` faults (see :mod:`.faults`).
    """

    def __init__(self, sensor: RingSensor, model: FieldModel | None,
                 pose: Callable[[], Any], clock: Clock, *,
                 hardware_rng: np.random.Generator, noise_rng: np.random.Generator,
                 settings: AcquisitionSettings | None = None,
                 waveform: WaveformModel | None = None,
                 motors_on: Callable[[], bool] | None = None,
                 faults: Sequence[Fault] = ()) -> None:
        self.settings = settings or AcquisitionSettings(channels=sensor.receptors)
        if self.settings.channels != sensor.receptors:
            raise ParameterError("settings.channels", self.settings.channels,
                                 f"must equal the sensor's {sensor.receptors} receptors")
        self.sensor = sensor
        self.model = model
        self.waveform = waveform or WaveformModel()
        self._pose = pose
        self._clock = clock
        self._motors_on = motors_on or (lambda: False)
        self._rng = noise_rng
        m, w = self.settings.channels, self.waveform
        self.gains = 1.0 + w.gain_tolerance * hardware_rng.standard_normal(m)
        self.offsets = w.offset_spread * hardware_rng.standard_normal(m)
        self.drift = w.drift_rate * hardware_rng.standard_normal(m)
        self._hum_phase = float(hardware_rng.uniform(0.0, 2.0 * np.pi))
        self._faults = FaultSchedule("daq", faults)
        self._release = threading.Event()
        n = self.settings.samples
        self._ticks = np.arange(n) / self.settings.sample_rate
        self.time_offsets = self.settings.time_offsets
        # the stepper interference: each pulse rings as a damped resonator
        fs = self.settings.sample_rate
        r = np.exp(-1.0 / (2e-4 * fs))
        theta = 2.0 * np.pi * w.emi_ringing / fs
        self._emi_a = [1.0, -2.0 * r * np.cos(theta), r * r]
        self.acquisitions = 0

    def receptor_rms(self) -> np.ndarray:
        """The noiseless receptor RMS values at the current pose, V, shape ``(m,)``."""
        w = self.waveform
        image = 0.0
        if self.model is not None:
            image = self.model.image(self.sensor, np.asarray(self._pose(), dtype=float))
        return self.gains * (w.nominal_rms + image)

    def acquire(self) -> np.ndarray:
        """Synthesise one reading, shape ``(channels, samples)``, V."""
        fault = self._faults.next()
        s, w = self.settings, self.waveform
        if fault == "hang":
            self._release.wait()
        if fault == "interrupt":
            raise KeyboardInterrupt
        if fault == "timeout":
            self._clock.sleep(s.duration + s.timeout)
            raise DaqTimeoutError(
                f"the DAQ delivered no complete reading within {s.duration + s.timeout:g} s "
                "(simulated)", device="daq",
                check="the sample clock and trigger settings, the board's connection",
            )
        self._clock.sleep(w.latency)
        start = self._clock.now()
        times = start + self._ticks[None, :] + self.time_offsets[:, None]  # (m, N)
        rms = self.receptor_rms()
        if fault == "clip":
            rms = rms * (1.5 * s.input_range / (np.sqrt(2.0) * rms.max()))
        frequency = w.drive_frequency + w.frequency_error
        x = np.sqrt(2.0) * rms[:, None] * np.cos(2.0 * np.pi * frequency * times)
        x += self.offsets[:, None] + self.drift[:, None] * times
        x += w.hum * np.cos(2.0 * np.pi * w.mains_frequency * times + self._hum_phase)
        if w.noise:
            x += w.noise * self._rng.standard_normal(x.shape)
        motors = bool(self._motors_on())
        if motors and w.emi:
            x += self._interference(x.shape)
        lsb = s.lsb
        x = np.clip(np.round(x / lsb) * lsb, -s.input_range, s.input_range - lsb)
        self._clock.sleep(s.duration)
        self.acquisitions += 1
        logger.debug("daq(sim): acquisition %d at t=%.4f s, motors %s", self.acquisitions,
                     start, "on" if motors else "off")
        return x

    def _interference(self, shape: tuple[int, int]) -> np.ndarray:
        from scipy.signal import lfilter

        m, n = shape
        w = self.waveform
        period = max(1, round(self.settings.sample_rate / w.emi_rate))
        pulses = np.zeros(n)
        first = int(self._rng.integers(0, period))
        pulses[first::period] = self._rng.choice([-1.0, 1.0], size=pulses[first::period].size)
        ringing = lfilter([1.0], self._emi_a, pulses)
        peak = np.max(np.abs(ringing)) or 1.0
        coupling = self._rng.uniform(0.5, 1.0, size=(m, 1))
        return w.emi * coupling * ringing[None, :] / peak

    def describe(self) -> dict:
        """What the device is (for logs and calibration metadata).

        Returns
        -------
        dict
            Driver, channels, sample rate (Hz), samples, input range (V), convert rate (Hz)
            and the simulated world.
        """
        return {"driver": "simulated", "channels": self.settings.channels,
                "sample_rate": self.settings.sample_rate, "samples": self.settings.samples,
                "input_range": self.settings.input_range,
                "convert_rate": self.settings.convert_rate,
                "world": "obstacle-free water" if self.model is None
                else type(self.model).__name__}

    def close(self) -> None:
        """Release the device (and an acquisition held by an injected ``hang`` fault)."""
        self._release.set()
