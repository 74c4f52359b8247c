"""The tunnel's width as a filter state: the image family and the width-carrying UKF."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from electrolocation.assembly import assemble
from electrolocation.errors import ConfigError, ParameterError
from electrolocation.estimation.scaled import ScaledImageMap, ScaledUnscentedKalman, scaled_ukf
from electrolocation.field.analytic import Tunnel
from electrolocation.navigate import Navigator, SimulatedWorld, drive
from electrolocation.results.metrics import trajectory_metrics
from electrolocation.scenario import load_scenario
from electrolocation.testing import check_estimator


@pytest.fixture(scope="session")
def family(tunnel):
    """Image maps of tunnels 0.075–0.375 m half-width about the design's 0.15 m."""
    return scaled_ukf(tunnel.model, tunnel.sensor, speed=0.15).image_map


def test_family_matches_tunnels_between_its_widths(tunnel, family, rng):
    sensor = tunnel.sensor
    widths = np.exp(rng.uniform(np.log(0.09), np.log(0.33), 60))
    free = widths - sensor.radius - 3e-3
    lateral = rng.uniform(-0.5, 0.5, 60) * free
    heading = rng.uniform(-1.0, 1.0, 60)
    exact = np.array([Tunnel(half_width=a).image(sensor, np.array([[0.0, y, t]]))[0]
                      for a, y, t in zip(widths, lateral, heading, strict=True)])
    approx = family.images(np.column_stack([lateral, heading, np.log(widths)]))
    relative = np.abs(approx - exact).max(axis=1) / np.abs(exact).max(axis=1)
    assert np.max(relative) < 3e-3  # 12 widths, 0.075–0.375 m: about 0.2 % between them
    assert np.median(relative) < 3e-4


def test_meets_the_estimator_contract(tunnel, family):
    steps = [np.array([[0.0, 0.02, 0.1], [0.0, -0.05, -0.2], [0.0, 0.08, 0.3]])
             + np.array([0.0075, 0.001, 0.01]) * k for k in range(4)]
    images = tunnel.model.image(tunnel.sensor, np.concatenate(steps)).reshape(4, 3, -1)
    check_estimator(ScaledUnscentedKalman(family, 0.15, design_half_width=0.15,
                                          measurement_noise=3e-6), images=images)


def test_settles_off_its_design_width(tunnel, family):
    # the claim at the widest tunnel: 0.60 m, the estimator designed for 0.30 m,
    # from [0, 0.6 A, 0], [0, 0, 0.5], [0, −0.5 A, 0.3]: settled within 10 s, no collision
    a = 0.30
    model = dataclasses.replace(tunnel.model, half_width=a)
    poses = np.array([[0.0, 0.6 * a, 0.0], [0.0, 0.0, 0.5], [0.0, -0.5 * a, 0.3]])

    def run(estimator):
        navigator = Navigator(estimator, tunnel.controller, tunnel.vehicle)
        world = SimulatedWorld(model, tunnel.sensor, tunnel.vehicle, poses)
        recording = drive(navigator, world, steps=200, dt=0.05, record_images=False)
        runs = recording.trajectories(0.05 * np.arange(201),
                                      tunnel.reference.states(recording.poses))
        return [m["settling_time"] for m in trajectory_metrics(runs)], recording.collided

    filt = ScaledUnscentedKalman(family, 0.15, design_half_width=0.15)
    settling, collided = run(filt)
    assert not collided.any()
    assert all(t is not None and t <= 10.0 for t in settling)
    np.testing.assert_allclose(filt.half_width, a, rtol=0.01)
    # the designed WFI (C is 1/32 of its design value here) does not
    settling, _ = run(tunnel.estimator)
    assert any(t is None or t > 10.0 for t in settling)


def test_scenario_switch_and_its_checks():
    built = assemble(load_scenario("tunnel", ['estimator.kind="ukf"', "estimator.scale=true"]))
    assert isinstance(built.navigation_estimator, ScaledUnscentedKalman)
    with pytest.raises(ConfigError, match="scale"):
        assemble(load_scenario("tunnel", ['estimator.kind="nonlinear"',
                                          "estimator.scale=true"]))
    with pytest.raises(ParameterError):
        ScaledImageMap(lambda a: Tunnel(half_width=a), built.sensor, [0.1, 0.2, 0.3, 0.5])
