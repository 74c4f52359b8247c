"""Margins (a)–(c): the M–Δ interconnection, μ against its closed form, the real margin
against Routh–Hurwitz, the linear sweep, and the comparison with the text's 13.63 %."""

import numpy as np
import pytest

from electrolocation.control.feedback import Gains, real_root_gains
from electrolocation.errors import ParameterError
from electrolocation.jobs.robust import (
    EQ_3_13,
    THESIS_GAINS,
    THESIS_SPEED,
    ThesisC,
    UncertaintyModel,
    complex_independent_margin,
    interconnection,
    linear_sweep,
    real_repeated_margin,
    sampled_loop_matrix,
    significant_elements,
)

A_M = 0.1524  # the text's 6-inch half-width, in metres


def thesis_model(a_m=A_M, weights=None):
    source = ThesisC()
    c_m = source.matrix(a_m)
    elements = significant_elements(c_m[None], source.row_names)
    if weights is None:
        weights = [EQ_3_13[(e.row_name, e.state)][1] for e in elements]
    return UncertaintyModel(c_m, elements, np.array(weights, dtype=float), a_m)


def test_element_form_is_i_plus_w_delta_times_c_m(rng):
    # C = (I + WΔ) C_m (PHYSICS.md §6) when every row has one perturbed element
    model = thesis_model()
    deltas = rng.uniform(-0.2, 0.2, 4)
    expected = (np.eye(4) + np.diag(model.weights) @ np.diag(deltas)) @ model.nominal
    np.testing.assert_allclose(model.perturbed(deltas), expected, rtol=1e-13)


def test_interconnection_matches_direct_formula():
    model = thesis_model()
    gains, speed = Gains(*THESIS_GAINS), THESIS_SPEED
    m_sys = interconnection(speed, gains, model)
    a = np.array([[0.0, speed], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    k = gains.as_array()[None, :]
    for omega in (0.0, 0.07, 1.0, 30.0):
        s = 1j * omega
        direct = (model.left @ np.linalg.solve(s * np.eye(2) - a - b @ k, b)
                  @ k @ model.pseudo_inverse @ model.right)
        np.testing.assert_allclose(np.asarray(m_sys(s)), direct, rtol=1e-10, atol=1e-14)
        assert np.linalg.matrix_rank(direct, tol=1e-9 * np.abs(direct).max()) == 1


def test_mu_matches_rank_one_closed_form_and_worst_delta_destabilises(closed_form_mu):
    model = thesis_model()
    gains, speed = Gains(*THESIS_GAINS), THESIS_SPEED
    margin = complex_independent_margin(speed, gains, model)
    positive = margin.frequencies > 0
    np.testing.assert_allclose(
        margin.mu[positive], closed_form_mu(model, speed, gains, margin.frequencies[positive]),
        rtol=1e-8,
    )
    assert margin.lower_bound == pytest.approx(margin.mu_peak, rel=1e-8)
    # the worst perturbation of size 1/μ_peak puts a closed-loop pole on jω_peak: the M–Δ form
    # and the perturbed loop A + B K C_m† C(Δ) agree
    m = np.asarray(interconnection(speed, gains, model)(1j * margin.peak_frequency))
    u, _, vh = np.linalg.svd(m)
    delta = np.exp(-1j * np.angle(u[:, 0] * vh[0])) / margin.mu_peak
    perturbed = model.estimate_map(model.perturbed(delta))
    loop = np.array([[0.0, speed], [0.0, 0.0]]) + np.array([[0.0], [1.0]]) @ (
        gains.as_array()[None, :] @ perturbed)
    distance = np.min(np.abs(np.linalg.eigvals(loop) - 1j * margin.peak_frequency))
    assert distance < 1e-7 * max(1.0, margin.peak_frequency)


def test_thesis_figure_comparison(closed_form_peak):
    """Why `--thesis-c` gives 13.71 % and not the text's 13.63 % (docs/robustness.md).

    M is rank one, so μ has the closed form above and the D-scaling bound is exact: there is
    no slack in the bound to explain a difference. With Eq. 3.13 and the gains as printed, used
    in SI, μ_peak = 7.2938 (13.71 %). Reading the speed in in/s (gains chosen in inches, as
    the text did) gives 7.585 (13.18 %). The text's 1/7.3393 is matched to 0.06 % only with the
    two gains exchanged (K_y = −40, K_θ = −20): μ depends on the gains only through −U K_y/K_θ².
    """
    model = thesis_model()
    as_printed = complex_independent_margin(THESIS_SPEED, Gains(*THESIS_GAINS), model)
    # the package's μ (D-scaling bound on a frequency grid) against the closed form's maximum
    peak, frequency = closed_form_peak(model, THESIS_SPEED, Gains(*THESIS_GAINS))
    assert as_printed.mu_peak == pytest.approx(peak, rel=1e-6)
    assert as_printed.peak_frequency == pytest.approx(frequency, rel=1e-3)
    assert as_printed.margin == pytest.approx(1.0 / peak, rel=1e-6)
    text_margin = 0.1363  # §3.5.1's 13.63 % (μ = 7.3393)
    assert abs(as_printed.margin - text_margin) > 7e-4  # a real difference, not rounding
    inches = complex_independent_margin(6.0, Gains(*THESIS_GAINS), model)
    assert inches.mu_peak == pytest.approx(closed_form_peak(model, 6.0, Gains(*THESIS_GAINS))[0],
                                           rel=1e-6)
    swapped = complex_independent_margin(THESIS_SPEED, Gains(-40.0, -20.0), model)
    assert swapped.mu_peak == pytest.approx(
        closed_form_peak(model, THESIS_SPEED, Gains(-40.0, -20.0))[0], rel=1e-6)
    assert swapped.mu_peak == pytest.approx(7.3393, rel=1e-3)  # the text's μ, §3.5.1
    assert round(100 * swapped.margin, 2) in (13.62, 13.63)
    # only the ratio −U K_y / K_θ² matters: scale K_θ by s and K_y by s²
    scaled = complex_independent_margin(THESIS_SPEED, Gains(-20.0 * 9.0, -40.0 * 3.0), model)
    assert scaled.mu_peak == pytest.approx(as_printed.mu_peak, rel=1e-7)


def routh_margin(model, speed, gains):
    """Exact margins from Routh–Hurwitz on s² − tr s + det (affine in δ): stable ⇔ tr < 0,
    det > 0."""
    direction = model.estimate_map(model.right @ model.left)
    k = gains.as_array()

    def coefficients(delta):
        e = np.eye(2) + delta * direction
        row = k @ e  # second row of the loop matrix [[0, U], row]
        return row[1], -speed * row[0]  # trace, det

    tr0, det0 = coefficients(0.0)
    tr1, det1 = coefficients(1.0)
    roots = []
    for c0, c1 in ((tr0, tr1 - tr0), (det0, det1 - det0)):
        if c1 != 0.0:
            roots.append(-c0 / c1)  # where tr or det changes sign
    up = min([r for r in roots if r > 0], default=None)
    down = max([r for r in roots if r < 0], default=None)
    return up, (None if down is None else -down)


@pytest.mark.parametrize(
    ("weights", "gains"),
    [
        (None, Gains(*THESIS_GAINS)),
        (None, Gains(-0.5, -0.3)),
        ([3.0, -2.0, 1.5, 4.0], Gains(-20.0, -40.0)),   # positive weights: narrowing destabilises
        ([-1.0, 2.5, 0.5, -3.0], Gains(-2.0, -1.0)),
    ],
)
def test_real_repeated_margin_against_routh_hurwitz(weights, gains):
    model = thesis_model(weights=weights)
    margin = real_repeated_margin(THESIS_SPEED, gains, model)
    up, down = routh_margin(model, THESIS_SPEED, gains)
    for found, expected in ((margin.increase, up), (margin.decrease, down)):
        if expected is None or expected > margin.limit:
            assert found is None
        else:
            assert found == pytest.approx(expected, rel=1e-9)
    assert margin.margin == min(v for v in (margin.increase, margin.decrease) if v is not None)


def test_real_margin_is_one_over_largest_weighted_exponent():
    # with stabilising gains the loop is lost exactly where C_m† C(δ) first loses a positive
    # diagonal, whatever the gains
    model = thesis_model()
    first = real_repeated_margin(THESIS_SPEED, Gains(*THESIS_GAINS), model)
    second = real_repeated_margin(0.15, real_root_gains(0.15, -3.5), model)
    assert first.increase == pytest.approx(second.increase, rel=1e-10)
    assert first.decrease is None
    assert 1.0 / 5.17 < first.increase < 1.0 / 5.16


def test_sampled_loop_matches_zero_order_hold_by_hand():
    speed, period, gains = 0.15, 0.05, Gains(-20.0, -3.5)
    phi = np.array([[1.0, speed * period], [0.0, 1.0]])
    gamma = np.array([[speed * period**2 / 2], [period]])
    expected = phi + gamma @ gains.as_array()[None, :]
    np.testing.assert_allclose(sampled_loop_matrix(speed, gains, np.eye(2), period), expected,
                               rtol=1e-12)


def test_linear_sweep_with_the_power_laws():
    source = ThesisC()
    widths = np.linspace(0.075, 0.30, 10)
    c_m = source.matrix(0.15)
    sweep = linear_sweep(THESIS_SPEED, Gains(*THESIS_GAINS), c_m, source, widths, 0.15,
                         control_period=0.01)
    # power laws keep C_m† C(a) positive definite diagonal: the continuous loop never goes
    assert sweep.continuous_edges == (None, None)
    assert np.all(sweep.continuous_stable)
    # the sampled loop is lost below a_m where the effective K_θ·T passes −2; check the
    # bisected edge directly
    lower, upper = sweep.sampled_edges
    assert upper is None and -0.35 < lower < -0.2
    pinv = np.linalg.pinv(c_m)

    def rho(ratio):
        e = pinv @ source.matrix(0.15 * (1 + ratio))
        matrix = sampled_loop_matrix(THESIS_SPEED, Gains(*THESIS_GAINS), e, 0.01)
        return np.max(np.abs(np.linalg.eigvals(matrix)))

    assert rho(lower + 1e-3) < 1.0 < rho(lower - 1e-3)
    # the thesis' K_θ = −40 1/s is marginal at the scenario's 0.05 s already at a_m
    marginal = linear_sweep(THESIS_SPEED, Gains(*THESIS_GAINS), c_m, source, widths, 0.15,
                            control_period=0.05)
    assert marginal.sampled_nominal_stable is False


@pytest.mark.parametrize("gains", [Gains(1.0, -1.0), Gains(-1.0, 0.5), Gains(0.0, -1.0)])
def test_unstable_nominal_loop_is_refused(gains):
    model = thesis_model()
    for call in (
        lambda: complex_independent_margin(0.15, gains, model),
        lambda: real_repeated_margin(0.15, gains, model),
        lambda: linear_sweep(0.15, gains, model.nominal, ThesisC(), [0.1, 0.2], 0.15),
    ):
        with pytest.raises(ParameterError, match=r"gains=.*unstable"):
            call()
