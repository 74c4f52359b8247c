"""Margin (d): the batched multi-width simulation equals separate runs; outcomes."""

import numpy as np
import pytest

from electrolocation.control.feedback import Gains, StaticFeedback, real_root_gains
from electrolocation.errors import GeometryError, ParameterError
from electrolocation.field import Tunnel
from electrolocation.jobs.robust import DesignedC, TunnelRow, simulate_widths
from electrolocation.navigate import ClosedLoop, LineReference
from electrolocation.sensor import RingSensor
from electrolocation.vehicle import Unicycle
from electrolocation.wfi import design

GAINS = real_root_gains(0.15, -3.5)


def test_tunnel_row_dispatches_by_band():
    sensor = RingSensor()
    tunnels = (Tunnel(0.1), Tunnel(0.2))
    row = TunnelRow(tunnels, spacing=50.0)
    local = np.array([[0.3, 0.02, 0.1], [1.0, -0.05, -0.2], [0.0, 0.0, 0.0]])
    poses = local + np.array([[0.0, 0, 0], [50.0, 0, 0], [50.0, 0, 0]])
    images = row.image(sensor, poses)
    np.testing.assert_allclose(images[0], tunnels[0].image(sensor, local[0]), rtol=1e-12)
    np.testing.assert_allclose(images[1:], tunnels[1].image(sensor, local[1:]), rtol=1e-12)
    np.testing.assert_allclose(row.clearance(poses, 0.0375),
                               [0.1 - 0.02 - 0.0375, 0.2 - 0.05 - 0.0375, 0.2 - 0.0375])
    with pytest.raises(GeometryError, match="outside the 2 tunnel band"):
        row.image(sensor, [[125.0, 0.0, 0.0]])


def test_batched_widths_equal_separate_runs():
    world = DesignedC()
    widths = [0.1, 0.2]
    conditions = [(0.5, 0.0), (0.0, 0.2)]
    batch = simulate_widths(world, 0.15, widths, 0.15, GAINS, duration=2.0,
                            initial_conditions=conditions)
    estimator = design(Tunnel(0.15, rtol=1e-9), world.sensor).estimator()
    for g, a in enumerate(widths):
        loop = ClosedLoop(Tunnel(a, rtol=1e-9), world.sensor, estimator, StaticFeedback(GAINS),
                          Unicycle(0.15), LineReference(), 0.05)
        free = a - world.sensor.radius
        alone = loop.simulate([[0.0, 0.5 * free, 0.0], [0.0, 0.0, 0.2]], 2.0,
                              record_images=False)
        rows = np.flatnonzero(batch.group == g)
        np.testing.assert_allclose(batch.trajectories.states[:, rows], alone.states,
                                   rtol=1e-9, atol=1e-11)
        assert batch.metrics[rows[0]]["initial_pose"] == pytest.approx([0.0, 0.5 * free, 0.0])


def test_outcomes_across_widths():
    # nominal and slightly wider settle; half the width makes the sampled loop chatter at the
    # turn-rate limit (the gains grow like (a/a_m)^-5); nothing collides
    sim = simulate_widths(DesignedC(), 0.15, [0.075, 0.15, 0.18], 0.15, GAINS, duration=24.0,
                          initial_conditions=[(0.5, 0.0)])
    assert list(sim.outcome[:, 0]) == ["not_converging", "settled", "settled"]
    assert not sim.collided.any()
    assert np.isnan(sim.worst_settling_time[0]) and 2.0 < sim.worst_settling_time[1] < 6.0
    edges = sim.edges(0.15)
    assert edges["lower_failed"] == pytest.approx(-0.5)
    assert edges["upper_failed"] is None and edges["upper_ok"] == pytest.approx(0.2)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"half_widths": [0.03, 0.15]}, "half_widths=0.03: .*no room for the sensor"),
        ({"nominal_half_width": 0.02}, "nominal_half_width=0.02"),
        ({"initial_conditions": [(1.0, 0.0)]}, "strictly between -1 and 1"),
        ({"duration": -1.0}, "duration=-1"),
    ],
)
def test_bad_input(kwargs, needle):
    arguments = {"world": DesignedC(), "nominal_half_width": 0.15, "half_widths": [0.1, 0.15],
                 "speed": 0.15, "gains": Gains(-20.0, -3.5)}
    arguments.update(kwargs)
    with pytest.raises(ParameterError, match=needle):
        simulate_widths(**arguments)
