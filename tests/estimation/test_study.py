"""The comparison harness, the scenario wiring and the figure."""

from __future__ import annotations

import json

import numpy as np
import pytest

from electrolocation.assembly import assemble
from electrolocation.cli import main
from electrolocation.errors import UnknownNameError
from electrolocation.estimation import ParticleFilter, UnscentedKalman
from electrolocation.jobs.estimators import STUDY_CASES, run_estimator_cases, run_estimator_study
from electrolocation.navigate import StaticEstimator
from electrolocation.noise import SensorNoise
from electrolocation.plots.estimation import error_against_noise_figure
from electrolocation.scenario import load_scenario

POSES = np.array([[0.0, 0.05, 0.0], [0.0, 0.0, 0.6], [0.0, -0.06, 0.0]])


@pytest.fixture(scope="module")
def study():
    """Seeded noisy tunnel runs: 0.3 and 1 mV per sample, 8 s, settled window from 4 s."""
    return run_estimator_study(load_scenario("tunnel"), controllers=("static",),
                               noise_levels=(3e-4, 1e-3), duration=8.0, settle_after=4.0,
                               particles=128, seed=4, initial_poses=POSES)


def _row(study, estimator, noise):
    (row,) = [r for r in study.rows if r.estimator == estimator and r.noise == noise]
    return row


@pytest.mark.parametrize("noise", [3e-4, 1e-3])
@pytest.mark.parametrize("kind", ["wfi-kalman", "ukf", "particle"])
def test_filters_at_least_as_accurate_as_static_wfi(study, kind, noise):
    wfi, filt = _row(study, "wfi", noise), _row(study, kind, noise)
    assert filt.settled_rms_theta <= wfi.settled_rms_theta
    assert filt.settled_rms_y <= wfi.settled_rms_y
    assert filt.collisions == 0


def test_model_based_filters_settle_under_a_millivolt(study):
    # the bar for `run tunnel` with 1 mV per sample: settled RMS ŷ ≤ 2 mm, θ̂ ≤ 2°
    row = _row(study, "ukf", 1e-3)
    assert row.settled_rms_y <= 2e-3
    assert row.settled_rms_theta <= np.radians(2.0)


def test_rows_cover_every_combination_and_replay(study):
    assert len(study.rows) == 2 * 5
    again = run_estimator_study(load_scenario("tunnel"), estimators=("ukf",),
                                controllers=("static",), noise_levels=(1e-3,), duration=8.0,
                                settle_after=4.0, seed=4, initial_poses=POSES)
    first = _row(study, "ukf", 1e-3)
    assert again.rows[0].settled_rms_y == first.settled_rms_y
    assert again.rows[0].max_theta == first.max_theta
    assert "| ukf | static | 1 |" in study.table()
    assert json.dumps(study.as_dict())


def test_a_row_is_what_run_gives_for_the_same_scenario(study):
    # the harness batches every combination into one world; each block must run exactly as
    # `electrolocation run` runs the scenario with [estimator] kind and [sensor.noise] set
    scenario = load_scenario("tunnel", [
        'estimator.kind="ukf"', "sensor.noise.noise=0.001", "simulation.seed=4"])
    runs = assemble(scenario).loop.simulate(POSES, 8.0, record_images=False)
    error = runs.estimates - runs.states
    late = runs.time >= 4.0
    row = _row(study, "ukf", 1e-3)
    assert np.sqrt(np.mean(error[late, :, 0] ** 2)) == pytest.approx(row.settled_rms_y,
                                                                     rel=1e-9)
    assert np.max(np.abs(error[..., 1])) == pytest.approx(row.max_theta, rel=1e-9)
    assert row.case == "tunnel" and row.finished == 0
    assert row.min_clearance == pytest.approx(np.nanmin(runs.clearance), rel=1e-12)


def test_cases_select_their_starts_and_unknown_cases_are_refused():
    assert set(STUDY_CASES) == {"tunnel", "corridor", "field"}
    tunnel = STUDY_CASES["tunnel"].load()
    assert len(tunnel.simulation.initial_poses) == 7
    corridor = STUDY_CASES["corridor"].load()
    full = load_scenario(STUDY_CASES["corridor"].scenario)
    assert corridor.environment.model == "scene" and corridor.reference.kind == "steady-state"
    assert corridor.simulation.initial_poses == [full.simulation.initial_poses[i]
                                                 for i in STUDY_CASES["corridor"].starts]
    field = STUDY_CASES["field"].load()
    assert field.environment.model == "scene" and field.reference.kind == "none"
    # starts given explicitly win over the case's selection
    one = STUDY_CASES["field"].load(["simulation.initial_poses=[[-0.5, 0.0, 0.0]]"])
    assert one.simulation.initial_poses == [(-0.5, 0.0, 0.0)]
    with pytest.raises(UnknownNameError, match="corridor"):
        run_estimator_cases(["coridor"])


def test_the_field_case_reports_what_is_defined_without_a_steady_state():
    # one start, one second in the tank's field of cylinders (boundary elements)
    (field,) = run_estimator_cases(
        ["field"], overrides=["simulation.initial_poses=[[-0.5, 0.05, 0.0]]"],
        estimators=("wfi", "ukf"), controllers=("static",), noise_levels=(0.0,),
        duration=1.0, settle_after=0.5)
    assert field.case == "field" and not field.steady_state and field.finish_x == 0.45
    for row in field.rows:
        assert np.isnan(row.rms_y) and np.isnan(row.settled_rms_theta)
        assert np.isnan(row.settling_time) and row.settled == 0
        assert row.collisions == 0 and row.finished == 0  # 5 cm of the 95 cm crossing
        # the start's clearance to the nearest cylinder, less what the first second took
        assert 0.0 < row.min_clearance < 0.2
    table = field.table()
    assert "| wfi | static | 0 | — | — |" in table and "| 0/1 |" in table
    assert json.dumps(field.as_dict())


def test_scenario_sections_build_the_navigator(tunnel):
    default = tunnel
    assert isinstance(default.navigation_estimator, StaticEstimator)
    assert default.navigation_controller is default.controller
    assert default.noise is None
    built = assemble(load_scenario("tunnel", [
        'estimator.kind="ukf"', "sensor.noise.noise=0.001", "simulation.seed=9"]))
    assert isinstance(built.navigation_estimator, UnscentedKalman)
    assert built.noise == SensorNoise(noise=1e-3, seed=9)
    # the filter assumes the noise the simulation applies, unless told otherwise
    assert built.navigation_estimator.measurement_noise == pytest.approx(1e-3 / np.sqrt(781))
    particle = assemble(load_scenario("tunnel", ['estimator.kind="particle"',
                                                 "estimator.particles=16"]))
    assert isinstance(particle.navigation_estimator, ParticleFilter)
    assert particle.navigation_estimator.particles == 16


def test_cli_quick_study_prints_json(capsys):
    status = main(["study", "estimators", "--quick", "--json", "--estimators", "wfi,ukf",
                   "--controllers", "static"])
    assert status == 0
    payload = json.loads(capsys.readouterr().out)
    assert {r["estimator"] for r in payload["rows"]} == {"wfi", "ukf"}
    assert {r["noise"] for r in payload["rows"]} == {0.0, 1e-3}
    # --quick is the tunnel alone unless --cases says otherwise
    assert [case["case"] for case in payload["cases"]] == ["tunnel"]
    assert {r["case"] for r in payload["rows"]} == {"tunnel"}


def test_cli_cases_and_scenario(capsys):
    assert main(["study", "estimators", "--quick", "--cases", "tunnel,tunel"]) != 0
    assert "--cases" in capsys.readouterr().err
    assert main(["study", "estimators", "--quick", "--scenario", "tunnel", "--estimators",
                 "wfi", "--controllers", "static", "--set", "environment.half_width=0.2"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("## tunnel (tunnel, 2 combinations, 7 starts, 4 s")
    assert "| wfi | static | 1 |" in out


def test_cli_rejects_unknown_kinds(capsys):
    assert main(["study", "estimators", "--quick", "--estimators", "kalman"]) != 0
    assert "--estimators" in capsys.readouterr().err


def test_figure_has_one_line_per_estimator():
    noise = np.array([0.0, 1e-4, 1e-3])
    lateral = {"wfi": [1e-3, 2e-3, 5e-3], "ukf": [1e-5, 1e-4, 1e-3]}
    heading = {"wfi": [0.01, 0.1, 0.5], "ukf": [1e-4, 1e-3, 1e-2]}
    figure = error_against_noise_figure(noise, lateral, heading)
    left, right = figure.axes
    assert len(left.lines) == 2 and len(right.lines) == 2
    np.testing.assert_allclose(left.lines[1].get_ydata(), [1e-2, 0.1, 1.0])  # mm
    with pytest.raises(ValueError):
        error_against_noise_figure(noise, lateral, {"wfi": [0.1, 0.2, 0.3]})
