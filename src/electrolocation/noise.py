"""Sensor noise of the electric images: one model for the simulation, seeded, off by default.

A reading of receptor ``k`` of trajectory ``n`` at its ``j``-th reading (time ``t = j·period``)
is ::

    Φ̃_k = q(g_k Φ_k + o_k + d_k t + ε_k),    ε_k ~ N(0, σ²),  σ = noise / √samples,

with per-receptor gains ``g_k = 1 + gain_tolerance·N(0, 1)``, offsets ``o_k =
offset_spread·N(0, 1)`` and drift rates ``d_k = drift_rate·N(0, 1)`` drawn once per trajectory
(the sensor's hardware), white noise drawn at every reading, and ``q`` rounding to multiples of
``quantum`` (none when 0).

One definition with the simulated DAQ. ``noise`` and ``gain_tolerance`` are the receptor-noise
terms of :data:`electrolocation.scenario.RECEPTOR_NOISE_TERMS`, which the scenario's
``[sensor.noise]`` and the rig's ``[simulation]`` (the simulated DAQ,
:class:`electrolocation.hardware.daq.WaveformModel`) both declare from that table: same names,
meaning, units and constraint, with two named presets for the defaults — ``"simulation"`` (off)
and ``"rig"`` (0.1 mV per sample, 1 % gains). The DAQ adds them to the raw waveform; here they
act on the image as the DAQ's chain passes them on: the white noise is given, like the DAQ's,
as volts RMS **per sample** of the raw receptor waveform, and the chain's sine fit over
``samples`` samples per reading (781 by default) turns it into an RMS amplitude with standard
deviation :func:`image_noise` ``= noise / √samples`` (a least-squares amplitude from ``N``
samples of a sinusoid has variance ``2σ²/N``, and the RMS is the amplitude over √2); the gains
multiply the whole receptor signal on the DAQ and the calibration's ``V_nom`` carries the same
gains, so the image is ``g_k Φ_k``. So ``noise = 1e-3`` (1 mV per sample, the issue's "ten
times today's limit") is an image noise of 36 µV per receptor.

The other terms are not shared. ``offset_spread``, ``drift_rate`` and ``quantum`` here act on
the image (what is left of offsets after calibration, their drift, rounding of the image); the
DAQ's terms of the same names are DC offsets and drift of the raw waveform, which the sine fit
removes, and its quantisation is the ADC's step (``[daq] range``, ``resolution_bits``), dithered
by the noise; mains hum and motor interference exist only on the DAQ (docs/estimation.md).

Every draw comes from a generator of its own per trajectory, spawned from ``seed``: a
trajectory's noise is the same whichever others are stepped with it, so estimators compared on
one seed see identical data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_int_at_least, check_nonnegative, check_positive
from .errors import ParameterError
from .scenario import SensorNoiseSection

__all__ = ["NoiseSource", "SensorNoise", "image_noise"]


def _default(name: str) -> object:
    """The default of ``[sensor.noise] name``: the scenario section is where it is written."""
    return SensorNoiseSection.model_fields[name].default


def image_noise(noise: float, samples: int) -> float:
    """White noise of one image value from white noise per sample: ``noise / √samples``.

    The one rule for the simulation (:attr:`SensorNoise.image_noise`) and for the filters on
    the simulated rig (told the noise of its DAQ's ``[simulation] noise`` over ``[daq]
    samples``). The rig's chain drops the low-pass filter's transient before the fit (40 of
    781 samples), so its image noise is about 2 % above this.

    Parameters
    ----------
    noise : float
        White noise per sample of the raw receptor waveform, V RMS.
    samples : int
        Samples per reading the chain's sine fit averages over.

    Returns
    -------
    float
        V RMS per image value.
    """
    noise = check_nonnegative("noise", noise)
    samples = check_int_at_least("samples", samples, 1)
    return float(noise / np.sqrt(samples))


@dataclass(frozen=True)
class SensorNoise:
    """Parameters of the image noise (see the module notes); the defaults: no noise.

    The defaults are those of the scenario's ``[sensor.noise]``
    (:class:`electrolocation.scenario.SensorNoiseSection`, the shared terms at their
    ``"simulation"`` preset).

    Parameters
    ----------
    noise : float, default 0
        White noise per sample of the raw waveform, V RMS (a shared term).
    samples : int, default 781
        Samples per reading the chain averages over (the rig's 5 cycles at 15.625 kHz).
    gain_tolerance : float, default 0
        Standard deviation of the per-receptor gains around 1, dimensionless (a shared term).
    offset_spread : float, default 0
        Standard deviation of the per-receptor image offsets, V.
    drift_rate : float, default 0
        Standard deviation of the per-receptor drift rates, V/s.
    quantum : float, default 0
        Quantisation step of the image, V (0: none).
    seed : int, default 0
        Seed of every draw.
    """

    noise: float = _default("noise")
    samples: int = _default("samples")
    gain_tolerance: float = _default("gain_tolerance")
    offset_spread: float = _default("offset_spread")
    drift_rate: float = _default("drift_rate")
    quantum: float = _default("quantum")
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("noise", "gain_tolerance", "offset_spread", "drift_rate", "quantum"):
            object.__setattr__(self, name, check_nonnegative(name, getattr(self, name)))
        check_int_at_least("samples", self.samples, 1)
        check_int_at_least("seed", self.seed, 0)

    @property
    def enabled(self) -> bool:
        """Whether any term is non-zero."""
        return any((self.noise, self.gain_tolerance, self.offset_spread, self.drift_rate,
                    self.quantum))

    @property
    def image_noise(self) -> float:
        """White noise of one image value, :func:`image_noise` ``(noise, samples)``, V RMS."""
        return image_noise(self.noise, self.samples)

    def source(self, count: int, receptors: int, period: float) -> NoiseSource:
        """A stateful source for ``count`` trajectories read every ``period`` seconds.

        Parameters
        ----------
        count : int
            Number of trajectories ``N``.
        receptors : int
            Receptors per image ``m``.
        period : float
            Time between readings, s (for the drift).

        Returns
        -------
        NoiseSource
        """
        return NoiseSource(self, count, receptors, period)


class NoiseSource:
    """Applies a :class:`SensorNoise` to the images of ``N`` trajectories, reading by reading.

    Parameters
    ----------
    noise : SensorNoise
        The parameters.
    count : int
        Number of trajectories ``N``.
    receptors : int
        Receptors per image ``m``.
    period : float
        Time between readings of one trajectory, s.
    """

    def __init__(self, noise: SensorNoise, count: int, receptors: int, period: float) -> None:
        if not isinstance(noise, SensorNoise):
            raise ParameterError("noise", type(noise).__name__, "must be a SensorNoise")
        self.parameters = noise
        self.count = check_int_at_least("count", count, 1)
        self.receptors = check_int_at_least("receptors", receptors, 1)
        self.period = check_positive("period", period)
        self.reset()

    def reset(self) -> None:
        """Draw the hardware terms afresh from the seed and restart the clocks."""
        p = self.parameters
        children = np.random.SeedSequence(p.seed).spawn(self.count)
        self._rngs = [np.random.default_rng(child) for child in children]
        m = self.receptors
        hardware = np.array([rng.standard_normal((3, m)) for rng in self._rngs])  # (N, 3, m)
        self.gains = 1.0 + p.gain_tolerance * hardware[:, 0]
        self.offsets = p.offset_spread * hardware[:, 1]
        self.drift = p.drift_rate * hardware[:, 2]
        self.readings = np.zeros(self.count, dtype=int)

    def apply(self, images: np.ndarray, index: np.ndarray) -> np.ndarray:
        """Noisy copies of the images of the trajectories ``index`` (one reading each).

        Parameters
        ----------
        images : ndarray, shape ``(K, m)``
            Noise-free images, V.
        index : ndarray of int, shape ``(K,)``
            Which trajectories they belong to (into ``0 … N − 1``).

        Returns
        -------
        ndarray, shape ``(K, m)``
            The readings, V.
        """
        images = np.asarray(images, dtype=float)
        index = np.asarray(index)
        if images.ndim != 2 or images.shape != (index.size, self.receptors):
            raise ParameterError("images", f"array of shape {images.shape}",
                                 f"must have shape ({index.size}, {self.receptors})")
        if index.size and (index.min() < 0 or index.max() >= self.count):
            raise ParameterError("index", index.tolist(), f"must lie in 0 … {self.count - 1}")
        p = self.parameters
        times = self.readings[index] * self.period
        out = (self.gains[index] * images + self.offsets[index]
               + self.drift[index] * times[:, None])
        if p.noise:
            sigma = p.image_noise
            out += sigma * np.array([self._rngs[i].standard_normal(self.receptors)
                                     for i in index]).reshape(out.shape)
        if p.quantum:
            out = np.round(out / p.quantum) * p.quantum
        self.readings[index] += 1
        return out
