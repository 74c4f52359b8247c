"""Steady-state trajectories (Algorithm 2, §4.3.2) and the reference measured against them."""

import numpy as np
import pytest
from scipy.optimize import brentq

from electrolocation.errors import ParameterError
from electrolocation.field.analytic import Tunnel
from electrolocation.materials import PRESETS
from electrolocation.navigate.steady import (
    SteadyState,
    SteadyStateBranch,
    SteadyStateReference,
    steady_state_from_model,
    steady_state_trajectory,
)
from electrolocation.scene.builders import circle, plates_tunnel
from electrolocation.scene.scene import Scene
from electrolocation.sensor import RingSensor
from electrolocation.wfi import design


class Counted:
    """Synthetic estimates ``(ŷ, θ̂) = f(x, y, θ)`` that count poses and refuse blocked ones."""

    def __init__(self, function, clearance=None):
        self.function = function
        self.gap = clearance or (lambda p: np.full(len(p), 1.0))
        self.poses = 0

    def estimates(self, poses):
        poses = np.asarray(poses)
        assert poses.ndim == 2 and poses.shape[1] == 3
        assert np.all(self.gap(poses) > 0.0), "evaluated a pose inside an obstacle"
        self.poses += len(poses)
        x, y, theta = poses.T
        return np.stack(self.function(x, y, theta), axis=-1)

    def clearance(self, poses):
        return self.gap(np.asarray(poses))

    def run(self, stations, **options):
        return steady_state_trajectory(self.estimates, self.clearance, stations, **options)


# --- analytic tunnels ---------------------------------------------------------------------------


def test_straight_tunnel_steady_state_is_the_centreline():
    model = Tunnel(half_width=0.15)
    sensor = RingSensor()
    estimator = design(model, sensor).estimator("designed")
    # an asymmetric range and an even scan, so neither the start nor a scan point is y = 0
    result = steady_state_from_model(model, sensor, estimator, [0.0, 0.1, 0.2, 0.3],
                                     lateral_range=(-0.06, 0.1), tolerance=1e-8, scan=12)
    assert len(result.branches) == 1
    branch = result.branches[0]
    assert branch.label == "A"
    np.testing.assert_allclose(branch.y, 0.0, atol=1e-6)
    np.testing.assert_allclose(branch.theta, 0.0, atol=1e-6)
    assert result.missing == ()
    assert result.evaluations > 0


def test_mixed_tunnel_offset_towards_the_insulating_wall():
    sensor = RingSensor(radius=0.075)
    estimator = design(Tunnel(half_width=0.5), sensor, rectify=True).estimator("mixed")
    model = Tunnel(half_width=0.5, upper="conductor", lower="insulator")
    result = steady_state_from_model(model, sensor, estimator, [0.0, 0.5, 1.0],
                                     lateral_range=(-0.3, 0.3), tolerance=1e-8)

    def lateral(y):
        return estimator(model.image(sensor, np.array([[0.0, y, 0.0]])))[0, 0]

    expected = brentq(lateral, -0.2, 0.2, xtol=1e-12)  # an independent root of ŷ(y) = 0
    assert expected < -0.005  # towards the insulating (lower) wall, clearly off the centre line
    # docs/physics.md records this offset as −18.3 mm in the 1 m tunnel: to its last digit
    assert expected == pytest.approx(-0.0183, abs=5e-5)
    assert len(result.branches) == 1
    np.testing.assert_allclose(result.branches[0].y, expected, atol=1e-6)
    np.testing.assert_allclose(result.branches[0].theta, 0.0, atol=1e-6)


# --- synthetic estimates ------------------------------------------------------------------------


def test_two_roots_give_two_branches():
    def f(x, y, theta):
        c = 0.05 + 0.05 * x
        return (y - c) * (y + c) * (1.0 + x), theta - 0.1 * x

    stations = np.linspace(0.0, 1.0, 6)
    result = Counted(f).run(stations, lateral_range=(-0.3, 0.3), tolerance=1e-9)
    assert len(result.branches) == 2
    c = 0.05 + 0.05 * stations
    upper = [b for b in result.branches if b.y[0] > 0]
    lower = [b for b in result.branches if b.y[0] < 0]
    assert len(upper) == len(lower) == 1
    np.testing.assert_allclose(upper[0].y, c, atol=1e-7)
    np.testing.assert_allclose(lower[0].y, -c, atol=1e-7)
    for branch in result.branches:
        np.testing.assert_allclose(branch.theta, 0.1 * stations, atol=1e-8)
    assert {b.label for b in result.branches} == {"A", "B"}


def test_progress_bar_does_not_change_the_result():
    def f(x, y, theta):
        c = 0.05 + 0.05 * x
        return (y - c) * (y + c), theta - 0.1 * x

    stations = np.linspace(0.0, 1.0, 4)
    quiet = Counted(f).run(stations, lateral_range=(-0.3, 0.3), tolerance=1e-9)
    shown = Counted(f).run(stations, lateral_range=(-0.3, 0.3), tolerance=1e-9, progress=True)
    assert len(shown.branches) == len(quiet.branches) == 2
    for a, b in zip(quiet.branches, shown.branches, strict=True):
        assert a.label == b.label
        np.testing.assert_array_equal(a.y, b.y)
        np.testing.assert_array_equal(a.theta, b.theta)
    assert shown.missing == quiet.missing
    assert shown.evaluations == quiet.evaluations


def test_converges_only_when_both_estimates_are_small():
    # ŷ vanishes at the continued start, θ̂ does not: the printed "and" loop would stop at once
    counted = Counted(lambda x, y, theta: (y - 0.05, theta - 0.2 * x))
    stations = [0.0, 0.5, 1.0, 1.5]
    result = counted.run(stations, lateral_range=(-0.2, 0.2), tolerance=1e-6)
    assert len(result.branches) == 1
    np.testing.assert_allclose(result.branches[0].y, 0.05, atol=1e-6)
    np.testing.assert_allclose(result.branches[0].theta, 0.2 * np.array(stations), atol=1e-6)
    assert result.evaluations == counted.poses


def test_stations_without_a_root_are_reported_missing():
    counted = Counted(lambda x, y, theta: (y - 0.5 * x, theta))
    stations = [0.0, 0.1, 0.2, 0.3, 0.5, 0.6]
    result = counted.run(stations, lateral_range=(-0.2, 0.2), tolerance=1e-8)
    assert len(result.branches) == 1
    branch = result.branches[0]
    np.testing.assert_allclose(branch.y[:4], 0.5 * np.array(stations[:4]), atol=1e-7)
    assert np.all(np.isnan(branch.y[4:]))
    assert [x for x, _ in result.missing] == [0.5, 0.6]
    for _, reason in result.missing:
        assert "no sign change of ŷ across [-0.2, 0.2] m" in reason
    text = result.report()
    assert "branch A: x in [0, 0.3] m (4 station(s))" in text
    assert "missing x = 0.5 m" in text


def test_a_pole_is_not_a_root():
    # ŷ changes sign through ±∞ at y = 0.05 and through 0 at y = −0.1
    counted = Counted(lambda x, y, theta: ((y + 0.1) / (y - 0.05), theta))
    result = counted.run([0.0, 0.1], lateral_range=(-0.2, 0.2), scan=40, tolerance=1e-7)
    assert len(result.branches) == 1
    np.testing.assert_allclose(result.branches[0].y, -0.1, atol=1e-6)

    only_pole = Counted(lambda x, y, theta: (1.0 / (y - 0.05), theta))
    result = only_pole.run([0.0], lateral_range=(-0.2, 0.2), scan=40)
    assert result.branches == ()
    assert "rejected" in result.missing[0][1]


def test_blocked_poses_are_never_evaluated_and_break_brackets():
    # an obstacle band around y = 0.1 where ŷ jumps sign; the root is at y = −0.05
    def gap(poses):
        return np.abs(poses[:, 1] - 0.1) - 0.03

    counted = Counted(lambda x, y, theta: (np.where(y < 0.1, y + 0.05, -1.0), theta), gap)
    result = counted.run([0.0, 0.1], lateral_range=(-0.2, 0.2))
    assert len(result.branches) == 1
    np.testing.assert_allclose(result.branches[0].y, -0.05, atol=1e-4)

    blocked = Counted(lambda x, y, theta: (y, theta), lambda p: np.full(len(p), -1.0))
    result = blocked.run([0.0], lateral_range=(-0.2, 0.2))
    assert blocked.poses == 0
    assert "within min_clearance" in result.missing[0][1]


def test_heading_solved_per_scanned_position():
    # ŷ depends on θ: the sign change of ŷ(y, 0) is at y = 0, that of ŷ(y, θ*(y)) is not
    counted = Counted(lambda x, y, theta: (y - 0.1 * theta, theta - 0.2 - y))
    result = counted.run([0.0], lateral_range=(-0.2, 0.2), tolerance=1e-9)
    # root of y = 0.1 θ, θ = 0.2 + y: y = 0.02 / 0.9, θ = 0.2 / 0.9
    np.testing.assert_allclose(result.branches[0].y, 0.02 / 0.9, atol=1e-8)
    np.testing.assert_allclose(result.branches[0].theta, 0.2 / 0.9, atol=1e-8)


# --- a cylinder in the middle of a BEM tunnel ---------------------------------------------------


@pytest.fixture(scope="module")
def cylinder_model():
    from electrolocation.field.bem import BemModel

    tunnel = plates_tunnel(0.25, length=0.6)
    cylinder = circle((0.0, 0.0), 0.03, PRESETS["aluminium"], "cylinder")
    scene = Scene((*tunnel.obstacles, cylinder), tunnel.water, tunnel.frequency, "cylinder")
    return BemModel(scene, panel_size=0.01)


def test_two_branches_either_side_of_a_cylinder(cylinder_model):
    sensor = RingSensor()
    estimator = design(Tunnel(half_width=0.25), sensor).estimator("designed")
    result = steady_state_from_model(cylinder_model, sensor, estimator, [-0.02, 0.02],
                                     lateral_range=(-0.2, 0.2), scan=11)
    assert len(result.branches) == 2, result.report()
    left, right = sorted(result.branches, key=lambda b: -b.y[0])
    assert np.all(left.valid) and np.all(right.valid)
    assert np.all(left.y > 0.07) and np.all(right.y < -0.07)  # clear of the cylinder
    np.testing.assert_allclose(left.y, -right.y, atol=3e-3)
    np.testing.assert_allclose(left.theta, -right.theta, atol=2e-2)
    # the found points really are steady states
    poses = np.array([[x, b.y[k], b.theta[k]] for b in result.branches
                      for k, x in enumerate(result.stations)])
    q = estimator(cylinder_model.image(sensor, poses))
    assert np.all(np.abs(q) <= 1e-3)


# --- the reference ------------------------------------------------------------------------------


def _steady(stations, *branches):
    items = tuple(SteadyStateBranch(label, np.asarray(y, float), np.asarray(t, float))
                  for label, (y, t) in zip("ABC", branches, strict=False))
    return SteadyState(np.asarray(stations, float), items)


def test_reference_straight_branch():
    x = np.linspace(0.0, 1.0, 5)
    reference = SteadyStateReference(_steady(x, (np.full(5, 0.1), np.zeros(5))))
    np.testing.assert_allclose(reference.states(np.array([0.3, 0.13, 0.2])), [0.03, 0.2])
    poses = np.array([[[0.5, 0.05, -0.1], [2.0, 0.1, 3.0]], [[-1.0, 0.2, 0.0], [np.nan, 0, 0]]])
    states = reference.states(poses)
    assert states.shape == (2, 2, 2)
    np.testing.assert_allclose(states[0, 0], [-0.05, -0.1])
    np.testing.assert_allclose(states[0, 1], [0.0, 3.0])  # beyond the end: extended line
    np.testing.assert_allclose(states[1, 0], [0.1, 0.0])
    assert np.all(np.isnan(states[1, 1]))
    point = reference.operating_point
    assert (float(point.x), float(point.y), float(point.theta)) == (0.0, 0.1, 0.0)
    assert reference.turn_rate(0.5) == 0.0


def test_reference_diagonal_branch_is_left_positive():
    x = np.linspace(0.0, 1.0, 3)
    reference = SteadyStateReference(_steady(x, (x, np.full(3, np.pi / 4))))
    # a point up-left of the line y = x is to the left of the direction (1, 1)
    up_left = reference.states(np.array([0.4, 0.6, np.pi / 4]))
    np.testing.assert_allclose(up_left, [0.2 / np.sqrt(2), 0.0], atol=1e-12)
    down_right = reference.states(np.array([0.6, 0.4, 0.0]))
    np.testing.assert_allclose(down_right, [-0.2 / np.sqrt(2), -np.pi / 4], atol=1e-12)


def test_reference_interpolates_heading_and_picks_the_nearest_branch():
    x = np.array([0.0, 1.0, 2.0])
    branch_a = (np.array([0.1, 0.1, np.nan]), np.array([0.0, 0.2, np.nan]))
    branch_b = (np.array([np.nan, -0.1, -0.1]), np.array([np.nan, 0.0, 0.0]))
    reference = SteadyStateReference(_steady(x, branch_a, branch_b))
    states = reference.states(np.array([[0.5, 0.12, 0.0], [1.5, -0.08, 0.0],
                                        [1.0, 0.01, 0.0], [1.0, -0.01, 0.0]]))
    np.testing.assert_allclose(states[0], [0.02, -0.1], atol=1e-12)  # θ_ss = 0.1 halfway
    np.testing.assert_allclose(states[1], [0.02, 0.0], atol=1e-12)
    np.testing.assert_allclose(states[2], [-0.09, -0.2], atol=1e-12)  # nearer branch A
    np.testing.assert_allclose(states[3], [0.09, 0.0], atol=1e-12)  # nearer branch B


# --- validation ---------------------------------------------------------------------------------


def _identity(poses):
    return np.asarray(poses)[:, 1:]


def _free(poses):
    return np.ones(len(poses))


@pytest.mark.parametrize(
    ("parameter", "stations", "options"),
    [
        ("stations", [0.0, 0.0, 1.0], {}),
        ("stations", [1.0, 0.5], {}),
        ("stations", [], {}),
        ("stations", [0.0, np.nan], {}),
        ("lateral_range", [0.0], {"lateral_range": (0.1, 0.1)}),
        ("lateral_range", [0.0], {"lateral_range": (0.2, -0.2)}),
        ("lateral_range", [0.0], {"lateral_range": lambda x: (0.1, -0.1)}),
        ("tolerance", [0.0], {"tolerance": 0.0}),
        ("tolerance", [0.0], {"tolerance": -1e-4}),
        ("scan", [0.0], {"scan": 2}),
        ("max_iterations", [0.0], {"max_iterations": 0}),
        ("min_clearance", [0.0], {"min_clearance": -0.01}),
        ("heading_span", [0.0], {"heading_span": 4.0}),
        ("max_jump", [0.0], {"max_jump": 0.0}),
    ],
)
def test_invalid_options_name_the_parameter(parameter, stations, options):
    options = {"lateral_range": (-0.1, 0.1), **options}
    with pytest.raises(ParameterError) as info:
        steady_state_trajectory(_identity, _free, stations, **options)
    assert info.value.parameter == parameter


def test_invalid_callables_and_results():
    with pytest.raises(ParameterError) as info:
        steady_state_trajectory(None, _free, [0.0], lateral_range=(-0.1, 0.1))
    assert info.value.parameter == "estimates"
    with pytest.raises(ParameterError) as info:
        steady_state_trajectory(lambda p: np.zeros(len(p)), _free, [0.0],
                                lateral_range=(-0.1, 0.1))
    assert info.value.parameter == "estimates"
    with pytest.raises(ParameterError) as info:
        steady_state_trajectory(_identity, lambda p: 1.0, [0.0], lateral_range=(-0.1, 0.1))
    assert info.value.parameter == "clearance"
    with pytest.raises(ParameterError) as info:
        SteadyStateReference(_steady([0.0, 1.0], (np.full(2, np.nan), np.full(2, np.nan))))
    assert info.value.parameter == "steady"
    reference = SteadyStateReference(_steady([0.0, 1.0], (np.zeros(2), np.zeros(2))))
    with pytest.raises(ParameterError) as info:
        reference.states(np.zeros((4, 2)))
    assert info.value.parameter == "poses"
