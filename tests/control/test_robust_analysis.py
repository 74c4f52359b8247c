"""C(a) across widths and its fits; the whole analysis and its bad input."""

import json

import numpy as np
import pytest

from electrolocation.control.feedback import Gains, real_root_gains
from electrolocation.errors import ParameterError
from electrolocation.jobs.robust import (
    EQ_3_13,
    THESIS_GAINS,
    THESIS_SPEED,
    DesignedC,
    ThesisC,
    analyse_robustness,
    fit_elements,
)


def test_designed_c_has_the_text_structure_and_far_field_exponents():
    # at the centre only b_odd see y and b_even see θ (the a_n vanish by symmetry); far from
    # the walls the exponents tend to −5 (b1, b2) and −7 (b3, b4); near them they are steeper
    source = DesignedC()
    for low, high, tolerance in ((0.4, 0.8, 0.02), (0.075, 0.3, 0.25)):
        widths = np.geomspace(low, high, 5)
        fits = fit_elements(widths, source.matrices(widths), source.row_names)
        assert [f.element.label for f in fits] == ["b1/y", "b2/theta", "b3/y", "b4/theta"]
        for fit, far in zip(fits, (-5.0, -5.0, -7.0, -7.0), strict=True):
            assert far - tolerance < fit.fit.exponent < far + 1e-3
            assert fit.reference is not None


def test_thesis_source_and_exact_fits(closed_form_peak):
    source = ThesisC()
    widths = np.linspace(0.1, 0.2, 5)
    report = analyse_robustness(source, widths, 0.15, THESIS_SPEED, Gains(*THESIS_GAINS),
                                simulate=False)
    for item in report.fits:
        coefficient, exponent = EQ_3_13[(item.element.row_name, item.element.state)]
        assert item.fit.exponent == pytest.approx(exponent, rel=1e-9)
        assert item.fit.coefficient == pytest.approx(coefficient, rel=1e-8)
        assert item.exponent_agrees
    # the weights are the fitted exponents, here Eq. 3.13's (the source is exact power laws)
    expected = [EQ_3_13[(item.element.row_name, item.element.state)][1] for item in report.fits]
    np.testing.assert_allclose(report.model.weights, expected, rtol=1e-9)
    payload = report.to_dict()
    json.dumps(payload, allow_nan=False)  # strict JSON: no NaN
    assert payload["margins"]["simulated"] is None
    # a_m = 0.15 m: μ_peak from the rank-one closed form of this loop (tests/control/conftest.py)
    peak, frequency = closed_form_peak(report.model, THESIS_SPEED, Gains(*THESIS_GAINS))
    assert payload["mu_peak"] == pytest.approx(peak, rel=1e-6)
    assert payload["mu_peak_frequency"] == pytest.approx(frequency, rel=1e-3)


def test_designed_report_is_consistent():
    widths = np.linspace(0.1, 0.2, 5)
    gains = real_root_gains(0.15, -3.5)
    report = analyse_robustness(DesignedC(), widths, 0.15, 0.15, gains, duration=4.0,
                                initial_conditions=[(0.5, 0.0)])
    d = report.to_dict()
    a = d["margins"]["complex_independent"]
    assert a["margin"] == pytest.approx(1.0 / d["mu_peak"])
    assert a["mu_peak_frequency"] == d["mu_peak_frequency"] > 0
    # μ ≥ the real repeated value: independent complex perturbations include the real one
    assert d["margins"]["real_repeated"]["margin"] > a["margin"]
    assert d["margins"]["simulated"]["outcomes"]["collided"] == [0.0] * 5


@pytest.mark.parametrize(
    ("arguments", "needle"),
    [
        ({"half_widths": [0.1, 0.15, 0.2]}, r"half_widths=\[0.1, 0.15, 0.2\]: 3 distinct"),
        ({"half_widths": [0.1, 0.1, 0.15, 0.15, 0.2]}, "3 distinct width"),
        ({"half_widths": [0.03, 0.1, 0.15, 0.2]}, "half_widths=0.03: .*no room for the sensor"),
        ({"half_widths": [0.0375, 0.1, 0.15, 0.2]}, "half_widths=0.0375"),
        ({"nominal_half_width": 0.25}, r"nominal_half_width=0.25: must lie within .*0.1, 0.2"),
        ({"nominal_half_width": 0.09}, "nominal_half_width=0.09"),
        ({"gains": Gains(1.0, -1.0)}, r"gains=\(1.0, -1.0\): .*unstable"),
        ({"gains": Gains(-1.0, 2.0)}, "unstable"),
    ],
)
def test_bad_input(arguments, needle):
    call = {"source": DesignedC(), "half_widths": [0.1, 0.125, 0.15, 0.2],
            "nominal_half_width": 0.15, "speed": 0.15, "gains": Gains(-20.0, -3.5)}
    call.update(arguments)
    with pytest.raises(ParameterError, match=needle):
        analyse_robustness(**call)


def test_thesis_widths_must_leave_room_for_the_simulated_sensor():
    with pytest.raises(ParameterError, match="no room for the sensor"):
        analyse_robustness(ThesisC(), [0.03, 0.1, 0.15, 0.2], 0.15, THESIS_SPEED,
                           Gains(*THESIS_GAINS))
