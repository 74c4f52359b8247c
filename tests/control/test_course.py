"""The course governor: the heading off the course stays bounded; inside the bound it is silent."""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.control.course import CourseGovernor
from electrolocation.errors import ParameterError
from electrolocation.navigate import Navigator
from electrolocation.vehicle import Unicycle


class _Constant:
    """A controller that always asks for the same turn rate (turning round for ever)."""

    def __init__(self, rate: float) -> None:
        self.rate = rate

    def reset(self, count: int) -> None:
        self.count = count

    def command(self, estimates, *, dt, index):
        return np.full(len(index), self.rate)


class _Zero:
    receptors = 4

    def reset(self, count: int) -> None:
        self.count = count

    def estimate(self, images, *, dt, index, previous_commands):
        return np.zeros((len(index), 2))


def test_inside_the_limit_commands_pass_unchanged():
    governor = CourseGovernor(1.0, 6.0)
    commands = np.array([-3.0, -0.5, 0.0, 0.7, 3.0])
    headings = np.array([0.99, -0.5, 0.0, -1.0, 0.2])
    np.testing.assert_array_equal(governor.apply(commands, headings), commands)


def test_beyond_the_limit_the_command_turns_back_in_proportion():
    governor = CourseGovernor(1.0, 5.0, return_margin=0.2)
    out = governor.apply(np.array([2.0, -2.0, 2.0]), np.array([1.3, -1.1, -1.5]))
    np.testing.assert_allclose(out, [-5.0 * 0.5, 5.0 * 0.3, 5.0 * 0.7])


def test_a_controller_that_turns_round_is_held_near_the_limit():
    """Closed loop: a controller that asks for a full turn keeps the heading bounded."""
    vehicle = Unicycle(speed=0.5, turn_rate_limit=np.pi)
    dt, limit = 0.05, 1.3
    navigator = Navigator(_Zero(), _Constant(np.pi), vehicle,
                          course=CourseGovernor(limit, 6.0))
    navigator.reset(1)
    theta, largest = 0.0, 0.0
    for _ in range(400):
        command = navigator.step(np.zeros((1, 4)), dt)[0]
        theta += command * dt
        largest = max(largest, abs(theta))
        # the navigator's own integral is the heading the vehicle turned through
        np.testing.assert_allclose(navigator.course_headings[0], theta - command * dt)
    assert largest <= limit + np.pi * dt + 1e-12
    assert largest > limit  # it did reach the bound (the controller wanted to turn round)


def test_without_a_governor_the_same_controller_turns_round():
    vehicle = Unicycle(speed=0.5, turn_rate_limit=np.pi)
    navigator = Navigator(_Zero(), _Constant(np.pi), vehicle)
    navigator.reset(1)
    for _ in range(40):
        navigator.step(np.zeros((1, 4)), 0.05)
    assert navigator.course_headings[0] > np.pi - 0.2


@pytest.mark.parametrize(("name", "kwargs"), [
    ("heading_limit", {"heading_limit": 0.0, "return_gain": 1.0}),
    ("heading_limit", {"heading_limit": 3.2, "return_gain": 1.0}),
    ("return_gain", {"heading_limit": 1.0, "return_gain": -1.0}),
    ("return_margin", {"heading_limit": 1.0, "return_gain": 1.0, "return_margin": -0.1}),
])
def test_bad_parameters_are_named(name, kwargs):
    with pytest.raises(ParameterError, match=name):
        CourseGovernor(**kwargs)


def test_navigator_refuses_a_governor_of_another_type():
    with pytest.raises(ParameterError, match="course"):
        Navigator(_Zero(), _Constant(0.0), Unicycle(), course=1.3)
