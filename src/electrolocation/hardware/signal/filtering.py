"""First-order digital low-pass of the signal chain (§5.3, step 1) and its settling time.

The bilinear transform of ``1/(1 + s/ω_c)`` with the cut-off pre-warped; the filter state starts
in the steady state of the first sample, and :func:`settling_samples` says how many outputs still
carry the start-up transient of an AC input.
"""

from __future__ import annotations

import math

import numpy as np

from ..._validation import check_nonnegative, check_positive
from ...errors import ParameterError

__all__ = ["lowpass", "lowpass_coefficients", "lowpass_response", "settling_samples"]


def lowpass_coefficients(sample_rate: float, cutoff: float) -> tuple[float, float, float]:
    """``(b0, b1, a1)`` of the first-order low-pass ``(b0 + b1 z⁻¹) / (1 + a1 z⁻¹)``.

    The bilinear transform of ``1 / (1 + s/ω_c)`` with the cut-off pre-warped, so the gain is
    exactly ``1/√2`` at ``cutoff`` (Hz) and 0 at the Nyquist frequency.

    Parameters
    ----------
    sample_rate : float
        Samples per second, Hz.
    cutoff : float
        −3 dB frequency, Hz (below the Nyquist frequency).

    Returns
    -------
    b0, b1, a1 : float
        The filter coefficients.

    Raises
    ------
    ParameterError
        If ``cutoff`` is not below ``sample_rate / 2``.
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
    """Complex frequency response of :func:`lowpass` at ``frequency`` (Hz), any shape.

    Parameters
    ----------
    frequency : array_like or float
        Frequencies, Hz, any shape.
    sample_rate : float
        Samples per second, Hz.
    cutoff : float
        −3 dB frequency, Hz.

    Returns
    -------
    ndarray of complex, shape of ``frequency``
        The response (gain and phase).
    """
    b0, b1, a1 = lowpass_coefficients(sample_rate, cutoff)
    z = np.exp(-2j * np.pi * np.asarray(frequency, dtype=float) / sample_rate)
    return (b0 + b1 * z) / (1.0 + a1 * z)


def settling_samples(sample_rate: float, cutoff: float, time_constants: float = 5.0) -> int:
    """Samples spanning ``time_constants`` filter time constants ``1/(2π f_c)`` (rounded up).

    Parameters
    ----------
    sample_rate : float
        Samples per second, Hz.
    cutoff : float
        −3 dB frequency ``f_c``, Hz.
    time_constants : float, default 5
        How many time constants (≥ 0).

    Returns
    -------
    int
        Number of samples.
    """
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
