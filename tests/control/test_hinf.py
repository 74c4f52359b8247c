"""The H∞ controller: the contract, stability (nominal, sampled, across widths), its μ margin."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from electrolocation.control.feedback import plant, real_root_gains
from electrolocation.control.hinf import HinfController, hinf_design
from electrolocation.errors import DesignError
from electrolocation.jobs.estimators import (
    dynamic_complex_margin,
    noise_to_heading,
    width_uncertainty_model,
)
from electrolocation.jobs.robust import DesignedC, complex_independent_margin
from electrolocation.testing import check_controller

SPEED = 0.15
DT = 0.05


@pytest.fixture(scope="module")
def design():
    """The default H∞ design at the tunnel's speed (needs slycot: skips only its users)."""
    pytest.importorskip("slycot")
    return hinf_design(SPEED)


@pytest.fixture(scope="module")
def widths_model():
    """The robustness study's uncertainty model, half-widths 0.10–0.30 m about 0.15 m."""
    return width_uncertainty_model(np.linspace(0.10, 0.30, 9), 0.15)


def _sampled_loop(design, estimate_map: np.ndarray) -> np.ndarray:
    """Closed-loop matrix of the ZOH plant and the Tustin controller, q̂ = E q (by hand)."""
    from scipy.linalg import expm

    A = np.array([[0.0, SPEED], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    block = expm(np.block([[A, B], [np.zeros((1, 3))]]) * DT)
    Phi, Gam = block[:2, :2], block[:2, 2:]
    Ak, Bk, Ck, Dk = HinfController(design).realisation(DT)
    # u = Ck x + Dk (−E q), x⁺ = Ak x + Bk (−E q)
    return np.block([[Phi - Gam @ Dk @ estimate_map, Gam @ Ck],
                     [-Bk @ estimate_map, Ak]])


def test_meets_the_controller_contract(design):
    check_controller(HinfController(design))


def test_stabilises_the_true_plant_continuous_and_sampled(design):
    assert np.all(design.poles.real < 0.0)
    # by hand: [[A − B Dk, B Ck], [−Bk, Ak]] with the continuous controller
    k = design.controller
    A = np.array([[0.0, SPEED], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    loop = np.block([[A - B @ np.asarray(k.D), B @ np.asarray(k.C)],
                     [-np.asarray(k.B), np.asarray(k.A)]])
    assert np.max(np.linalg.eigvals(loop).real) < 0.0
    assert np.max(np.abs(np.linalg.eigvals(_sampled_loop(design, np.eye(2))))) < 1.0


def test_stable_across_the_width_family(design):
    # the estimator designed at a_m = 0.15 m in tunnels 0.20–0.60 m wide: q̂ = C_m† C(a) q
    source = DesignedC()
    pinv = np.linalg.pinv(source.matrix(0.15))
    for a in (0.10, 0.125, 0.15, 0.20, 0.25, 0.30):
        E = pinv @ source.matrix(a)
        radius = np.max(np.abs(np.linalg.eigvals(_sampled_loop(design, E))))
        assert radius < 1.0, f"unstable at a = {a} m"


def test_dynamic_margin_equals_the_robust_tools_for_static_gains(widths_model):
    gains = real_root_gains(SPEED, -3.5)
    reference = complex_independent_margin(SPEED, gains, widths_model)
    ours = dynamic_complex_margin(SPEED, gains, widths_model,
                                  frequencies=reference.frequencies)
    assert ours.mu_peak == pytest.approx(reference.mu_peak, rel=1e-6)


def test_hinf_margin_is_a_guarantee(design, widths_model):
    margin = dynamic_complex_margin(SPEED, design, widths_model,
                                    frequencies=np.logspace(-2, 2, 81))
    assert 0.0 < margin.margin < 10.0
    # a common real δ within the margin keeps the linear loop stable (C = (I + W δ) C_m)
    for delta in (-0.95 * margin.margin, 0.95 * margin.margin):
        E = widths_model.estimate_map(widths_model.perturbed(delta))
        assert np.max(np.abs(np.linalg.eigvals(_sampled_loop(design, E)))) < 1.0


def test_noise_to_heading_matches_a_simulation_of_the_sampled_loop(design):
    # 200 seeded chains through the controller as the navigator runs it, stationary part
    sigma = np.array([1e-3, 0.05])
    predicted = noise_to_heading(SPEED, design, DT, *sigma)
    generator = np.random.default_rng(3)
    chains = 200
    controller = HinfController(design)
    controller.reset(chains)
    q = np.zeros((chains, 2))
    Phi = np.array([[1.0, SPEED * DT], [0.0, 1.0]])
    Gam = np.array([0.5 * SPEED * DT * DT, DT])
    headings = []
    for step in range(1200):
        u = controller.command(q + sigma * generator.standard_normal((chains, 2)), dt=DT)
        q = q @ Phi.T + u[:, None] * Gam
        if step >= 400:
            headings.append(q[:, 1])
    assert np.sqrt(np.mean(np.square(headings))) == pytest.approx(predicted["heading"],
                                                                   rel=0.05)


def test_static_gains_noise_to_heading_by_hand():
    # one state-free check: the sampled loop with static gains, Lyapunov by iteration
    gains = real_root_gains(SPEED, -3.5)
    sigma = np.array([2e-3, 0.1])
    Phi = np.array([[1.0, SPEED * DT], [0.0, 1.0]])
    Gam = np.array([[0.5 * SPEED * DT * DT], [DT]])
    K = gains.as_array()[None]
    F, G = Phi + Gam @ K, Gam @ K
    cov = np.zeros((2, 2))
    for _ in range(5000):
        cov = F @ cov @ F.T + G @ np.diag(sigma**2) @ G.T
    result = noise_to_heading(SPEED, gains, DT, *sigma)
    assert result["heading"] == pytest.approx(np.sqrt(cov[1, 1]), rel=1e-6)
    assert result["lateral"] == pytest.approx(np.sqrt(cov[0, 0]), rel=1e-6)


def test_without_slycot_the_error_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "slycot", None)
    with pytest.raises(DesignError, match=r"electrolocation\[hinf\]"):
        hinf_design(SPEED)


def test_plant_is_the_unicycle():
    # the design's plant is Eq. 3.7's
    np.testing.assert_array_equal(np.asarray(plant(SPEED).A), [[0.0, SPEED], [0.0, 0.0]])
