"""Sweep specs: parsing, validation, built-in specs."""

from __future__ import annotations

import pytest

from electrolocation.errors import ConfigError, UnknownNameError
from electrolocation.sweep import builtin_sweeps, load_sweep_spec, parse_sweep_spec, plan_sweep


def test_dotted_keys_quoted_or_nested_mean_the_same():
    quoted = parse_sweep_spec({"scenario": "tunnel", "axes": {"vehicle.speed": [0.1, 0.2]},
                               "set": {"simulation.duration": 5.0}})
    nested = parse_sweep_spec({"scenario": "tunnel", "axes": {"vehicle": {"speed": [0.1, 0.2]}},
                               "set": {"simulation": {"duration": 5.0}}})
    assert quoted == nested
    assert quoted.axes == {"vehicle.speed": [0.1, 0.2]}
    assert quoted.overrides == {"simulation.duration": 5.0}


def test_seed_values_from_count_or_list():
    assert parse_sweep_spec({"scenario": "tunnel", "seeds": 3}).seed_values() == [0, 1, 2]
    assert parse_sweep_spec({"scenario": "tunnel", "seeds": [5, 9]}).seed_values() == [5, 9]


@pytest.mark.parametrize(("data", "key", "words"), [
    ({"scenario": "tunnel", "axis": {}}, "axis", "did you mean 'axes'"),
    ({"scenario": "tunnel", "seeds": 0}, "seeds", "at least 1"),
    ({"scenario": "tunnel", "seeds": [1, 1]}, "seeds", "distinct"),
    ({"scenario": "tunnel", "axes": {"vehicle.speed": []}}, "axes", "at least one value"),
    ({"scenario": "tunnel", "axes": {"vehicle.speed": [0.1, "fast"]}}, "axes", "all be numbers"),
    ({"scenario": "tunnel", "axes": {"vehicle.speed": [0.1, 0.1]}}, "axes", "distinct"),
    ({"scenario": "tunnel", "axes": {"simulation.seed": [1, 2]}}, "simulation.seed",
     "own coordinate"),
    ({"scenario": "tunnel", "axes": {"vehicle.speed": [0.1]}, "set": {"vehicle.speed": 0.2}},
     "set.vehicle.speed", "varied or set once"),
    ({"scenario": "tunnel", "samples": {"count": 2, "uniform": {"vehicle.speed": [0.2, 0.1]}}},
     "samples.uniform", "high > low"),
    ({"scenario": "tunnel", "samples": {"count": 2, "log_uniform": {"vehicle.speed": [0, 1]}}},
     "samples.log_uniform", "non-zero"),
    ({"scenario": "tunnel", "samples": {"count": 2, "unifrom": {}}}, "samples.unifrom",
     "did you mean 'uniform'"),
    ({"scenario": "tunnel", "jitter": {"initial_poses": [0.0, -0.1, 0.0]}}, "jitter",
     "non-negative"),
    ({"scenario": "tunnel", "plot": ["converged"]}, "plot", "not metrics: ['converged']"),
])
def test_invalid_specs_name_key_and_reason(data, key, words):
    with pytest.raises(ConfigError) as caught:
        parse_sweep_spec(data, "spec.toml")
    message = str(caught.value)
    assert message.startswith("spec.toml: ")
    assert key in message
    assert words in message


def test_unknown_builtin_suggests_closest():
    with pytest.raises(UnknownNameError, match="tunnel-width"):
        load_sweep_spec("tunnel-widht")


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="no such sweep file"):
        load_sweep_spec(tmp_path / "absent.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("scenario = \n", encoding="utf-8")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_sweep_spec(bad)


def test_bad_scenario_value_fails_at_planning_with_the_cell(tmp_path):
    spec = parse_sweep_spec({"scenario": "tunnel",
                             "axes": {"vehicle.speed": [0.1, -0.1]}}, name="neg")
    with pytest.raises(ConfigError) as caught:
        plan_sweep(spec)
    assert "cell 1 " in str(caught.value)  # speed -0.1 (index 1), one seed: row-major id 1
    assert "vehicle.speed" in str(caught.value)


def test_unknown_scenario_key_fails_at_planning():
    spec = parse_sweep_spec({"scenario": "tunnel", "set": {"vehicle.sped": 0.1}})
    with pytest.raises(ConfigError, match="did you mean 'speed'"):
        plan_sweep(spec)


@pytest.mark.parametrize("name", builtin_sweeps())
def test_builtin_sweeps_plan(name):
    spec, folder = load_sweep_spec(name)
    assert spec.name == name
    assert spec.description
    plan = plan_sweep(spec, folder)  # every cell's scenario validates
    assert len(plan.cells) >= 8
    assert plan.dims[-1] == "seed"
    from electrolocation.sweep import METRICS

    assert set(spec.plot) <= set(METRICS)


def test_builtin_list_has_the_studies():
    names = builtin_sweeps()
    for name in ("tunnel-width", "tunnel-gains-speed", "tunnel-material", "sensor-geometry",
                 "tunnel-random-gains"):
        assert name in names


def test_the_specs_in_the_docs_are_valid():
    import re
    import sys
    from pathlib import Path

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    text = (Path(__file__).parents[2] / "docs" / "sweeps.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    assert len(blocks) == 2
    main = tomllib.loads(blocks[0])
    plan = plan_sweep(parse_sweep_spec(main, "docs"))
    assert plan.shape == (4, 3, 3)
    samples = tomllib.loads("\n".join(line[2:] if line.startswith("  ") else line
                                      for line in blocks[1].splitlines()))
    plan = plan_sweep(parse_sweep_spec({"scenario": "tunnel", **samples}, "docs"))
    assert plan.dims == ("sample", "seed") and plan.shape == (24, 1)
