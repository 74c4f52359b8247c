"""The closed-loop engine: exact-feedback eigenvalues, batching, collisions, metrics, scenarios."""

from dataclasses import dataclass

import numpy as np
import pytest

from electrolocation import RingSensor
from electrolocation.assembly import assemble
from electrolocation.control import Gains, StaticFeedback, gains_from_poles
from electrolocation.field import Tunnel
from electrolocation.navigate import ClosedLoop, LineReference, Trajectories
from electrolocation.results import trajectory_metrics
from electrolocation.scenario import load_scenario
from electrolocation.vehicle import Unicycle
from electrolocation.wfi import Estimator, design

SENSOR = RingSensor()


@dataclass(frozen=True)
class StateReadout:
    """A 'field model' whose image carries the exact state (y, θ) in receptors 0 and 1."""

    half_width: float = 1.0

    def image(self, sensor, poses):
        poses = np.asarray(poses)
        image = np.zeros((*poses.shape[:-1], sensor.receptors))
        image[..., 0] = poses[..., 1]
        image[..., 1] = poses[..., 2]
        return image

    def clearance(self, poses, radius):
        return self.half_width - np.abs(np.asarray(poses)[..., 1]) - radius


def _exact_estimator(m=16):
    weights = np.zeros((2, m))
    weights[0, 0] = weights[1, 1] = 1.0
    return Estimator(weights=weights, reference=np.zeros(m))


def test_exact_state_feedback_decays_at_the_eq_3_10_eigenvalues():
    speed = 0.15
    gains = gains_from_poles(speed, (-1.0, -2.5))
    loop = ClosedLoop(StateReadout(), SENSOR, _exact_estimator(), StaticFeedback(gains),
                      Unicycle(speed, turn_rate_limit=100.0), LineReference(), 0.002)
    result = loop.simulate(np.array([[0.0, 1e-4, 0.0]]), 8.0)
    y = result.states[:, 0, 0]
    t = result.time
    late = (t > 4.0) & (t < 8.0)
    slope = np.polyfit(t[late], np.log(np.abs(y[late])), 1)[0]
    assert slope == pytest.approx(-1.0, rel=1e-2)  # the slow pole dominates late


def test_batched_and_single_runs_agree():
    tunnel = Tunnel(0.15)
    estimator = design(tunnel, SENSOR).estimator()
    loop = ClosedLoop(tunnel, SENSOR, estimator,
                      StaticFeedback(gains_from_poles(0.15, (-1.5, -2.0))), Unicycle(0.15),
                      LineReference(), 0.05)
    starts = np.array([[0.0, 0.05, 0.0], [0.0, -0.03, 0.3], [0.1, 0.0, -0.4]])
    batch = loop.simulate(starts, 3.0)
    for i, start in enumerate(starts):
        single = loop.simulate(start[None], 3.0)
        # equal up to the reassociation of sums in batched BLAS products
        np.testing.assert_allclose(batch.poses[:, i], single.poses[:, 0], rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(batch.estimates[:, i], single.estimates[:, 0], rtol=1e-9,
                                   atol=1e-14)


def test_collision_stops_a_trajectory():
    tunnel = Tunnel(0.15)
    estimator = design(tunnel, SENSOR).estimator()
    loop = ClosedLoop(tunnel, SENSOR, estimator, StaticFeedback(Gains(0.0, 0.0)),
                      Unicycle(0.15), LineReference(), 0.05)
    result = loop.simulate(np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.0]]), 5.0)
    assert result.collided.tolist() == [True, False]
    metrics = trajectory_metrics(result)
    assert metrics[0]["min_clearance"] <= 0.0 and metrics[0]["settling_time"] is None
    # the collision happens when the disc edge reaches the wall: y = a - R along a 0.5 rad line
    expected = (0.15 - SENSOR.radius) / (0.15 * np.sin(0.5))
    assert metrics[0]["collision_time"] == pytest.approx(expected, abs=0.05 + 1e-9)
    after = result.time > metrics[0]["collision_time"]
    assert np.all(np.isnan(result.poses[after, 0]))


def test_metrics_on_a_constructed_trajectory():
    time = np.linspace(0.0, 10.0, 101)
    lateral = 0.05 * np.exp(-time)  # crosses 5 mm at t = ln 10
    states = np.stack([lateral, np.zeros_like(time)], axis=-1)[:, None, :]
    poses = np.concatenate([np.zeros_like(states[..., :1]), states], axis=-1)
    trajectories = Trajectories(time=time, poses=poses, states=states, estimates=states,
                                commands=np.zeros((101, 1)), clearance=np.ones((101, 1)),
                                images=None, collided=np.array([False]))
    row = trajectory_metrics(trajectories)[0]
    first_inside = time[np.argmax(lateral < 5e-3)]
    assert row["settling_time"] == pytest.approx(first_inside)
    assert row["final_lateral_error"] == pytest.approx(0.05 * np.exp(-10.0))
    assert row["steady_state_offset"] == pytest.approx(np.mean(lateral[time >= 8.0]))


def test_builtin_tunnel_scenario_converges_without_collision():
    scenario = load_scenario("tunnel")
    assembly = assemble(scenario)
    result = assembly.loop.simulate(scenario.simulation.initial_poses,
                                    scenario.simulation.duration)
    rows = trajectory_metrics(result)
    assert len(rows) >= 4
    for row in rows:
        assert not row["collided"]
        assert abs(row["final_lateral_error"]) < 5e-3
        assert abs(row["final_heading_error"]) < np.radians(2)


def test_arena_needs_feedforward_to_remove_the_offset():
    with_ff = load_scenario("arena")
    without = load_scenario("arena", ["controller.feedforward=false"])
    offsets = {}
    for name, scenario in (("with", with_ff), ("without", without)):
        assembly = assemble(scenario)
        result = assembly.loop.simulate(scenario.simulation.initial_poses[:2], 30.0)
        rows = trajectory_metrics(result)
        assert not any(row["collided"] for row in rows)
        offsets[name] = [row["steady_state_offset"] for row in rows]
        if name == "without":
            # in steady state the feedback alone must supply the turn rate U / r, so the
            # estimate settles where K_y y-hat = U / r (§3.5.2's steady offset)
            k_y = assembly.controller.gains.k_y
            radius = 0.4 - result.states[-1, :, 0]
            np.testing.assert_allclose(k_y * result.estimates[-1, :, 0], 0.15 / radius,
                                       rtol=1e-3)
    assert max(abs(o) for o in offsets["with"]) < 1e-3
    # outward (negative, towards the wall) by about a centimetre
    assert all(-0.03 < o < -0.005 for o in offsets["without"])
