"""Fast scene model cache: keys, atomic files, stale and corrupt tables rebuilt."""

import os
from pathlib import Path

import numpy as np
import pytest

from electrolocation import RingSensor
from electrolocation.field.fast import FastSettings, scene_model
from electrolocation.field.fast.cache import (
    CACHE_ENV,
    cache_directory,
    cache_path,
    load_table,
    model_key,
    save_table,
)
from electrolocation.materials import PRESETS
from electrolocation.scene import Scene, circle

SENSOR = RingSensor()
SCENE = Scene((circle((0.0, 0.0), 0.03, PRESETS["aluminium"]),))
SETTINGS = FastSettings(nodes=4, rotations=1, max_cell=0.05)
REGION = (0.1, -0.01, 0.13, 0.01)
BEM = {"dimension": "2.5d", "panel_size": 0.02, "electrodes": "ring", "depth": None,
       "sensor_depth": None, "min_distance": None, "k_step": 0.5,
       "perfect_conductor_contrast": 1e6}


def _model(cache_dir, **options):
    return scene_model(SCENE, SENSOR, panel_size=0.02, settings=SETTINGS, bounds=REGION,
                       cache_dir=cache_dir, **options)


@pytest.fixture(scope="module")
def cached(tmp_path_factory):
    directory = tmp_path_factory.mktemp("cache")
    return directory, _model(directory)


def test_a_built_table_is_stored_and_loaded(cached):
    directory, built = cached
    assert built.direct_built
    path = cache_path(built.key, directory)
    assert path.is_file()
    assert [p.name for p in directory.iterdir()] == [path.name]  # no temporary files left
    loaded = _model(directory)
    assert not loaded.direct_built  # nothing was solved
    assert loaded.key == built.key
    poses = np.array([[0.11, 0.0, 0.2], [0.125, 0.005, -1.0]])
    served = loaded.resolved(poses)
    assert not loaded.direct_built
    np.testing.assert_array_equal(loaded.image(SENSOR, poses[served]),
                                  built.image(SENSOR, poses[served]))  # the same table
    assert not served.all()  # one pose is closer than the table resolves: the fallback
    fallback = loaded.image(SENSOR, poses[~served])
    # built lazily, in single precision (the build's own direct model is double)
    assert loaded.direct_built and loaded.direct.precision == "single"
    assert built.direct.precision == "double"
    np.testing.assert_allclose(fallback, built.image(SENSOR, poses[~served]), rtol=1e-6)


def test_key_changes_with_every_input():
    base = model_key(SCENE, SENSOR, BEM, SETTINGS, REGION)
    assert model_key(SCENE, RingSensor(current=5e-3), BEM, SETTINGS, REGION) == base
    others = [
        model_key(Scene((circle((0.0, 0.0), 0.03, PRESETS["pvc"]),)), SENSOR, BEM, SETTINGS,
                  REGION),
        model_key(Scene((circle((0.0, 0.001), 0.03, PRESETS["aluminium"]),)), SENSOR, BEM,
                  SETTINGS, REGION),
        model_key(Scene(SCENE.obstacles, frequency=1000.0), SENSOR, BEM, SETTINGS, REGION),
        model_key(Scene(SCENE.obstacles, water=PRESETS["pvc"]), SENSOR, BEM, SETTINGS, REGION),
        model_key(SCENE, RingSensor(radius=0.05), BEM, SETTINGS, REGION),
        model_key(SCENE, RingSensor(receptors=8), BEM, SETTINGS, REGION),
        model_key(SCENE, SENSOR, {**BEM, "panel_size": 0.01}, SETTINGS, REGION),
        model_key(SCENE, SENSOR, {**BEM, "depth": 0.3}, SETTINGS, REGION),
        model_key(SCENE, SENSOR, BEM, FastSettings(nodes=5), REGION),
        model_key(SCENE, SENSOR, BEM, SETTINGS, (0.1, -0.01, 0.14, 0.01)),
        model_key(SCENE, SENSOR, BEM, SETTINGS, None),
    ]
    assert base not in others
    assert len(set(others)) == len(others)


def test_key_includes_the_package_version(monkeypatch):
    import electrolocation.field.fast.cache as cache

    base = model_key(SCENE, SENSOR, BEM, SETTINGS, REGION)
    monkeypatch.setattr(cache, "__version__", "99.0.0")
    assert model_key(SCENE, SENSOR, BEM, SETTINGS, REGION) != base


def _copy(cached, tmp_path):
    directory, built = cached
    source = cache_path(built.key, directory)
    target = cache_path(built.key, tmp_path)
    target.write_bytes(source.read_bytes())
    return built, target


def test_truncated_file_is_rebuilt(cached, tmp_path):
    built, path = _copy(cached, tmp_path)
    path.write_bytes(path.read_bytes()[:200])
    assert load_table(path, built.key) is None
    rebuilt = _model(tmp_path)
    assert rebuilt.direct_built  # solved again, not read
    assert load_table(path, built.key) is not None  # and stored again


def test_altered_values_fail_the_checksum(cached, tmp_path):
    built, path = _copy(cached, tmp_path)
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["node_values"] = arrays["node_values"].copy()
    arrays["node_values"][0, 0] *= 1.5
    with open(path, "wb") as stream:
        np.savez(stream, **arrays)
    assert load_table(path, built.key) is None
    assert _model(tmp_path).direct_built


def test_stale_key_or_format_is_not_used(cached, tmp_path):
    built, path = _copy(cached, tmp_path)
    assert load_table(path, "0" * 64) is None
    table, _ = load_table(path, built.key)
    save_table(path, built.key, table, {})
    assert load_table(path, built.key) is not None
    assert load_table(tmp_path / "missing.npz", built.key) is None


def test_cache_directory_precedence(monkeypatch, tmp_path):
    monkeypatch.delenv(CACHE_ENV, raising=False)
    default = cache_directory()
    assert default.name == "scene-models" and "electrolocation" in str(default)
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "env"))
    assert cache_directory() == tmp_path / "env"
    assert cache_directory(tmp_path / "arg") == tmp_path / "arg"
    assert cache_path("ab" * 32).parent == tmp_path / "env"


def test_cache_false_writes_nothing(tmp_path):
    model = scene_model(SCENE, SENSOR, panel_size=0.02, settings=SETTINGS, bounds=REGION,
                        cache=False, cache_dir=tmp_path)
    assert model.direct_built
    assert not any(Path(tmp_path).iterdir())
    assert os.path.isdir(tmp_path)
