"""The signal chain of §5.3: filter → fit → RMS → image, with quality flags.

:class:`SignalChain` composes :mod:`.filtering`, :mod:`.sinefit` and :mod:`.calibration` for
one reading or a batch, shape ``(..., m, N)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..._validation import as_finite_array, check_choice, check_int_at_least, check_positive
from ...errors import ParameterError
from .calibration import Calibration, Quality, Reading
from .filtering import lowpass, lowpass_coefficients, lowpass_response, settling_samples
from .sinefit import SineFit, _wrap, fit_sine

__all__ = ["FITS", "SignalChain"]

#: Valid ``fit`` choices of :class:`SignalChain`.
FITS = ("three", "four")


@dataclass(frozen=True)
class SignalChain:
    """Filter → fit → RMS → image, with quality flags (§5.3).

    Parameters
    ----------
    sample_rate : float
        Samples per second per channel, Hz (15.625 kHz on the rig).
    samples : int
        Samples per channel per reading (781 on the rig: 5 cycles at 100 Hz).
    drive_frequency : float, default 100
        Source frequency, Hz.
    cutoff : float or None, default 500
        Low-pass cut-off, Hz; None skips the filter.
    settle : float, default 8
        Filter time constants dropped at the start of each record.
    fit : {"three", "four"}, default "three"
        Three-parameter fit at ``drive_frequency`` (the least-squares optimum when the drive
        is known, docs/physics.md) or four-parameter fit started there (also checks the
        frequency; about twice the cost).
    time_offsets : array_like, shape ``(m,)``, optional
        Per-channel sampling delays of a multiplexed board, s.
    input_range : (float, float), default (-5, 5)
        The ADC range, V, for the clipping flag.
    resolution_bits : int, default 16
        ADC resolution; a sample within 1.5 LSB of a rail counts as clipped.
    max_residual : float, default 0.005
        ``residual`` flag when residual RMS / sine RMS exceeds it.
    frequency_tolerance : float, default 1
        ``frequency`` flag when the four-parameter frequency is further than this from the
        drive (Hz).
    compensate : bool, default True
        Divide the amplitude by the filter's gain at the fitted frequency (and remove its phase).
    """

    sample_rate: float
    samples: int
    drive_frequency: float = 100.0
    cutoff: float | None = 500.0
    settle: float = 8.0
    fit: str = "three"
    time_offsets: np.ndarray | None = None
    input_range: tuple[float, float] = (-5.0, 5.0)
    resolution_bits: int = 16
    max_residual: float = 0.005
    frequency_tolerance: float = 1.0
    compensate: bool = True
    _skip: int = field(init=False, repr=False, default=0)
    _pinv: np.ndarray = field(init=False, repr=False, default=None)  # type: ignore[assignment]
    _basis: np.ndarray = field(init=False, repr=False, default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        fs = check_positive("sample_rate", self.sample_rate)
        object.__setattr__(self, "sample_rate", fs)
        check_int_at_least("samples", self.samples, 8)
        check_positive("drive_frequency", self.drive_frequency)
        check_choice("fit", self.fit, FITS)
        check_positive("max_residual", self.max_residual)
        check_positive("frequency_tolerance", self.frequency_tolerance)
        lo, hi = (float(v) for v in self.input_range)
        if not lo < hi:
            raise ParameterError("input_range", self.input_range, "must be (low, high), low < high")
        skip = 0
        if self.cutoff is not None:
            lowpass_coefficients(fs, self.cutoff)
            skip = settling_samples(fs, self.cutoff, self.settle)
        if self.samples - skip < 8:
            raise ParameterError("samples", self.samples,
                                 f"leaves fewer than 8 samples after dropping {skip}")
        if self.time_offsets is not None:
            object.__setattr__(self, "time_offsets",
                               as_finite_array("time_offsets", self.time_offsets))
        object.__setattr__(self, "_skip", skip)
        # the three-parameter fit at the drive frequency is one matrix product: precompute it
        n = self.samples - skip
        t = (skip + np.arange(n)) / fs
        centre = float(t[n // 2])
        w = 2.0 * np.pi * self.drive_frequency
        basis = np.stack([np.cos(w * (t - centre)), np.sin(w * (t - centre)), np.ones(n)], axis=1)
        object.__setattr__(self, "_basis", basis)
        object.__setattr__(self, "_pinv", np.ascontiguousarray(np.linalg.pinv(basis).T))

    @property
    def kept(self) -> int:
        """Samples per channel that enter the fit (after the transient is dropped)."""
        return self.samples - self._skip

    @property
    def skipped(self) -> int:
        """Samples per channel dropped before the fit (the filter's transient)."""
        return self._skip

    @property
    def lsb(self) -> float:
        """One ADC step, V."""
        lo, hi = self.input_range
        return (hi - lo) / 2**self.resolution_bits

    def metadata(self) -> dict[str, Any]:
        """The settings a calibration must match (see :attr:`Calibration.MATCHED`)."""
        return {"sample_rate": self.sample_rate, "samples": self.samples,
                "drive_frequency": self.drive_frequency, "cutoff": self.cutoff,
                "fit": self.fit, "compensate": self.compensate}

    def _check(self, samples: np.ndarray) -> np.ndarray:
        x = np.asarray(samples, dtype=float)
        if x.ndim < 2 or x.shape[-1] != self.samples:
            raise ParameterError("samples", f"array of shape {x.shape}",
                                 f"must be (..., channels, {self.samples})")
        if self.time_offsets is not None and self.time_offsets.shape != x.shape[-2:-1]:
            raise ParameterError("samples", f"array of shape {x.shape}",
                                 f"has {x.shape[-2]} channels but time_offsets has "
                                 f"{self.time_offsets.shape[0]}")
        if not np.all(np.isfinite(x)):
            raise ParameterError("samples", f"array of shape {x.shape}",
                                 "contains NaN or infinite values")
        return x

    def measure(self, samples: np.ndarray) -> Reading:
        """Filter and fit one reading (or a batch), shape ``(..., m, N)``; no image yet.

        Parameters
        ----------
        samples : array_like, shape ``(..., m, N)``
            Raw samples per channel, V (``N`` is the chain's ``samples``).

        Returns
        -------
        Reading
            RMS, fit and quality flags per channel, shape ``(..., m)``; ``image`` is None.

        Raises
        ------
        ParameterError
            If the shape is wrong or a sample is not finite.
        """
        x = self._check(samples)
        lo, hi = self.input_range
        margin = 1.5 * self.lsb
        clipped = np.any((x >= hi - margin) | (x <= lo + margin), axis=-1)
        filtered = x if self.cutoff is None else lowpass(x, self.sample_rate, self.cutoff)
        kept = filtered[..., self._skip:]
        start = self._skip / self.sample_rate
        if self.fit == "three":
            fit = self._fit_drive(kept)
        else:
            fit = fit_sine(kept, self.sample_rate, None, time_offsets=self.time_offsets,
                           start_time=start, initial_frequency=self.drive_frequency)
        if self.compensate and self.cutoff is not None:
            response = lowpass_response(fit.frequency, self.sample_rate, self.cutoff)
            gain = np.abs(response)
            fit = replace(fit, amplitude=fit.amplitude / gain, rms=fit.rms / gain,
                          phase=_wrap(fit.phase - np.angle(response)))
        rms = fit.rms
        with np.errstate(divide="ignore", invalid="ignore"):
            relative = np.where(rms > 0, fit.residual_rms / np.where(rms > 0, rms, 1.0), np.inf)
        frequency = (~fit.converged) | (
            np.abs(fit.frequency - self.drive_frequency) > self.frequency_tolerance
        )
        quality = Quality(clipped=clipped, residual=relative > self.max_residual,
                          frequency=frequency)
        return Reading(rms=rms, fit=fit, quality=quality)

    def _fit_drive(self, kept: np.ndarray) -> SineFit:
        """Three-parameter fit at the drive frequency with the precomputed pseudo-inverse."""
        batch = kept.shape[:-1]
        flat = kept.reshape(-1, kept.shape[-1])
        coeffs = flat @ self._pinv
        residual = flat - coeffs @ self._basis.T
        a, b, c = coeffs[:, 0], coeffs[:, 1], coeffs[:, 2]
        amplitude = np.hypot(a, b)
        w = 2.0 * np.pi * self.drive_frequency
        n = self.kept
        centre = (self._skip + n // 2) / self.sample_rate
        phi = np.arctan2(-b, a) - w * centre
        if self.time_offsets is not None:
            phi = (phi.reshape(*batch) - w * self.time_offsets).reshape(-1)
        return SineFit(
            amplitude=amplitude.reshape(batch),
            phase=_wrap(phi).reshape(batch),
            offset=c.reshape(batch),
            frequency=np.full(batch, self.drive_frequency),
            rms=(amplitude / np.sqrt(2.0)).reshape(batch),
            residual_rms=np.sqrt(np.einsum("ij,ij->i", residual, residual) / n).reshape(batch),
            converged=np.ones(batch, dtype=bool),
        )

    def process(self, samples: np.ndarray, calibration: Calibration) -> Reading:
        """:meth:`measure`, then the image ``Φ = V_pert − V_nom`` against ``calibration``.

        Parameters
        ----------
        samples : array_like, shape ``(..., m, N)``
            Raw samples per channel, V.
        calibration : Calibration
            The nominal receptor values ``V_nom``.

        Returns
        -------
        Reading
            The reading with its ``image``, V, shape ``(..., m)``.
        """
        reading = self.measure(samples)
        return replace(reading, image=calibration.image(reading.rms))
