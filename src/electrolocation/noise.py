"""Sensor noise of the electric images: one model for the simulation, seeded, off by default.

A reading of receptor ``k`` of trajectory ``n`` at its ``j``-th reading (time ``t = j·period``)
is ::

    Φ̃_k = q(g_k Φ_k + o_k + d_k t + ε_k),    ε_k ~ N(0, σ²),  σ = noise / √samples,

with per-receptor gains ``g_k = 1 + gain_tolerance·N(0, 1)``, offsets ``o_k =
offset_spread·N(0, 1)`` and drift rates ``d_k = drift_rate·N(0, 1)`` drawn once per trajectory
(the sensor's hardware), white noise drawn at every reading, and ``q`` rounding to multiples of
``quantum`` (none when 0).

The white noise is given, like the simulated DAQ's (:class:`electrolocation.hardware.daq.
WaveformModel`), as volts RMS **per sample** of the raw receptor waveform: the rig's chain fits
a sine to ``samples`` samples per reading (781 by default), and the RMS amplitude of that fit
has standard deviation ``noise / √samples`` (a least-squares amplitude from ``N`` samples of a
sinusoid has variance ``2σ²/N``, and the RMS is the amplitude over √2). So ``noise = 1e-3``
(1 mV per sample, the issue's "ten times today's limit") is an image noise of 36 µV per
receptor. The parameter names are the DAQ's; the defaults are zero (no noise), since the
simulation is noise-free unless asked. Unlike the DAQ's DC ``offset_spread`` and
``drift_rate``, which the sine fit removes, here the offsets and drift are on the image itself
(what is left of them after calibration).

Every draw comes from a generator of its own per trajectory, spawned from ``seed``: a
trajectory's noise is the same whichever others are stepped with it, so estimators compared on
one seed see identical data.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import check_int_at_least, check_nonnegative, check_positive
from .errors import ParameterError

__all__ = ["NoiseSource", "SensorNoise"]


@dataclass(frozen=True)
class SensorNoise:
    """Parameters of the image noise (see the module notes); all zero: no noise.

    Parameters
    ----------
    noise : float, default 0
        White noise per sample of the raw waveform, V RMS.
    samples : int, default 781
        Samples per reading the chain averages over (the rig's 5 cycles at 15.625 kHz).
    gain_tolerance : float, default 0
        Standard deviation of the per-receptor gains around 1 (dimensionless).
    offset_spread : float, default 0
        Standard deviation of the per-receptor image offsets, V.
    drift_rate : float, default 0
        Standard deviation of the per-receptor drift rates, V/s.
    quantum : float, default 0
        Quantisation step of the image, V (0: none).
    seed : int, default 0
        Seed of every draw.
    """

    noise: float = 0.0
    samples: int = 781
    gain_tolerance: float = 0.0
    offset_spread: float = 0.0
    drift_rate: float = 0.0
    quantum: float = 0.0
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
        """White noise of one image value, ``noise / √samples``, V RMS."""
        return self.noise / np.sqrt(self.samples)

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
