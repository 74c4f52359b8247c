"""The guard's lookup: true distance fields at simulated poses, and a cache that never serves a
stale or damaged file."""

from __future__ import annotations

import numpy as np
import pytest
import shapely

from electrolocation.control import lookup as lookups
from electrolocation.control.lookup import (
    LookupSpec,
    build_lookup,
    cached_lookup,
    load_lookup,
    lookup_key,
    save_lookup,
    signed_distance,
)
from electrolocation.errors import ParameterError
from electrolocation.scene.generate import generate_scene
from electrolocation.sensor import RingSensor

SENSOR = RingSensor(radius=0.075)
VOLTS = 3e-5
# the evaluation tests' coarse panels (their disc tables are shared through the cache)
TINY = LookupSpec(scale="1m", materials="conductive", fields=1, poses=12, panel_size=0.04)


def test_signed_distance_of_a_disc_is_the_radial_distance():
    centre, radius = np.array([0.3, -0.1]), 0.08
    disc = shapely.Point(*centre).buffer(radius, quad_segs=256)
    rng = np.random.default_rng(2)
    points = rng.uniform(-0.5, 0.8, (200, 2))
    exact = np.hypot(*(points - centre).T) - radius
    # a 1024-gon: within its sagitta (r (1 − cos(π/1024)) ≈ 0.4 µm) of the circle
    np.testing.assert_allclose(signed_distance(disc, points), exact, atol=1e-6)
    assert np.all(np.sign(signed_distance(disc, points)) == np.sign(exact))


@pytest.fixture(scope="module")
def tiny():
    return build_lookup(TINY, SENSOR, VOLTS)


def test_a_built_lookup_holds_each_pose_s_true_clearance(tiny):
    assert tiny.size == 12 and tiny.receptors == SENSOR.receptors
    assert tiny.grid.shape == TINY.grid.shape
    np.testing.assert_allclose(tiny.grid.x[[0, -1]], [-0.10, 0.35], atol=1e-12)
    # the poses, drawn again from the field's seed as the module docstring says
    drawn = generate_scene("field", seed=TINY.seed, scale="1m", radius_step=0.01)
    obstacles = shapely.union_all([o.geometry for o in drawn.scene().obstacles])
    rng = np.random.default_rng(TINY.seed)
    poses = []
    while len(poses) < TINY.poses:
        x = rng.uniform(drawn.start_x, drawn.finish_x)
        y = rng.uniform(-drawn.half_width, drawn.half_width)
        heading = rng.normal(0.0, TINY.heading_spread)
        if shapely.distance(shapely.Point(x, y), obstacles) > SENSOR.radius + TINY.margin:
            poses.append((x, y, heading))
    poses = np.array(poses)
    i = int(np.argmin(np.abs(tiny.grid.x)))
    j = int(np.argmin(np.abs(tiny.grid.y)))
    centre = np.clip(shapely.distance(shapely.points(poses[:, :2]), obstacles), *TINY.clip)
    np.testing.assert_allclose(tiny.fields[:, i, j], centre, atol=1e-6)
    assert np.all(tiny.fields[:, i, j] > SENSOR.radius)
    # a grid point ahead of the ring is ahead along the pose's heading
    k = int(np.argmin(np.abs(tiny.grid.x - 0.1)))
    ahead = poses[:, :2] + 0.1 * np.column_stack([np.cos(poses[:, 2]), np.sin(poses[:, 2])])
    np.testing.assert_allclose(tiny.fields[:, k, j],
                               np.clip(signed_distance(obstacles, ahead), *TINY.clip),
                               atol=1e-6)
    assert tiny.fields.min() >= TINY.clip[0] and tiny.fields.max() <= TINY.clip[1]


def test_the_cache_builds_once_and_never_serves_a_damaged_or_foreign_file(tmp_path, tiny,
                                                                            monkeypatch):
    builds = []

    def fake_build(spec, sensor, volts, *, on_field=None):
        builds.append(spec)
        return tiny

    monkeypatch.setattr(lookups, "build_lookup", fake_build)
    started = []
    first = cached_lookup(TINY, SENSOR, VOLTS, cache_dir=tmp_path, on_build=started.append)
    again = cached_lookup(TINY, SENSOR, VOLTS, cache_dir=tmp_path, on_build=started.append)
    assert len(builds) == 1 and started == [1]
    np.testing.assert_array_equal(again.fields, first.fields)
    np.testing.assert_array_equal(again.features, first.features)
    (path,) = tmp_path.glob("guard-lookup-*.npz")
    key = lookup_key(TINY, SENSOR, VOLTS)
    assert load_lookup(path, key) is not None
    assert load_lookup(path, "0" * 64) is None  # another spec's key
    # a truncated file is a miss, rebuilt and replaced
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert load_lookup(path, key) is None
    cached_lookup(TINY, SENSOR, VOLTS, cache_dir=tmp_path)
    assert len(builds) == 2 and load_lookup(path, key) is not None
    # arrays that do not match their checksum are a miss too
    changed = type(tiny)(tiny.features, tiny.fields + 0.001, tiny.grid, tiny.reference_voltage)
    save_lookup(path, key, changed)
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    arrays["fields"] = arrays["fields"] * 0.5
    np.savez(path, **arrays)
    assert load_lookup(path, key) is None
    assert not list(tmp_path.glob("*.tmp"))


def test_the_key_follows_what_the_lookup_depends_on():
    key = lookup_key(TINY, SENSOR, VOLTS)
    assert key == lookup_key(LookupSpec(scale="1m", materials="conductive", fields=1,
                                        poses=12, panel_size=0.04).scaled(1.0), SENSOR, VOLTS)
    others = [lookup_key(TINY.scaled(1.01), SENSOR, VOLTS),
              lookup_key(LookupSpec(scale="1m", materials="insulating", fields=1,
                                    poses=12, panel_size=0.04), SENSOR, VOLTS),
              lookup_key(LookupSpec(scale="1m", materials="conductive", fields=1, poses=12),
                         SENSOR, VOLTS),  # the field scenario's panels
              lookup_key(TINY, RingSensor(radius=0.05), VOLTS),
              lookup_key(TINY, SENSOR, 2 * VOLTS)]
    assert len({key, *others}) == 6


@pytest.mark.parametrize(("name", "changes"), [
    ("scale", {"scale": "2m"}), ("materials", {"materials": "wood"}), ("fields", {"fields": 0}),
    ("spacing", {"spacing": 0.0}), ("clip", {"clip": (0.3, -0.05)}),
])
def test_bad_specs_are_named(name, changes):
    settings = {"scale": "1m", "materials": "conductive", **changes}
    with pytest.raises(ParameterError, match=name):
        LookupSpec(**settings)
