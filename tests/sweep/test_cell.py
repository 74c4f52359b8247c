"""One cell: reducing per-trajectory metrics, and running a scenario to scalars."""

from __future__ import annotations

import math

import pytest

from electrolocation.scenario import load_scenario
from electrolocation.sweep import METRICS, CellTask, evaluate, reduce_metrics, run_cell

from .conftest import TINY_SCENARIO


def _row(**values):
    row = {"collided": False, "finished": False, "min_clearance": 0.05,
           "final_lateral_error": 0.0, "final_heading_error": 0.0, "settling_time": 1.0,
           "steady_state_offset": 0.0, "converged": True}
    row.update(values)
    return row


def test_reduce_metrics_by_hand():
    rows = [
        _row(settling_time=2.0, final_lateral_error=-0.003, steady_state_offset=0.001),
        _row(settling_time=4.0, final_lateral_error=0.001, final_heading_error=-0.02,
             min_clearance=0.01, steady_state_offset=0.003),
        _row(collided=True, converged=False, settling_time=None, final_lateral_error=0.1,
             final_heading_error=0.5, min_clearance=-0.002, steady_state_offset=None),
    ]
    out = reduce_metrics(rows, reference=True, finish_line=False)
    assert out["converged_fraction"] == pytest.approx(2 / 3)
    assert out["collided_fraction"] == pytest.approx(1 / 3)
    assert out["any_collided"] == 1.0
    assert math.isnan(out["finished_fraction"])
    assert out["settling_time_median"] == 4.0  # median of 2, 4, inf
    assert out["settling_time_max"] == math.inf
    assert out["final_lateral_error_max"] == pytest.approx(0.1)
    assert out["final_heading_error_max"] == pytest.approx(0.5)
    assert out["steady_state_offset_mean"] == pytest.approx(0.002)
    assert out["min_clearance"] == pytest.approx(-0.002)


def test_reduce_metrics_without_reference_or_with_finish_line():
    rows = [_row(final_lateral_error=None, final_heading_error=None, settling_time=None,
                 converged=None, finished=True),
            _row(final_lateral_error=None, final_heading_error=None, settling_time=None,
                 converged=None, finished=False)]
    out = reduce_metrics(rows, reference=False, finish_line=True)
    assert out["finished_fraction"] == 0.5
    for name in ("converged_fraction", "settling_time_median", "settling_time_max",
                 "final_lateral_error_max", "steady_state_offset_mean"):
        assert math.isnan(out[name])
    with pytest.raises(ValueError):
        reduce_metrics([], reference=True, finish_line=False)


@pytest.fixture
def tiny(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY_SCENARIO, encoding="utf-8")
    return path


def test_run_cell_converges_and_reports_the_real_root_gains(tiny):
    scenario = load_scenario(tiny, ["simulation.duration=15.0"])
    out = run_cell(scenario)
    assert set(out) == set(METRICS)
    assert all(isinstance(value, float) for value in out.values())
    assert out["converged_fraction"] == 1.0
    assert out["any_collided"] == 0.0
    # real-root rule: a double pole p gives K_theta = 2p and K_y = -K_theta^2 / (4U)
    p, speed = -1.75, 0.15
    assert out["k_theta"] == pytest.approx(2 * p)
    assert out["k_y"] == pytest.approx(-(2 * p) ** 2 / (4 * speed))
    assert out["pole_real_max"] == pytest.approx(p, abs=1e-6)
    # the sensor ring (radius 0.0375 m) never comes closer to a wall than its start allows
    assert 0 < out["min_clearance"] < 0.15 - 0.04 - 0.0375 + 1e-9
    assert 0 < out["settling_time_median"] <= out["settling_time_max"] < 15.0


def test_wrong_sign_gains_collide(tiny):
    scenario = load_scenario(tiny, ["controller.environment='insulating'",
                                    "simulation.duration=15.0"])
    out = run_cell(scenario)
    assert out["any_collided"] == 1.0
    assert out["converged_fraction"] < 1.0


def test_evaluate_records_an_exception_as_failed(tiny):
    # harmonics must stay below receptors / 2: an error raised while the cell runs
    scenario = load_scenario(tiny, ["estimator.harmonics=6"])
    outcome = evaluate(CellTask(7, scenario))
    assert outcome.id == 7
    assert outcome.status == "failed"
    assert outcome.metrics == {}
    assert outcome.error.startswith("ParameterError: ")
    assert "harmonics" in outcome.error
    good = evaluate(CellTask(8, load_scenario(tiny)))
    assert good.status == "done" and good.error == "" and good.seconds > 0
