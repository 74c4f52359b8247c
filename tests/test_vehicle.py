import numpy as np
import pytest

from electrolocation.errors import ParameterError
from electrolocation.vehicle import Unicycle


def test_constant_turn_rate_traces_the_exact_circle():
    vehicle = Unicycle(speed=0.15, turn_rate_limit=10.0)
    poses = np.zeros((1, 3))
    # one full turn in 7 uneven steps lands exactly back at the start
    for dt in np.diff(np.linspace(0, 2 * np.pi, 8)):
        poses = vehicle.step(poses, np.array([1.0]), dt)
    np.testing.assert_allclose(poses, [[0.0, 0.0, 0.0]], atol=1e-12)
    half = vehicle.step(np.zeros((1, 3)), np.array([1.0]), np.pi)
    np.testing.assert_allclose(half, [[0.0, 0.3, np.pi]], atol=1e-12)


def test_zero_turn_rate_is_a_straight_line_and_batches():
    vehicle = Unicycle(speed=0.2)
    poses = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, np.pi / 2]])
    moved = vehicle.step(poses, np.zeros(2), 0.5)
    np.testing.assert_allclose(moved, [[0.1, 0.0, 0.0], [1.0, 1.1, np.pi / 2]], atol=1e-15)


def test_turn_rate_is_limited():
    vehicle = Unicycle(speed=0.1, turn_rate_limit=np.pi / 2)
    moved = vehicle.step(np.zeros((2, 3)), np.array([10.0, -10.0]), 0.1)
    np.testing.assert_allclose(moved[:, 2], [np.pi / 20, -np.pi / 20])


def test_bad_vehicle_parameters():
    with pytest.raises(ParameterError, match="speed"):
        Unicycle(speed=0.0)
    with pytest.raises(ParameterError, match="turn_rate_limit"):
        Unicycle(turn_rate_limit=-1.0)
