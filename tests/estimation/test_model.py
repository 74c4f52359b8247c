"""The image map against the field model it tabulates, and the relative unicycle step."""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.errors import DesignError, ParameterError
from electrolocation.estimation import ImageMap, relative_step
from electrolocation.field.analytic import Tunnel
from electrolocation.vehicle import Unicycle


def _model_images(tunnel, states):
    states = np.asarray(states)
    return tunnel.model.image(tunnel.sensor,
                              np.column_stack([np.zeros(len(states)), states]))


def test_lateral_range_is_where_the_disc_keeps_the_margin(tunnel, image_map):
    # walls at ±0.15 m, disc radius 0.0375 m, margin 2 mm: |y| ≤ 0.1105 m
    low, high = image_map.lateral_range
    expected = 0.15 - tunnel.sensor.radius - 2e-3
    assert high == pytest.approx(expected, abs=1e-9)
    assert low == pytest.approx(-expected, abs=1e-9)


def test_interpolated_images_match_the_model(tunnel, image_map, rng):
    # random states over the whole circle of headings; errors far below 1 µV of noise
    states = np.column_stack([rng.uniform(-0.09, 0.09, 300), rng.uniform(-np.pi, np.pi, 300)])
    exact = _model_images(tunnel, states)
    assert np.max(np.abs(image_map.images(states) - exact)) < 1e-8
    near = np.column_stack([rng.uniform(0.09, 0.1105, 200), rng.uniform(-1.5, 1.5, 200)])
    exact = _model_images(tunnel, near)
    error = np.abs(image_map.images(near) - exact)
    assert np.max(error) < 2e-6
    assert np.max(error / np.abs(exact).max(axis=1, keepdims=True)) < 1e-3


def test_jacobian_matches_finite_differences_of_the_model(tunnel, image_map, rng):
    states = np.column_stack([rng.uniform(-0.08, 0.08, 40), rng.uniform(-1.0, 1.0, 40)])
    _, jacobian = image_map.linearise(states)
    for column, step in enumerate((1e-6, 1e-6)):
        shift = np.zeros(2)
        shift[column] = step
        fd = (_model_images(tunnel, states + shift)
              - _model_images(tunnel, states - shift)) / (2 * step)
        scale = np.abs(fd).max()
        assert np.max(np.abs(jacobian[..., column] - fd)) < 1e-3 * scale


def test_heading_is_periodic(image_map):
    states = np.array([[0.03, 0.4], [-0.05, -2.0]])
    np.testing.assert_allclose(image_map.images(states + np.array([0.0, 2 * np.pi])),
                               image_map.images(states), atol=1e-15)


def test_relative_step_is_the_unicycle_about_a_straight_line(rng):
    # the reference is the x axis at heading 0, so relative states are the world's (y, θ)
    vehicle = Unicycle(speed=0.15, turn_rate_limit=10.0)
    poses = np.column_stack([np.zeros(50), rng.uniform(-0.1, 0.1, 50),
                             rng.uniform(-1.0, 1.0, 50)])
    turns = np.concatenate([rng.uniform(-2.0, 2.0, 49), [0.0]])
    moved = vehicle.step(poses, turns, 0.05)
    stepped = relative_step(poses[:, 1:], turns, 0.15, 0.05)
    np.testing.assert_allclose(stepped, moved[:, 1:], atol=1e-12)


def test_bad_arguments_are_rejected(tunnel):
    with pytest.raises(ParameterError):
        ImageMap("not a model", tunnel.sensor)
    with pytest.raises(ParameterError):
        ImageMap(tunnel.model, tunnel.sensor, lateral_points=3)
    with pytest.raises(DesignError):
        # the sensor disc (radius 0.0375 m) does not fit a 0.04 m wide tunnel with margin
        ImageMap(Tunnel(half_width=0.039), tunnel.sensor)
