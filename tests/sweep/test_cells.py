"""Expanding specs into cells: grid order, samples, seeds and pose jitter."""

from __future__ import annotations

import math

import numpy as np

from electrolocation.scenario import load_scenario
from electrolocation.sweep import load_sweep_spec, parse_sweep_spec, plan_sweep

from .conftest import write_spec


def test_grid_is_row_major_over_axes_then_seed(small_spec):
    plan = plan_sweep(*load_sweep_spec(small_spec))
    assert plan.dims == ("controller.double_pole", "vehicle.speed", "seed")
    assert plan.shape == (2, 2, 2)
    assert [cell.id for cell in plan.cells] == list(range(8))
    expected = [(p, u, s) for p in (-1.0, -2.0) for u in (0.1, 0.2) for s in (0, 1)]
    got = [(c.values["controller.double_pole"], c.values["vehicle.speed"], c.seed)
           for c in plan.cells]
    assert got == expected
    for cell in plan.cells:
        assert cell.id == np.ravel_multi_index(cell.index, plan.shape)


def test_cell_scenario_has_values_and_seed(small_spec):
    plan = plan_sweep(*load_sweep_spec(small_spec))
    cell = plan.cells[5]  # (-2.0, 0.1, seed 1)
    scenario = plan.scenario(cell)
    assert scenario.controller.double_pole == -2.0
    assert scenario.vehicle.speed == 0.1
    assert scenario.simulation.seed == 1
    assert scenario.simulation.duration == 6.0  # from the base file, untouched


def test_jitter_depends_on_the_seed_only(small_spec):
    plan = plan_sweep(*load_sweep_spec(small_spec))
    base = np.array(load_scenario(small_spec.parent / "tiny.toml").simulation.initial_poses)
    poses = {cell.id: np.array(plan.scenario(cell).simulation.initial_poses)
             for cell in plan.cells}
    seed0 = [c.id for c in plan.cells if c.seed == 0]
    seed1 = [c.id for c in plan.cells if c.seed == 1]
    for ids in (seed0, seed1):  # common random numbers across the grid
        for other in ids[1:]:
            np.testing.assert_array_equal(poses[ids[0]], poses[other])
    assert not np.allclose(poses[seed0[0]], poses[seed1[0]])
    change = poses[seed0[0]] - base
    np.testing.assert_array_equal(change[:, 0], 0.0)  # sigma_x = 0
    assert np.all(np.abs(change[:, 1]) < 5 * 0.01)
    assert np.all(np.abs(change[:, 2]) < 5 * 0.05)
    assert np.all(change[:, 1:] != 0.0)


def test_without_jitter_the_seed_changes_only_the_recorded_seed(tmp_path):
    path = write_spec(tmp_path, 'seeds = 2\n[axes]\n"vehicle.speed" = [0.1]\n')
    plan = plan_sweep(*load_sweep_spec(path))
    first, second = (plan.scenario(cell) for cell in plan.cells)
    assert first.simulation.seed == 0 and second.simulation.seed == 1
    assert first.model_copy(update={"simulation": second.simulation}) == second


def test_random_samples_within_bounds_and_reproducible():
    data = {"scenario": "tunnel", "seeds": 2,
            "samples": {"count": 2000, "seed": 3,
                        "uniform": {"controller.double_pole": [-3.0, -0.5]},
                        "log_uniform": {"vehicle.speed": [0.05, 0.3]},
                        "integers": {"sensor.receptors": [10, 12]},
                        "choice": {"environment.boundary": ["conductor", "insulator"]}}}
    plan = plan_sweep(parse_sweep_spec(data), validate=False)
    again = plan_sweep(parse_sweep_spec(data), validate=False)
    assert plan.dims == ("sample", "seed")
    assert plan.shape == (2000, 2)
    assert plan.coords == again.coords
    poles = np.array(plan.coords["controller.double_pole"][1])
    speeds = np.array(plan.coords["vehicle.speed"][1])
    receptors = plan.coords["sensor.receptors"][1]
    boundary = plan.coords["environment.boundary"][1]
    assert np.all((poles >= -3.0) & (poles < -0.5))
    assert np.all((speeds >= 0.05) & (speeds < 0.3))
    # log-uniform: half the draws below the geometric mean (a uniform draw: 29 %)
    assert 0.45 < np.mean(speeds < math.sqrt(0.05 * 0.3)) < 0.55
    assert set(receptors) == {10, 11, 12}
    assert set(boundary) == {"conductor", "insulator"}
    # every cell of a sample carries that sample's values, for each seed
    for cell in plan.cells:
        i = cell.index[0]
        assert cell.values["vehicle.speed"] == speeds[i]
        assert cell.values["environment.boundary"] == boundary[i]


def test_adding_a_sampled_key_keeps_the_other_draws():
    one = {"scenario": "tunnel",
           "samples": {"count": 10, "uniform": {"vehicle.speed": [0.1, 0.2]}}}
    two = {"scenario": "tunnel",
           "samples": {"count": 10, "uniform": {"vehicle.speed": [0.1, 0.2],
                                                "controller.double_pole": [-3.0, -1.0]}}}
    a = plan_sweep(parse_sweep_spec(one), validate=False).coords["vehicle.speed"]
    b = plan_sweep(parse_sweep_spec(two), validate=False).coords["vehicle.speed"]
    assert a == b
    other_seed = {**one, "samples": {**one["samples"], "seed": 1}}
    c = plan_sweep(parse_sweep_spec(other_seed), validate=False).coords["vehicle.speed"]
    assert a != c


def test_digest_changes_with_spec_and_base(tmp_path, small_spec):
    first = plan_sweep(*load_sweep_spec(small_spec)).digest
    assert plan_sweep(*load_sweep_spec(small_spec)).digest == first
    text = small_spec.read_text().replace("seeds = 2", "seeds = 3")
    other = tmp_path / "other.toml"
    other.write_text(text)
    assert plan_sweep(*load_sweep_spec(other)).digest != first
    base = tmp_path / "tiny.toml"
    base.write_text(base.read_text().replace("duration = 6.0", "duration = 7.0"))
    assert plan_sweep(*load_sweep_spec(small_spec)).digest != first
