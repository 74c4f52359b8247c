"""The built-in scenarios of Chapters 4 and 5, the scene environment and the mixed-tunnel
behaviour (issue: environments)."""

import json

import numpy as np
import pytest

from electrolocation.assembly import assemble, settled_point
from electrolocation.cli import main
from electrolocation.control.feedback import Gains, calibrated_gains
from electrolocation.errors import AccuracyWarning, ConfigError, DesignError
from electrolocation.field.analytic import Tunnel
from electrolocation.results import metrics_with_convergence
from electrolocation.scenario import builtin_scenarios, load_scenario
from electrolocation.sensor import RingSensor
from electrolocation.wfi import design

CASES = ("conductive", "insulating", "mixed")
# the text's experiments; its fields with its WFI navigator are the "-wfi" scenarios
CHAPTER_4 = ([f"{kind}-{case}" for kind in ("tunnel", "corridor") for case in CASES]
             + [f"field-{case}-wfi" for case in CASES])
CHAPTER_5 = ([f"tank-{kind}-{case}" for kind in ("tunnel", "corridor") for case in CASES]
             + [f"tank-field-{case}-wfi" for case in CASES])


def test_every_environment_of_the_issue_is_built_in_and_valid():
    names = builtin_scenarios()
    for name in CHAPTER_4 + CHAPTER_5:
        assert name in names
        scenario = load_scenario(name)
        assert scenario.source.startswith("dissertation §")
        starts = np.array(scenario.simulation.initial_poses)
        # lateral and angular offsets varied separately, as in the text
        assert np.any((starts[:, 1] != 0) & (starts[:, 2] == 0))
        assert np.any((starts[:, 1] == 0) & (starts[:, 2] != 0))
        case = name.removesuffix("-wfi").rsplit("-", 1)[1]
        if case == "insulating":
            assert scenario.controller.environment == "insulating"
        if case == "mixed":
            assert scenario.estimator.extraction == "mixed"
            assert scenario.controller.calibration is not None
        if name.startswith("tank-"):
            assert scenario.vehicle.speed == 0.05
            assert scenario.simulation.control_period * scenario.vehicle.speed == 0.0125


@pytest.mark.parametrize("prefix", ["", "tank-"])
@pytest.mark.parametrize("case", CASES)
def test_the_field_scenarios_run_the_clutter_navigator_on_the_text_field(prefix, case):
    name = f"{prefix}field-{case}"
    shipped = load_scenario(name)
    text = load_scenario(f"{name}-wfi")
    assert shipped.estimator.kind == "gap" and text.estimator.kind == "wfi"
    assert shipped.controller.environment == "conductive"  # material-blind estimate
    # the same field, ring, speed and starts as the text's experiment
    assert shipped.environment == text.environment and shipped.sensor == text.sensor
    assert shipped.vehicle.speed == text.vehicle.speed
    assert shipped.simulation.initial_poses == text.simulation.initial_poses
    assert shipped.simulation.control_period == text.simulation.control_period


def test_a_scene_environment_needs_an_analytic_design_environment():
    with pytest.raises(ConfigError, match=r"estimator\.design"):
        assemble(load_scenario("tank-tunnel-conductive", ["estimator.design=false"]))


def test_calibrated_gains_invert_a_known_linear_response():
    J = np.array([[2.0, 0.3], [-0.1, -5.0]])

    def estimates(poses):
        return (poses[:, 1:] - [0.01, 0.0]) @ J.T

    gains, found = calibrated_gains(Gains(-4.0, -3.0), estimates, np.array([0.0, 0.01, 0.0]))
    np.testing.assert_allclose(found, J, rtol=1e-8)
    np.testing.assert_allclose(gains.as_array() @ J, [-4.0, -3.0], rtol=1e-10)
    with pytest.raises(DesignError):
        calibrated_gains(Gains(-4.0, -3.0), lambda p: np.zeros((len(p), 2)), np.zeros(3))


def test_calibration_on_an_insulating_tunnel_is_the_sign_change_of_3_6_1():
    sensor = RingSensor(radius=0.075)
    estimator = design(Tunnel(0.5), sensor).estimator()
    model = Tunnel(0.5, boundary="insulator")
    point = settled_point(model, sensor, estimator, 0.5)
    assert abs(point[1]) < 1e-6
    gains, J = calibrated_gains(Gains(-4.5, -3.0), lambda p: estimator(model.image(sensor, p)),
                                point)
    assert J[0, 0] == pytest.approx(-1.0, abs=0.02) and J[1, 1] < -0.9
    assert gains.k_y > 0 and gains.k_theta > 0


def _mixed_estimates(orders):
    sensor = RingSensor(radius=0.075)
    estimator = design(Tunnel(0.5), sensor, rectify=True).estimator("mixed", orders)
    model = Tunnel(0.5, upper="conductor", lower="insulator")
    ys = np.linspace(-0.35, 0.35, 71)
    poses = np.column_stack([0 * ys, ys, np.full_like(ys, 0.1)])
    return estimator(model.image(sensor, poses))[:, 1]


def test_mixed_tunnel_heading_estimate_sign():
    """|image| with sin 4γ (the text's choice) reverses the heading estimate near the settled
    line of a mixed tunnel; sin 2γ keeps one sign everywhere (docs/environments.md)."""
    assert np.all(_mixed_estimates((1, 2)) > 0)
    four = _mixed_estimates((1, 4))
    assert np.any(four > 0) and np.any(four < 0)


def test_tunnel_mixed_settles_towards_the_insulating_wall():
    scenario = load_scenario("tunnel-mixed")
    assert scenario.environment.lower == "insulator"
    trajectories = assemble(scenario).loop.simulate(
        np.array(scenario.simulation.initial_poses), scenario.simulation.duration)
    rows = metrics_with_convergence(trajectories)
    offsets = np.array([row["steady_state_offset"] for row in rows])
    assert not trajectories.collided.any()
    assert np.all(offsets < -0.01)  # towards the lower, insulating wall
    assert np.ptp(offsets) < 2e-3   # the same line from every start
    # and it is where the estimates vanish
    a = assemble(scenario)
    point = settled_point(a.model, a.sensor, a.estimator, 0.5)
    assert offsets.mean() == pytest.approx(point[1], abs=1e-3)


@pytest.mark.parametrize("name", ["tunnel-conductive", "tunnel-insulating"])
def test_chapter_4_tunnels_centre_without_collision(name):
    scenario = load_scenario(name)
    trajectories = assemble(scenario).loop.simulate(
        np.array(scenario.simulation.initial_poses), scenario.simulation.duration)
    rows = metrics_with_convergence(trajectories)
    assert all(row["converged"] and not row["collided"] for row in rows)


def test_run_tunnel_mixed_reports_the_settled_offset(tmp_path, capsys):
    out = tmp_path / "mixed"
    status = main(["run", "tunnel-mixed", "--out", str(out), "--no-figures"])
    summary = json.loads((out / "summary.json").read_text())
    # it settles off the centre line, so by the 5 mm / 2° rule it has not converged: exit 1
    assert summary["all_converged"] is False and status == 1
    assert summary["settled_offset"] < -0.01
    assert summary["any_collided"] is False
    assert "settled lateral offset" in capsys.readouterr().out


def test_a_tank_scenario_runs_from_the_cli_with_a_composite_figure(tmp_path, check_png,
                                                                   monkeypatch):
    out = tmp_path / "tank"
    # an empty cache: the run uses the direct BEM and says how to build the fast table
    monkeypatch.setenv("ELECTROLOCATION_CACHE", str(tmp_path / "cache"))
    with pytest.warns(UserWarning, match="no cached fast model of scene 'tank-tunnel'"):
        status = main(["run", "tank-tunnel-mixed", "--out", str(out), "--quiet",
                       "--set", "environment.panel_size=0.02",
                       "--set", "simulation.initial_poses=[[-0.45, 0.03, 0.0]]"])
    summary = json.loads((out / "summary.json").read_text())
    # exit 1 is the convergence verdict (it settles at an offset), not a failure to run
    assert status == (0 if summary["all_converged"] is not False else 1)
    row = summary["trajectories"][0]
    assert row["finished"] and not row["collided"] and row["min_clearance"] > 0
    assert summary["settled_offset"] < 0  # towards the wooden (lower) wall
    check_png(out / "composite.png")  # its content: tests/plots/test_navigation_figures.py


def test_a_body_with_the_waters_own_material_is_invisible():
    from electrolocation.field.bem import BemModel
    from electrolocation.materials import PRESETS
    from electrolocation.scene import builders
    from electrolocation.scene.scene import Scene

    water = PRESETS["water"]
    scene = Scene((builders.circle((0.0, 0.2), 0.05, water, "water cylinder"),), water)
    with pytest.warns(UserWarning, match="every electric image is zero"):
        model = BemModel(scene)
    assert model.panels.count == 0


def test_a_corridor_run_measures_states_against_the_steady_state(tmp_path, check_png,
                                                                 monkeypatch):
    """A shortened tank corridor: Algorithm 2's branches are in summary.json and the actual
    states are measured against them (finite, small where the run settles)."""
    out = tmp_path / "corridor"
    monkeypatch.setenv("ELECTROLOCATION_CACHE", str(tmp_path / "cache"))
    # an empty cache: the direct BEM, and at these coarse 15 mm panels Algorithm 2's lateral
    # scan passes receptors within a panel length of the corridor's walls, which is reported
    with (pytest.warns(UserWarning, match="no cached fast model of scene 'tank-corridor'"),
          pytest.warns(AccuracyWarning, match=r"mm from (obstacle 'upper|a boundary)")):
        status = main(["run", "tank-corridor-conductive", "--out", str(out), "--quiet",
                       "--set", "environment.panel_size=0.015",
                       "--set", "reference.stations=[-0.5, -0.3, 0.05]",
                       "--set", "simulation.initial_poses=[[-0.5, 0.0, 0.0]]",
                       "--set", "simulation.duration=4.0"])
    summary = json.loads((out / "summary.json").read_text())
    # exit 1 is the convergence verdict of a shortened run, not a failure to run
    assert status == (0 if summary["all_converged"] is not False else 1)
    steady = summary["steady_state"]
    assert steady["branches"] and steady["branches"][0]["label"] == "A"
    assert steady["branches"][0]["x_range"][0] == pytest.approx(-0.5)
    row = summary["trajectories"][0]
    assert not row["collided"] and row["final_lateral_error"] is not None
    assert abs(row["final_lateral_error"]) < 0.03
    check_png(out / "composite.png")  # its content: tests/plots/test_navigation_figures.py
