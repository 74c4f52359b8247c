"""The sensor-noise model: off by default, its statistics, seeding and independence."""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.errors import ParameterError
from electrolocation.noise import SensorNoise


def test_off_by_default_leaves_images_alone(rng):
    noise = SensorNoise()
    assert not noise.enabled
    images = rng.standard_normal((3, 16)) * 1e-4
    out = noise.source(3, 16, 0.05).apply(images, np.arange(3))
    np.testing.assert_array_equal(out, images)


def test_image_noise_is_what_a_sine_fit_of_the_samples_gives():
    # independent check of σ/√N: least-squares RMS amplitude of a noisy 100 Hz sine sampled
    # like the rig (781 samples at 15.625 kHz), over many seeded trials
    generator = np.random.default_rng(7)
    sigma, rms, n = 1e-3, 0.625, 781
    t = np.arange(n) / 15625.0
    basis = np.column_stack([np.cos(2 * np.pi * 100 * t), np.sin(2 * np.pi * 100 * t),
                             np.ones(n)])
    clean = np.sqrt(2.0) * rms * basis[:, 0]
    samples = clean + sigma * generator.standard_normal((4000, n))
    coefficients = np.linalg.lstsq(basis, samples.T, rcond=None)[0]
    fitted = np.hypot(coefficients[0], coefficients[1]) / np.sqrt(2.0)
    expected = SensorNoise(noise=sigma, samples=n).image_noise
    assert np.std(fitted) == pytest.approx(expected, rel=0.05)


def test_white_noise_gains_offsets_and_drift_have_their_statistics():
    noise = SensorNoise(noise=1e-3, gain_tolerance=0.02, offset_spread=1e-5, drift_rate=1e-6,
                        seed=3)
    count, m, readings = 400, 16, 50
    source = noise.source(count, m, 0.1)
    images = np.full((count, m), 1e-4)
    out = np.array([source.apply(images, np.arange(count)) for _ in range(readings)])
    assert np.std(source.gains) == pytest.approx(0.02, rel=0.05)
    assert np.std(source.offsets) == pytest.approx(1e-5, rel=0.05)
    assert np.std(source.drift) == pytest.approx(1e-6, rel=0.05)
    # what is left after the deterministic part is the white noise
    times = 0.1 * np.arange(readings)
    deterministic = (source.gains * images + source.offsets)[None] \
        + source.drift[None] * times[:, None, None]
    assert np.std(out - deterministic) == pytest.approx(noise.image_noise, rel=0.02)


def test_seeded_and_independent_of_which_trajectories_are_stepped():
    noise = SensorNoise(noise=1e-3, gain_tolerance=0.01, seed=11)
    images = np.zeros((3, 16))
    together = noise.source(3, 16, 0.05)
    alone = noise.source(3, 16, 0.05)
    first = [together.apply(images, np.arange(3)) for _ in range(4)]
    second = [alone.apply(images[:1], np.array([1])) for _ in range(4)]
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a[1], b[0])
    other = SensorNoise(noise=1e-3, gain_tolerance=0.01, seed=12).source(3, 16, 0.05)
    assert not np.allclose(other.apply(images, np.arange(3)), first[0])


def test_quantisation_rounds_to_the_step(rng):
    noise = SensorNoise(quantum=1e-6)
    out = noise.source(2, 16, 0.05).apply(rng.standard_normal((2, 16)) * 1e-4, np.arange(2))
    np.testing.assert_allclose(out / 1e-6, np.round(out / 1e-6), atol=1e-9)


def test_invalid_parameters_raise():
    with pytest.raises(ParameterError):
        SensorNoise(noise=-1.0)
    with pytest.raises(ParameterError):
        SensorNoise(samples=0)
    source = SensorNoise(noise=1e-3).source(2, 16, 0.05)
    with pytest.raises(ParameterError):
        source.apply(np.zeros((2, 15)), np.arange(2))
    with pytest.raises(ParameterError):
        source.apply(np.zeros((1, 16)), np.array([5]))
