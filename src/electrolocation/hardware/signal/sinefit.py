"""IEEE Std 1057 sine fits (§5.3, step 2) and the Cramér–Rao bound they are judged against.

The three-parameter least-squares fit when the frequency is known, the four-parameter fit
(Gauss–Newton on the frequency) when it is not; per-element sampling delays become phase
corrections. The fitted sine is ``A cos(2π f t + φ) + c`` with ``t`` in seconds from the first
sample of channel 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validation import as_finite_array, check_int_at_least, check_positive
from ...errors import ParameterError

__all__ = ["SineFit", "amplitude_crb", "fit_sine"]


@dataclass(frozen=True)
class SineFit:
    """Result of :func:`fit_sine`: ``A cos(2π f t + φ) + c`` per batch element.

    All attributes have the batch shape of the samples (the time axis removed).

    Parameters
    ----------
    amplitude : ndarray, V
        Peak amplitude ``A ≥ 0``.
    phase : ndarray, rad
        ``φ`` in (−π, π], for ``t`` from the first sample of channel 0.
    offset : ndarray, V
        The DC term ``c`` (dropped by the chain).
    frequency : ndarray, Hz
        The frequency ``f`` (the drive frequency for the three-parameter fit).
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
        """The fitted sines at ``times`` (s), shape ``(..., T)`` against batch ``(...)``.

        Parameters
        ----------
        times : array_like, shape ``(T,)``
            Times, s, from the origin of :attr:`phase`.
        offset : bool, default True
            Include the DC term ``c``.

        Returns
        -------
        ndarray, shape ``(..., T)``
            The fitted sines, V.
        """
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

    Parameters
    ----------
    amplitude : float
        Peak amplitude ``A``, V.
    noise_std : float
        Standard deviation of the white noise, V (> 0).
    samples : int
        Number of samples ``N`` (≥ 4).
    sample_rate : float
        Samples per second, Hz.
    frequency : float
        Sine frequency ``f``, Hz.
    phase : float, default 0
        Phase ``φ`` at the first sample, rad.
    known_frequency : bool, default True
        Whether ``f`` is known (three-parameter fit) or estimated too (four-parameter fit).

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
