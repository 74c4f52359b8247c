"""Static feedback: gains from poles, the closed loop of Eq. 3.10, stability warnings."""

import warnings

import numpy as np
import pytest

from electrolocation.control import (
    Gains,
    StaticFeedback,
    closed_loop,
    closed_loop_matrix,
    gains_from_poles,
    insulating_gains,
    real_root_gains,
)
from electrolocation.errors import ParameterError, StabilityWarning

U = 0.15


@pytest.mark.parametrize("poles", [(-1.0, -2.0), (-0.5 + 0.8j, -0.5 - 0.8j), (-3.0, -3.0)])
def test_gains_place_the_poles(poles):
    gains = gains_from_poles(U, poles)
    placed = np.sort_complex(closed_loop(U, gains).poles())
    np.testing.assert_allclose(placed, np.sort_complex(np.array(poles, dtype=complex)),
                               atol=1e-9)
    # characteristic polynomial s^2 - K_theta s - U K_y
    np.testing.assert_allclose(np.poly(closed_loop_matrix(U, gains)),
                               [1.0, -gains.k_theta, -U * gains.k_y], rtol=1e-12)


def test_closed_loop_matrix_is_eq_3_10():
    np.testing.assert_allclose(closed_loop_matrix(U, Gains(-20.0, -3.0)), [[0, U], [-20, -3]])


def test_real_root_rule_gives_a_double_pole():
    gains = real_root_gains(U, -3.5)
    assert gains.k_y == pytest.approx(-(3.5**2) / (4 * U))
    np.testing.assert_allclose(closed_loop(U, gains).poles(), [-1.75, -1.75], atol=1e-6)


def test_unstable_gains_warn_or_raise():
    controller = StaticFeedback(Gains(k_y=20.0, k_theta=-1.0))
    with pytest.warns(StabilityWarning, match="unstable"):
        controller.check_stability(U)
    with pytest.raises(ParameterError, match="unstable"):
        controller.check_stability(U, strict=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        StaticFeedback(Gains(-20.0, -3.0)).check_stability(U)


def test_insulating_gains_negate_and_scale():
    gains = insulating_gains(Gains(-20.0, -3.0), magnitude=2.0)
    assert (gains.k_y, gains.k_theta) == (40.0, 6.0)


def test_command_is_linear_with_feedforward():
    controller = StaticFeedback(Gains(-20.0, -3.0), feedforward=0.2)
    estimates = np.array([[0.01, 0.1], [0.0, 0.0]])
    np.testing.assert_allclose(controller.law(estimates), [-0.2 - 0.3 + 0.2, 0.2])


def test_controller_owns_its_integral_state():
    # K_i = 2: u_k = K q_k + K_i I_k with I_{k+1} = I_k + y_k dt, I_0 = 0, per trajectory
    controller = StaticFeedback(Gains(-20.0, -3.0), integral=2.0)
    controller.reset(2)
    dt = 0.1
    first = controller.command(np.array([[0.01, 0.0], [0.02, 0.0]]), dt=dt)
    np.testing.assert_allclose(first, [-0.2, -0.4])          # no integral yet
    # only trajectory 1 is stepped: trajectory 0 keeps its integral
    second = controller.command(np.array([[0.0, 0.0]]), dt=dt, index=np.array([1]))
    np.testing.assert_allclose(second, [2.0 * 0.02 * dt])
    np.testing.assert_allclose(controller.integral_state, [0.01 * dt, 0.02 * dt])
    controller.reset(2)
    np.testing.assert_array_equal(controller.integral_state, [0.0, 0.0])


def test_controller_refuses_command_before_reset():
    with pytest.raises(ParameterError, match="reset"):
        StaticFeedback(Gains(-20.0, -3.0)).command(np.zeros((1, 2)), dt=0.1)


def test_complex_poles_must_be_conjugate():
    with pytest.raises(ParameterError, match="conjugate"):
        gains_from_poles(U, (-1 + 1j, -2 + 0j))
