"""The rank-one closed form of μ, shared by the robustness tests as an independent reference."""

import numpy as np
import pytest
from scipy.optimize import minimize_scalar


def _closed_form_mu(model, speed, gains, omega):
    """μ(ω) = (k β_y + c β_θ ω) / |k − ω² + j c ω| for the rank-one M of a one-input loop.

    The loop ÿ = U θ̇, θ̇ = K_y ŷ + K_θ θ̂ has k = −U K_y and c = −K_θ; β_y, β_θ are the weights
    of each state's perturbed elements averaged with the squares of their nominal values.
    """
    beta = []
    for column in (0, 1):
        picks = [(model.nominal[e.row, e.column], w)
                 for e, w in zip(model.elements, model.weights, strict=True)
                 if e.column == column]
        c2 = np.array([c * c for c, _ in picks])
        beta.append(np.sum(c2 * np.abs([w for _, w in picks])) / np.sum(c2))
    k, c = -speed * gains.k_y, -gains.k_theta
    return (k * beta[0] + c * beta[1] * omega) / np.abs(k - omega**2 + 1j * c * omega)


def _closed_form_peak(model, speed, gains):
    """(μ_peak, ω_peak) of the closed form: a dense scan refined by a bounded 1-D search."""
    grid = np.concatenate([[0.0], np.geomspace(1e-5, 1e4, 4001)])
    values = _closed_form_mu(model, speed, gains, grid)
    best = int(np.argmax(values))
    if best == 0:
        return float(values[0]), 0.0
    low, high = grid[best - 1], grid[min(best + 1, grid.size - 1)]
    result = minimize_scalar(lambda w: -_closed_form_mu(model, speed, gains, w),
                             bounds=(low, high), method="bounded",
                             options={"xatol": 1e-12 * high})
    return float(-result.fun), float(result.x)


@pytest.fixture
def closed_form_mu():
    """μ(ω) of the rank-one closed form (see :func:`_closed_form_mu`)."""
    return _closed_form_mu


@pytest.fixture
def closed_form_peak():
    """(μ_peak, ω_peak) of the rank-one closed form, found without the package's μ code."""
    return _closed_form_peak
