"""The rig's signal chain (§5.3): low-pass, sine fit, RMS, nominal subtraction, quality flags.

Every receptor sees a sinusoid at the drive frequency (100 Hz on the rig). One reading is a
block of samples per channel, shape ``(..., m, N)`` (channels before samples; any leading batch
dimensions). The chain, vectorised over channels and batches:

1. :func:`lowpass` — first-order digital low-pass (bilinear transform of ``1/(1 + s/ω_c)``,
   cut-off 500 Hz by default). Its start-up transient is handled twice: the filter state starts
   in the steady state of the first sample (no step from zero), and the first
   ``settle`` time constants of output are dropped before the fit (:func:`settling_samples`).
2. :func:`fit_sine` — IEEE Std 1057 sine fits: the three-parameter least-squares fit when the
   frequency is known (linear, the optimum for white noise) and the four-parameter fit when it
   is not (Gauss–Newton on the frequency, iterated to convergence, with a convergence flag).
   Multiplexed boards sample channel ``k`` a little later than channel 0; per-channel time
   offsets turn into phase corrections (an offset does not change the amplitude).
3. The DC term is dropped (it drifts, §5.3.2) and the RMS of the zero-mean fitted sine,
   ``A/√2``, is the receptor's quasistatic-like value; with ``compensate`` the filter's gain at
   the fitted frequency is divided out, so amplitudes are those at the receptor.
4. The image ``Φ = V_pert − V_nom`` subtracts a nominal (obstacle-free) :class:`Calibration`.
5. :class:`Quality` flags per channel: ``clipped`` (a sample at the ADC rails), ``residual``
   (residual RMS too large relative to the sine's RMS: noise, EMI, a loose electrode),
   ``frequency`` (four-parameter fit away from the drive frequency, or not converged).

Conventions: the fitted sine is ``A cos(2π f t + φ) + c`` with ``t`` in seconds from the first
sample of channel 0 and each channel at its own sample times ``t_n + τ_k``. Volts, seconds,
hertz, radians throughout. Nothing here does I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .._validation import (
    as_finite_array,
    check_choice,
    check_int_at_least,
    check_nonnegative,
    check_positive,
)
from ..errors import CalibrationError, ParameterError

__all__ = [
    "FITS",
    "QUALITY_FLAGS",
    "Calibration",
    "Quality",
    "Reading",
    "SignalChain",
    "SineFit",
    "amplitude_crb",
    "fit_sine",
    "lowpass",
    "lowpass_coefficients",
    "lowpass_response",
    "settling_samples",
]

#: Valid ``fit`` choices of :class:`SignalChain`.
FITS = ("three", "four")

#: Names of the per-channel quality flags, in order.
QUALITY_FLAGS = ("clipped", "residual", "frequency")


# --- low-pass -----------------------------------------------------------------------------


def lowpass_coefficients(sample_rate: float, cutoff: float) -> tuple[float, float, float]:
    """``(b0, b1, a1)`` of the first-order low-pass ``(b0 + b1 z⁻¹) / (1 + a1 z⁻¹)``.

    The bilinear transform of ``1 / (1 + s/ω_c)`` with the cut-off pre-warped, so the gain is
    exactly ``1/√2`` at ``cutoff`` (Hz) and 0 at the Nyquist frequency.
    """
    sample_rate = check_positive("sample_rate", sample_rate)
    cutoff = check_positive("cutoff", cutoff)
    if cutoff >= sample_rate / 2:
        raise ParameterError("cutoff", cutoff, f"must be below Nyquist ({sample_rate / 2:g} Hz)")
    k = math.tan(math.pi * cutoff / sample_rate)
    b0 = k / (1.0 + k)
    return b0, b0, (k - 1.0) / (k + 1.0)


def lowpass_response(frequency: np.ndarray | float, sample_rate: float,
                     cutoff: float) -> np.ndarray:
    """Complex frequency response of :func:`lowpass` at ``frequency`` (Hz), any shape."""
    b0, b1, a1 = lowpass_coefficients(sample_rate, cutoff)
    z = np.exp(-2j * np.pi * np.asarray(frequency, dtype=float) / sample_rate)
    return (b0 + b1 * z) / (1.0 + a1 * z)


def settling_samples(sample_rate: float, cutoff: float, time_constants: float = 5.0) -> int:
    """Samples spanning ``time_constants`` filter time constants ``1/(2π f_c)`` (rounded up)."""
    time_constants = check_nonnegative("time_constants", time_constants)
    tau = 1.0 / (2.0 * np.pi * check_positive("cutoff", cutoff))
    return math.ceil(time_constants * tau * check_positive("sample_rate", sample_rate) - 1e-9)


def lowpass(samples: np.ndarray, sample_rate: float, cutoff: float = 500.0,
            axis: int = -1) -> np.ndarray:
    """First-order low-pass along ``axis``, starting in the steady state of the first sample.

    Parameters
    ----------
    samples : array_like, shape ``(..., N)`` (any axis)
        Voltages, V.
    sample_rate : float
        Samples per second per channel, Hz.
    cutoff : float, default 500
        −3 dB frequency, Hz.
    axis : int, default -1
        The time axis.

    Returns
    -------
    numpy.ndarray, same shape
        Filtered voltages. The first :func:`settling_samples` outputs still carry what is left
        of the start-up transient of an AC input; :class:`SignalChain` drops them.
    """
    from scipy.signal import lfilter

    x = np.asarray(samples, dtype=float)
    b0, b1, a1 = lowpass_coefficients(sample_rate, cutoff)
    first = np.take(x, [0], axis=axis)
    # direct-form-II-transposed state that makes a constant input pass unchanged
    zi = (1.0 - b0) * first
    y, _ = lfilter([b0, b1], [1.0, a1], x, axis=axis, zi=zi)
    return y


# --- sine fits ------------------------------------------------------------------------------


@dataclass(frozen=True)
class SineFit:
    """Result of :func:`fit_sine`: ``A cos(2π f t + φ) + c`` per batch element.

    All attributes have the batch shape of the samples (the time axis removed).

    Attributes
    ----------
    amplitude : ndarray, V
        Peak amplitude ``A ≥ 0``.
    phase : ndarray, rad
        ``φ`` in (−π, π], for ``t`` from the first sample of channel 0.
    offset : ndarray, V
        The DC term ``c`` (dropped by the chain).
    frequency : ndarray, Hz
    rms : ndarray, V
        RMS of the zero-mean fitted sine, ``A/√2``.
    residual_rms : ndarray, V
        RMS of data minus fitted sine (with offset).
    converged : ndarray of bool
        Four-parameter fit: the frequency step fell below the tolerance. Always true for the
        three-parameter fit.
    iterations : int
        Gauss–Newton iterations used (0 for the three-parameter fit).
    """

    amplitude: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    frequency: np.ndarray
    rms: np.ndarray
    residual_rms: np.ndarray
    converged: np.ndarray
    iterations: int = 0

    def evaluate(self, times: np.ndarray, *, offset: bool = True) -> np.ndarray:
        """The fitted sines at ``times`` (s), shape ``(..., T)`` against batch ``(...)``."""
        times = np.asarray(times, dtype=float)
        phase = 2.0 * np.pi * self.frequency[..., None] * times + self.phase[..., None]
        value = self.amplitude[..., None] * np.cos(phase)
        return value + self.offset[..., None] if offset else value


def _wrap(angle: np.ndarray) -> np.ndarray:
    wrapped = np.mod(angle + np.pi, 2.0 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)


def _three_parameter(x: np.ndarray, tau: np.ndarray,
                     omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``(a, b, c)`` of ``a cos(ω τ) + b sin(ω τ) + c`` and the fitted model.

    ``x`` is ``(B, N)``; ``omega`` has one value (shared design matrix) or ``B`` values.
    """
    if omega.size == 1 or np.all(omega == omega.flat[0]):
        w = float(omega.flat[0])
        design = np.stack([np.cos(w * tau), np.sin(w * tau), np.ones_like(tau)], axis=1)
        coeffs = x @ np.linalg.pinv(design).T
        return coeffs, coeffs @ design.T
    phase = omega[:, None] * tau[None, :]
    design = np.stack([np.cos(phase), np.sin(phase), np.ones_like(phase)], axis=1)  # (B,3,N)
    gram = np.matmul(design, design.transpose(0, 2, 1))
    rhs = np.matmul(design, x[:, :, None])
    coeffs = np.linalg.solve(gram, rhs)[..., 0]
    return coeffs, np.matmul(coeffs[:, None, :], design)[:, 0, :]


def _peak_frequency(x: np.ndarray, sample_rate: float) -> np.ndarray:
    """Interpolated DFT peak (Hann window, zero-padded, DC excluded) per row of ``x``, Hz."""
    n = x.shape[-1]
    size = 1 << (4 * n - 1).bit_length()
    window = np.hanning(n)
    spectrum = np.abs(np.fft.rfft((x - x.mean(axis=-1, keepdims=True)) * window, size, axis=-1))
    lowest = max(1, int(np.ceil(size / n)))  # skip the DC lobe
    k = np.argmax(spectrum[:, lowest:-1], axis=-1) + lowest
    rows = np.arange(x.shape[0])
    left, mid, right = (np.log(spectrum[rows, j] + 1e-300) for j in (k - 1, k, k + 1))
    denominator = left - 2.0 * mid + right
    shift = np.where(denominator != 0.0, 0.5 * (left - right) / denominator, 0.0)
    return (k + shift) * sample_rate / size


def fit_sine(
    samples: np.ndarray,
    sample_rate: float,
    frequency: float | None = None,
    axis: int = -1,
    *,
    time_offsets: np.ndarray | float | None = None,
    start_time: float = 0.0,
    initial_frequency: np.ndarray | float | None = None,
    max_iterations: int = 30,
    tolerance: float = 1e-10,
) -> SineFit:
    """IEEE Std 1057 sine fit along ``axis``: three-parameter if ``frequency`` is given.

    Parameters
    ----------
    samples : array_like, shape ``(..., N)`` (time along ``axis``)
        Voltages, V; at least 4 samples.
    sample_rate : float
        Samples per second per channel, Hz.
    frequency : float, optional
        Known frequency (Hz): the three-parameter linear least-squares fit. Without it, the
        four-parameter fit estimates the frequency as well.
    axis : int, default -1
        The time axis.
    time_offsets : array_like, optional
        Per-element sampling delays ``τ`` (s), broadcastable to the batch shape, e.g. shape
        ``(m,)`` for samples ``(m, N)`` on a multiplexed board (channel ``k`` at
        ``k / convert_rate``). Phases are corrected for them; amplitudes do not depend on them.
    start_time : float, default 0
        Time of the first given sample (s), when leading samples were dropped.
    initial_frequency : float or array_like, optional
        Starting frequency of the four-parameter iteration (Hz), scalar or per element;
        default: the interpolated peak of the windowed DFT.
    max_iterations : int, default 30
        Four-parameter iteration limit.
    tolerance : float, default 1e-10
        Convergence when the relative frequency step ``|Δf| / f`` falls below it.

    Returns
    -------
    SineFit
        Attributes of the batch shape.
    """
    x = np.moveaxis(as_finite_array("samples", samples), axis, -1)
    sample_rate = check_positive("sample_rate", sample_rate)
    check_int_at_least("max_iterations", max_iterations, 1)
    check_positive("tolerance", tolerance)
    batch, n = x.shape[:-1], x.shape[-1]
    if n < 4:
        raise ParameterError("samples", f"array of shape {x.shape}", "needs at least 4 samples")
    flat = x.reshape(-1, n)
    count = flat.shape[0]
    t = start_time + np.arange(n) / sample_rate
    centre = float(t[n // 2])
    tau = t - centre  # centred time keeps the four-parameter normal equations well conditioned
    iterations = 0
    if frequency is not None:
        omega = np.full(count, 2.0 * np.pi * check_positive("frequency", frequency))
        converged = np.ones(count, dtype=bool)
        coeffs, model = _three_parameter(flat, tau, omega[:1])
    else:
        if initial_frequency is None:
            f0 = _peak_frequency(flat, sample_rate)
        else:
            f0 = np.broadcast_to(
                as_finite_array("initial_frequency", initial_frequency), batch
            ).reshape(-1)
        omega = 2.0 * np.pi * np.array(f0, dtype=float)
        coeffs, _ = _three_parameter(flat, tau, omega)
        converged = np.zeros(count, dtype=bool)
        for iterations in range(1, max_iterations + 1):  # noqa: B007 - reported below
            phase = omega[:, None] * tau[None, :]
            cos, sin = np.cos(phase), np.sin(phase)
            slope = tau * (coeffs[:, 1:2] * cos - coeffs[:, 0:1] * sin)
            design = np.stack([cos, sin, np.ones_like(cos), slope], axis=1)  # (B, 4, N)
            gram = np.matmul(design, design.transpose(0, 2, 1))
            rhs = np.matmul(design, flat[:, :, None])
            try:
                solution = np.linalg.solve(gram, rhs)[..., 0]
            except np.linalg.LinAlgError:  # a flat record: no frequency to find
                break
            step = np.where(converged, 0.0, solution[:, 3])
            omega = omega + step
            coeffs = np.where(converged[:, None], coeffs, solution[:, :3])
            converged |= np.abs(step) <= tolerance * np.abs(omega)
            if converged.all():
                break
        coeffs, model = _three_parameter(flat, tau, omega)
    a, b, c = coeffs[:, 0], coeffs[:, 1], coeffs[:, 2]
    residual = np.sqrt(np.mean((flat - model) ** 2, axis=-1))
    amplitude = np.hypot(a, b)
    # a cos(ωτ) + b sin(ωτ) = A cos(ωτ + ψ) with ψ = atan2(−b, a); τ = t − centre
    phi = np.arctan2(-b, a) - omega * centre
    if time_offsets is not None:
        offsets = np.broadcast_to(as_finite_array("time_offsets", time_offsets), batch)
        phi = phi - omega * offsets.reshape(-1)
    shape = batch
    return SineFit(
        amplitude=amplitude.reshape(shape),
        phase=_wrap(phi).reshape(shape),
        offset=c.reshape(shape),
        frequency=(omega / (2.0 * np.pi)).reshape(shape),
        rms=(amplitude / np.sqrt(2.0)).reshape(shape),
        residual_rms=residual.reshape(shape),
        converged=converged.reshape(shape),
        iterations=iterations,
    )


def amplitude_crb(amplitude: float, noise_std: float, samples: int, sample_rate: float,
                  frequency: float, *, phase: float = 0.0,
                  known_frequency: bool = True) -> float:
    """Cramér–Rao bound on the standard deviation of an unbiased amplitude estimate.

    For ``A cos(2π f t + φ) + c`` in white Gaussian noise of standard deviation ``noise_std``,
    from the exact Fisher information of the ``samples`` samples (parameters A, φ, c, and f
    unless ``known_frequency``). For many samples over whole cycles it tends to
    ``noise_std · √(2/N)``.

    Returns
    -------
    float
        Bound on the standard deviation of Â, V.
    """
    n = check_int_at_least("samples", samples, 4)
    sigma = check_positive("noise_std", noise_std)
    t = np.arange(n) / check_positive("sample_rate", sample_rate)
    w = 2.0 * np.pi * check_positive("frequency", frequency)
    arg = w * t + phase
    columns = [np.cos(arg), -amplitude * np.sin(arg), np.ones(n)]
    if not known_frequency:
        columns.append(-amplitude * 2.0 * np.pi * t * np.sin(arg))
    jacobian = np.stack(columns, axis=1)
    fisher = jacobian.T @ jacobian / sigma**2
    return float(np.sqrt(np.linalg.inv(fisher)[0, 0]))


# --- readings, quality, calibration ---------------------------------------------------------


@dataclass(frozen=True)
class Quality:
    """Per-channel quality flags of one reading (boolean arrays, shape ``(..., m)``)."""

    clipped: np.ndarray
    residual: np.ndarray
    frequency: np.ndarray

    @property
    def any(self) -> bool:
        """Whether any flag is raised on any channel."""
        return bool(self.clipped.any() or self.residual.any() or self.frequency.any())

    def as_dict(self) -> dict[str, list[int]]:
        """``{flag: [flagged channel indices]}`` for a single reading ``(m,)`` (log format)."""
        return {
            name: [int(i) for i in np.flatnonzero(np.asarray(getattr(self, name)).reshape(-1))]
            for name in QUALITY_FLAGS
        }


@dataclass(frozen=True)
class Reading:
    """One processed reading: the fit per channel, its flags, and (with a calibration) Φ.

    Attributes
    ----------
    rms : ndarray, shape ``(..., m)``, V
        RMS of the zero-mean fitted sine per channel, ``V_pert`` (filter gain divided out when
        the chain compensates).
    fit : SineFit
        The underlying fit (amplitudes compensated like ``rms``).
    quality : Quality
    image : ndarray, shape ``(..., m)``, V, or None
        ``Φ = V_pert − V_nom`` when processed with a calibration.
    """

    rms: np.ndarray
    fit: SineFit
    quality: Quality
    image: np.ndarray | None = None


@dataclass(frozen=True)
class Calibration:
    """Nominal (obstacle-free) receptor values ``V_nom`` and how they were obtained.

    Parameters
    ----------
    nominal : array_like, shape ``(m,)``, V
        Mean RMS per channel over the calibration readings.
    spread : array_like, shape ``(m,)``, V
        Standard deviation per channel over the readings (0 for a single reading).
    readings : int
        How many acquisitions were averaged.
    metadata : dict
        What the readings depend on (sample rate, samples, drive frequency, cut-off, fit,
        channels, device …) and where they come from (time, seed, notes); JSON-serialisable.
    """

    nominal: np.ndarray
    spread: np.ndarray
    readings: int
    metadata: dict = field(default_factory=dict)

    #: Metadata keys that must agree between a calibration and the chain that uses it.
    MATCHED = ("channels", "sample_rate", "samples", "drive_frequency", "cutoff", "fit",
               "compensate")

    def __post_init__(self) -> None:
        nominal = as_finite_array("nominal", self.nominal)
        spread = as_finite_array("spread", self.spread)
        if nominal.ndim != 1 or spread.shape != nominal.shape:
            raise ParameterError("nominal", nominal.shape, "nominal and spread must be (m,)")
        object.__setattr__(self, "nominal", nominal)
        object.__setattr__(self, "spread", spread)
        object.__setattr__(self, "readings", check_int_at_least("readings", self.readings, 1))

    @classmethod
    def from_readings(cls, rms: np.ndarray, metadata: dict | None = None) -> Calibration:
        """Average RMS values of several readings, shape ``(R, m)``."""
        values = as_finite_array("rms", rms)
        if values.ndim != 2:
            raise ParameterError("rms", values.shape, "must have shape (readings, m)")
        spread = values.std(axis=0, ddof=1) if values.shape[0] > 1 else np.zeros(values.shape[1])
        meta = dict(metadata or {})
        meta.setdefault("channels", values.shape[1])
        return cls(values.mean(axis=0), spread, values.shape[0], meta)

    @property
    def channels(self) -> int:
        """Number of channels ``m``."""
        return self.nominal.shape[0]

    def image(self, rms: np.ndarray) -> np.ndarray:
        """``Φ = V_pert − V_nom`` for RMS values of shape ``(..., m)``, V."""
        rms = np.asarray(rms, dtype=float)
        if rms.shape[-1:] != (self.channels,):
            raise CalibrationError(
                f"the reading has {rms.shape[-1:]} channels but the calibration has "
                f"{self.channels}", device="daq",
                check="record a calibration with the rig's channel list (electrolocation rig "
                "calibrate)",
            )
        return rms - self.nominal

    def check_matches(self, expected: dict, source: str = "calibration") -> None:
        """Raise :class:`CalibrationError` if a :attr:`MATCHED` key disagrees with ``expected``."""
        wrong = []
        for key in self.MATCHED:
            if key in expected and key in self.metadata:
                have, want = self.metadata[key], expected[key]
                same = (math.isclose(float(have), float(want), rel_tol=1e-9)
                        if isinstance(want, (int, float)) and not isinstance(want, bool)
                        and isinstance(have, (int, float)) else have == want)
                if not same:
                    wrong.append(f"{key}: calibration {have!r}, rig {want!r}")
        if wrong:
            raise CalibrationError(
                f"{source} was recorded with other settings ({'; '.join(wrong)})",
                device="daq", check="re-record it with 'electrolocation rig calibrate' using "
                "the same rig configuration",
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (see :meth:`from_dict`)."""
        return {
            "format": "electrolocation-calibration/1",
            "nominal": self.nominal.tolist(),
            "spread": self.spread.tolist(),
            "readings": self.readings,
            "metadata": self.metadata,
        }

    @classmethod
    def from_dict(cls, data: dict, source: str = "calibration") -> Calibration:
        """Validate the form written by :meth:`to_dict`."""
        if not isinstance(data, dict) or data.get("format") != "electrolocation-calibration/1":
            raise CalibrationError(
                f"{source} is not an electrolocation calibration (format "
                f"{data.get('format') if isinstance(data, dict) else None!r})",
                check="give the file written by 'electrolocation rig calibrate'",
            )
        try:
            return cls(np.asarray(data["nominal"], dtype=float),
                       np.asarray(data["spread"], dtype=float), data["readings"],
                       dict(data.get("metadata", {})))
        except (KeyError, TypeError, ValueError) as error:
            raise CalibrationError(f"{source} is malformed: {error}",
                                   check="re-record it with 'electrolocation rig calibrate'"
                                   ) from None


# --- the chain ------------------------------------------------------------------------------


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
        is known, PHYSICS.md §7) or four-parameter fit started there (also checks the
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
        """Filter and fit one reading (or a batch), shape ``(..., m, N)``; no image yet."""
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
        """:meth:`measure`, then the image ``Φ = V_pert − V_nom`` against ``calibration``."""
        reading = self.measure(samples)
        return replace(reading, image=calibration.image(reading.rms))
