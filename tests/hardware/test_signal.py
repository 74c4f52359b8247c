"""Signal chain: filter, IEEE 1057 fits (against the Cramér–Rao bound), flags, calibration."""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.errors import CalibrationError, ParameterError
from electrolocation.hardware.signal import (
    Calibration,
    SignalChain,
    amplitude_crb,
    fit_sine,
    lowpass,
    lowpass_response,
    settling_samples,
)

FS, N = 15625.0, 781


def sines(amplitude, frequency, phase, offset=0.0, skew=None, n=N):
    t = np.arange(n) / FS
    shift = 0.0 if skew is None else np.asarray(skew)[..., None]
    amplitude = np.asarray(amplitude, dtype=float)[..., None]
    return amplitude * np.cos(2 * np.pi * frequency * (t + shift) + phase) + offset


def test_lowpass_gain_dc_and_no_startup_step():
    assert abs(abs(lowpass_response(500.0, FS, 500.0)) - 2**-0.5) < 1e-12
    assert abs(lowpass_response(0.0, FS, 500.0) - 1.0) < 1e-12
    constant = np.full((3, 200), 0.7)
    np.testing.assert_allclose(lowpass(constant, FS), constant, rtol=1e-12)
    # a sine's start-up transient is gone after the settling samples
    x = sines(1.0, 100.0, 0.4)
    y = lowpass(x, FS)
    h = lowpass_response(100.0, FS, 500.0)
    steady = np.abs(h) * np.cos(2 * np.pi * 100 * np.arange(N) / FS + 0.4 + np.angle(h))
    skip = settling_samples(FS, 500.0)
    assert skip == 25
    assert np.max(np.abs(y[skip:] - steady[skip:])) < 2e-3
    assert np.max(np.abs(y[3 * skip:] - steady[3 * skip:])) < 1e-7


def test_three_parameter_fit_is_exact_with_multiplex_skew():
    skew = np.arange(16) * 4e-6
    x = sines(np.linspace(0.5, 0.9, 16), 100.0, 0.3, offset=0.02, skew=skew)
    fit = fit_sine(x, FS, 100.0, time_offsets=skew)
    np.testing.assert_allclose(fit.amplitude, np.linspace(0.5, 0.9, 16), rtol=1e-12)
    np.testing.assert_allclose(fit.phase, 0.3, atol=1e-12)
    np.testing.assert_allclose(fit.offset, 0.02, atol=1e-12)
    np.testing.assert_allclose(fit.rms, fit.amplitude / np.sqrt(2), rtol=1e-15)
    assert fit.residual_rms.max() < 1e-12 and fit.converged.all()
    np.testing.assert_allclose(fit.evaluate(np.arange(N) / FS + skew[:, None]), x, atol=1e-12)
    # along another axis
    fit_t = fit_sine(x.T, FS, 100.0, axis=0, time_offsets=skew)
    np.testing.assert_allclose(fit_t.amplitude, fit.amplitude, rtol=1e-12)


def test_four_parameter_fit_finds_the_frequency_and_flags_convergence():
    x = sines([1.0, 0.2], 103.7, -1.1, offset=-0.5)
    fit = fit_sine(x, FS)
    np.testing.assert_allclose(fit.frequency, 103.7, rtol=1e-10)
    np.testing.assert_allclose(fit.amplitude, [1.0, 0.2], rtol=1e-9)
    np.testing.assert_allclose(fit.phase, -1.1, atol=1e-8)
    assert fit.converged.all() and fit.iterations >= 2
    stuck = fit_sine(x, FS, initial_frequency=100.0, max_iterations=1)
    assert not stuck.converged.any()


@pytest.mark.parametrize("known", [True, False])
def test_amplitude_error_meets_the_cramer_rao_bound(rng, known):
    """20 dB SNR, 5 cycles, 781 samples: the fits' amplitude spread is within 10 % of the CRB."""
    trials, amplitude = 4000, 1.0
    sigma = np.sqrt(amplitude**2 / 2 / 10 ** (20 / 10))
    phases = rng.uniform(-np.pi, np.pi, trials)
    x = sines(np.full(trials, amplitude), 100.0, phases[:, None]) + sigma * rng.standard_normal(
        (trials, N))
    fit = fit_sine(x, FS, 100.0 if known else None,
                   initial_frequency=None if known else 100.0)
    bound = amplitude_crb(amplitude, sigma, N, FS, 100.0, known_frequency=known)
    ratio = np.sqrt(np.mean((fit.amplitude - amplitude) ** 2)) / bound
    assert abs(bound - sigma * np.sqrt(2 / N)) < 0.01 * bound
    assert 0.9 < ratio < 1.1, ratio


def test_chain_recovers_rms_and_image_through_the_filter(rng):
    skew = np.arange(16) * 4e-6
    rms = 0.625 + 1e-3 * np.cos(np.arange(16))
    chain = SignalChain(FS, N, time_offsets=skew)
    nominal = Calibration.from_readings(np.full((3, 16), 0.625), chain.metadata())
    x = sines(np.sqrt(2) * rms, 100.0, 1.0, offset=0.03, skew=skew)
    reading = chain.process(x + 1e-5 * rng.standard_normal(x.shape), nominal)
    np.testing.assert_allclose(reading.rms, rms, atol=2e-6)
    np.testing.assert_allclose(reading.image, rms - 0.625, atol=2e-6)
    np.testing.assert_allclose(reading.fit.phase, 1.0, atol=1e-3)
    assert not reading.quality.any
    four = SignalChain(FS, N, time_offsets=skew, fit="four").measure(x)
    np.testing.assert_allclose(four.rms, rms, rtol=2e-6)
    np.testing.assert_allclose(four.fit.frequency, 100.0, atol=1e-6)


def test_quality_flags(rng):
    chain = SignalChain(FS, N, fit="four")
    x = sines(np.full(4, 0.8), 100.0, 0.0)
    x[0] = np.clip(x[0] * 8.0, -5.0, 5.0 - chain.lsb)                    # clipped
    x[1] += 0.2 * rng.standard_normal(N)                                 # noisy
    x[2] = sines(0.8, 112.0, 0.0)                                        # wrong frequency
    flags = chain.measure(x).quality.as_dict()
    assert flags["clipped"] == [0]
    assert 1 in flags["residual"]
    assert flags["frequency"] == [2]


def test_calibration_round_trip_and_mismatch():
    chain = SignalChain(FS, N)
    calibration = Calibration.from_readings(np.array([[0.6, 0.7], [0.62, 0.72]]),
                                            {**chain.metadata(), "channels": 2})
    again = Calibration.from_dict(calibration.to_dict())
    np.testing.assert_allclose(again.nominal, [0.61, 0.71])
    assert again.readings == 2 and again.spread[0] > 0
    again.check_matches({**chain.metadata(), "channels": 2})
    with pytest.raises(CalibrationError, match="sample_rate"):
        again.check_matches({**chain.metadata(), "sample_rate": 10000.0})
    with pytest.raises(CalibrationError):
        again.image(np.zeros(3))
    with pytest.raises(CalibrationError):
        Calibration.from_dict({"format": "something else"})


def test_chain_input_validation():
    with pytest.raises(ParameterError, match="fit"):
        SignalChain(FS, N, fit="five")
    with pytest.raises(ParameterError, match="cutoff"):
        SignalChain(FS, N, cutoff=9000.0)
    with pytest.raises(ParameterError, match="samples"):
        SignalChain(FS, N).measure(np.zeros((16, 100)))
