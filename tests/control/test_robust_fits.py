"""Robust power-law fits recover known laws; bounds cover at their level; bad input."""

import numpy as np
import pytest

from electrolocation.errors import ParameterError
from electrolocation.jobs.robust.fits import fit_power_law

X = np.linspace(0.08, 0.30, 15)


@pytest.mark.parametrize("residuals", ["relative", "absolute"])
@pytest.mark.parametrize(("a", "b"), [(3.66e-3, -5.14), (-2.83e-8, -7.22), (2.0, 1.5)])
def test_exact_data_recovered(a, b, residuals):
    fit = fit_power_law(X, a * X**b, residuals=residuals)
    assert fit.coefficient == pytest.approx(a, rel=1e-9)
    assert fit.exponent == pytest.approx(b, rel=1e-9, abs=1e-12)
    assert fit.contains_exponent(b)
    assert fit.outliers.size == 0
    np.testing.assert_allclose(fit(X), a * X**b, rtol=1e-9)


def test_bisquare_rejects_outliers_plain_fit_does_not(rng):
    y = 3.66e-3 * X**-5.14 * (1 + 0.01 * rng.standard_normal(X.size))
    y[3] *= 1.6
    y[11] *= 0.5
    robust = fit_power_law(X, y)
    plain = fit_power_law(X, y, robust="none")
    assert set(robust.outliers) == {3, 11}
    assert abs(robust.exponent + 5.14) < 0.02
    assert robust.contains_exponent(-5.14)
    assert abs(plain.exponent + 5.14) > 0.05  # the outliers drag the plain fit away
    low, high = robust.coefficient_bounds
    assert low < 3.66e-3 < high


def test_bounds_cover_at_their_level(rng):
    # 99 % bounds on B from clean noisy data: empirical coverage near 0.99, and the bounds
    # are as wide as the actual spread of the estimates (not trivially wide)
    true_a, true_b, draws = 3.66e-3, -5.14, 200
    hits, exponents, halves = 0, [], []
    for _ in range(draws):
        y = true_a * X**true_b * (1 + 0.02 * rng.standard_normal(X.size))
        fit = fit_power_law(X, y)
        hits += fit.contains_exponent(true_b)
        exponents.append(fit.exponent)
        halves.append(0.5 * (fit.exponent_bounds[1] - fit.exponent_bounds[0]))
    assert 0.95 <= hits / draws <= 1.0
    spread = 2.576 * np.std(exponents)  # ≈ the 99 % half-width the bounds should have
    assert 0.6 < np.median(halves) / spread < 1.6


@pytest.mark.parametrize(
    ("x", "y", "kwargs", "needle"),
    [
        (X[:3], X[:3] ** -5, {}, "at least 4"),
        (np.array([0.1, 0.1, 0.2, 0.2, 0.3]), np.ones(5), {}, "3 distinct"),
        (np.array([-0.1, 0.1, 0.2, 0.3]), np.ones(4), {}, "positive"),
        (X, np.where(X > 0.2, 0.0, 1.0), {}, "non-zero"),
        (X, X**-5, {"level": 1.0}, "below 1"),
        (X, X**-5, {"robust": "bisqare"}, "did you mean 'bisquare'"),
        (X, X[:-1], {}, "must match"),
    ],
)
def test_bad_input(x, y, kwargs, needle):
    with pytest.raises(ParameterError, match=needle):
        fit_power_law(x, y, **kwargs)
