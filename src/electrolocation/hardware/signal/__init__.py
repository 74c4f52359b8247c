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

Modules: :mod:`.filtering` (step 1), :mod:`.sinefit` (step 2 and the Cramér–Rao bound),
:mod:`.calibration` (readings, quality flags, the nominal calibration and the image) and
:mod:`.chain` (:class:`SignalChain`, steps 1–5 for one reading or a batch).
"""

from .calibration import QUALITY_FLAGS, Calibration, Quality, Reading
from .chain import FITS, SignalChain
from .filtering import lowpass, lowpass_coefficients, lowpass_response, settling_samples
from .sinefit import SineFit, amplitude_crb, fit_sine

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
