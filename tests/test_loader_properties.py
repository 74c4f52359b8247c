"""Property-based tests of the input boundary: any input loads or raises the package's own error.

The scenario loader, the scene loader and the pose parser of the command line take text from
users. Whatever the text, they either return a valid object or raise an error the command line
reports as one line (a subclass of :class:`~electrolocation.errors.ElectrolocationError`; for
the ``argparse`` type function :func:`parse_pose`, ``argparse.ArgumentTypeError``), never a
``KeyError``, ``TypeError``, ``UnicodeDecodeError`` or the like. Inputs are drawn two ways:
arbitrary text and bytes, and valid shipped files with keys replaced by arbitrary TOML values,
added or removed (the mutations that reach the validators rather than the TOML parser).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import pytest
import tomli_w
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from electrolocation.cli._common import parse_pose
from electrolocation.errors import ElectrolocationError
from electrolocation.scenario import Scenario, load_scenario
from electrolocation.scene import Scene, load_scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1] / "src" / "electrolocation"

#: Modest, reproducible runs: a fixed sequence of examples, no example database, no deadline.
PROPERTY = settings(max_examples=150, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

_KEYS = st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1,
                max_size=12)
_SCALARS = (st.booleans() | st.integers(-10**20, 10**20) | st.floats(allow_nan=True)
            | st.text(max_size=20))
_VALUES = st.recursive(
    _SCALARS,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(_KEYS, inner, max_size=3),
    max_leaves=8,
)


def _paths(data: dict, prefix: tuple = ()) -> list[tuple]:
    """Every key path of a nested TOML document (through tables and arrays of tables)."""
    paths = []
    for key, value in data.items():
        here = (*prefix, key)
        paths.append(here)
        if isinstance(value, dict):
            paths.extend(_paths(value, here))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for index, entry in enumerate(value):
                paths.extend(_paths(entry, (*here, index)))
    return paths


_ODD_NUMBERS = st.sampled_from([math.nan, math.inf, -math.inf, 0, -1, 0.0, -0.0, 1e-300,
                                1e300, 10**19, True])


def _nudged(draw, value: object) -> object:
    """``value`` with its type kept where possible but its number made odd (NaN, ±inf, 0 …)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return draw(_ODD_NUMBERS | st.floats())
    if isinstance(value, list) and value:
        numeric = [i for i, v in enumerate(value) if _numeric(v)] or list(range(len(value)))
        index = draw(st.sampled_from(numeric))
        return [_nudged(draw, v) if i == index else v for i, v in enumerate(value)]
    return draw(_VALUES)


def _mutated(draw, base: dict) -> dict:
    """``base`` with a few keys replaced, nudged, removed or added (arbitrary TOML values)."""
    import copy

    document = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        action = draw(st.sampled_from(["nudge", "replace", "nudge", "remove", "add"]))
        paths = _paths(document)
        if action == "replace":  # values, not the tables holding them
            paths = [path for path in paths if not isinstance(_at(document, path), dict)]
        elif action == "nudge":  # numbers, and lists holding numbers
            paths = [path for path in paths if _numeric(_at(document, path))]
        path = draw(st.sampled_from(paths)) if paths else ()
        parent = document
        for part in path[:-1]:
            parent = parent[part]
        if not path:
            action = "add"
        if action == "nudge":
            parent[path[-1]] = _nudged(draw, parent[path[-1]])
        elif action == "replace":
            parent[path[-1]] = draw(_VALUES)
        elif action == "remove":
            del parent[path[-1]]
        else:
            target = parent[path[-1]] if path and isinstance(parent[path[-1]], dict) else parent
            if isinstance(target, dict):
                target[draw(_KEYS)] = draw(_VALUES)
    return document


def _numeric(value: object) -> bool:
    if isinstance(value, list):
        return any(_numeric(v) for v in value)
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _at(document: dict, path: tuple) -> object:
    for part in path:
        document = document[part]
    return document


def _toml(document: dict) -> str:
    try:
        return tomli_w.dumps(document)
    except (TypeError, ValueError):  # e.g. a key path that TOML cannot express here
        assume(False)
        raise  # pragma: no cover


def _write(folder: str, name: str, data: str | bytes) -> Path:
    path = Path(folder) / name
    if isinstance(data, bytes):
        path.write_bytes(data)
    else:
        path.write_text(data, encoding="utf-8")
    return path


# --- the scenario loader --------------------------------------------------------------------

_SCENARIOS = [tomllib.loads(path.read_text(encoding="utf-8"))
              for path in sorted((ROOT / "scenarios").glob("*.toml"))]


def _load_scenario_or_package_error(path: Path) -> None:
    try:
        scenario = load_scenario(path)
    except ElectrolocationError:
        return
    assert isinstance(scenario, Scenario)
    # a scenario that loads is usable: every number in it is finite
    assert _finite(scenario.model_dump()), scenario.model_dump()


def _finite(value: object) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return all(_finite(v) for v in value)
    return True


@PROPERTY
@given(data=st.data())
def test_mutated_scenarios_load_or_raise_package_errors(data):
    base = data.draw(st.sampled_from(_SCENARIOS))
    text = _toml(_mutated(data.draw, base))
    with tempfile.TemporaryDirectory() as folder:
        _load_scenario_or_package_error(_write(folder, "scenario.toml", text))


@PROPERTY
@given(text=st.text(max_size=300) | st.binary(max_size=300))
def test_arbitrary_scenario_files_raise_package_errors(text):
    with tempfile.TemporaryDirectory() as folder:
        _load_scenario_or_package_error(_write(folder, "scenario.toml", text))


def test_mutations_reach_the_validators():
    # the strategy is only worth its examples if mutated files still parse as TOML and a
    # share of them still load: check one fixed mutation of each kind by hand
    base = dict(_SCENARIOS[0])
    with tempfile.TemporaryDirectory() as folder:
        path = _write(folder, "ok.toml", tomli_w.dumps(base))
        assert isinstance(load_scenario(path), Scenario)
        broken = {**base, "simulation": {**base["simulation"], "duration": "long"}}
        with pytest.raises(ElectrolocationError, match=r"simulation\.duration"):
            load_scenario(_write(folder, "bad.toml", tomli_w.dumps(broken)))


# --- the scene loader -----------------------------------------------------------------------

_SCENES = [tomllib.loads(path.read_text(encoding="utf-8"))
           for path in sorted((ROOT / "scenes").glob("*.toml"))
           if "bitmap" not in path.read_text(encoding="utf-8")]


def _load_scene_or_package_error(path: Path) -> None:
    try:
        scene = load_scene(path)
    except ElectrolocationError:
        return
    assert isinstance(scene, Scene)


@PROPERTY
@given(data=st.data())
def test_mutated_scenes_load_or_raise_package_errors(data):
    base = data.draw(st.sampled_from(_SCENES))
    text = _toml(_mutated(data.draw, base))
    with tempfile.TemporaryDirectory() as folder:
        _load_scene_or_package_error(_write(folder, "scene.toml", text))


@PROPERTY
@given(text=st.text(max_size=300) | st.binary(max_size=300))
def test_arbitrary_scene_files_raise_package_errors(text):
    with tempfile.TemporaryDirectory() as folder:
        _load_scene_or_package_error(_write(folder, "scene.toml", text))


@PROPERTY
@given(name=st.text(max_size=40))
def test_arbitrary_scene_names_raise_package_errors(name):
    # a name is a shipped scene, an existing file, or an error naming the choices
    assume(not Path(name).exists())
    try:
        load_scene(name)
    except ElectrolocationError:
        pass


# --- the pose parser ------------------------------------------------------------------------

_NUMBERISH = st.sampled_from(["0", "-0.5", "1e3", "1e400", "nan", "inf", "-inf", "0x1",
                              "1_0", " 2 ", "", ".", "1,2", "١", "+3.25"])


@PROPERTY
@given(text=st.text(max_size=40)
       | st.lists(_NUMBERISH | st.floats().map(repr), min_size=1, max_size=5).map(",".join))
def test_pose_parser_returns_finite_poses_or_a_usage_error(text):
    try:
        pose = parse_pose(text)
    except argparse.ArgumentTypeError as error:
        assert str(error).startswith(f"--pose {text!r}: ")
        return
    assert isinstance(pose, tuple) and len(pose) == 3
    assert all(isinstance(value, float) and math.isfinite(value) for value in pose)
    assert text.count(",") == 2
