"""SceneBatch: many superposed scenes in one call equal each model's own image."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")

from electrolocation.envs.field import _draw, _scene_options
from electrolocation.errors import ParameterError
from electrolocation.field.fast.multiscene import SceneBatch, SceneParts
from electrolocation.field.fast.superposed import SuperposedSceneModel
from electrolocation.scene.obstacle import Circle
from electrolocation.sensor import RingSensor


@pytest.fixture(scope="module")
def models(libraries):
    """Two fields and a corridor (two strips), on the session's libraries."""
    built = []
    for seed, course in ((1, "field"), (2, "field"), (3, "corridor")):
        options = _scene_options(course, {"radius_min": 0.1, "radius_max": 0.1})
        scene = _draw(course, seed, "conductive", options).scene()
        built.append(SuperposedSceneModel.from_scene(scene, libraries[course]))
    return built


def _poses(models, rng, count: int):
    """Random free poses, some within a table's inner radius of a cylinder, some off the strip
    next to a barricade (both solved directly by the model)."""
    sensor_radius = 0.075
    poses, scenes = [], []
    while len(poses) < count:
        s = int(rng.integers(len(models)))
        width = 0.95 if s < 2 else 0.45
        pose = np.array([rng.uniform(-0.3, 4.3), rng.uniform(-width, width) * 0.95,
                         rng.uniform(-4, 4)])
        if len(poses) % 10 == 0:  # next to a cylinder: 0.5-3 cm of water
            circle = next(o.outline for o in models[s].scene.obstacles
                          if isinstance(o.outline, Circle))
            angle = rng.uniform(-np.pi, np.pi)
            r = circle.radius + sensor_radius + rng.uniform(0.005, 0.03)
            pose[:2] = np.array(circle.center) + r * np.array([np.cos(angle), np.sin(angle)])
        elif len(poses) % 10 == 5:  # next to a barricade
            pose[1] = np.sign(pose[1]) * (width - sensor_radius - rng.uniform(0.005, 0.03))
        if models[s].clearance(pose, sensor_radius) > 0.004:
            poses.append(pose)
            scenes.append(s)
    return np.array(poses), np.array(scenes)


def test_the_batch_equals_each_models_image_and_clearance(models, rng):
    sensor = RingSensor(receptors=16, radius=0.075, current=0.001)
    poses, scenes = _poses(models, rng, 120)
    batch = SceneBatch(models)
    got = batch.image(sensor, poses, scenes=scenes)
    for k, s in enumerate(scenes):
        reference = models[s].image(sensor, poses[k])
        np.testing.assert_allclose(got[k], reference, rtol=0,
                                   atol=1e-12 * np.abs(reference).max())
        assert batch.clearance(poses[k:k + 1], 0.075, scenes=scenes[k:k + 1])[0] == \
            models[s].clearance(poses[k], 0.075)
    np.testing.assert_array_equal(
        batch.clearance(poses, 0.075, scenes=scenes),
        [models[s].clearance(poses[k], 0.075) for k, s in enumerate(scenes)])


def test_replacing_a_scene_gives_the_new_scenes_images(models, rng):
    sensor = RingSensor(receptors=16, radius=0.075)
    batch = SceneBatch(models[:2])
    poses, _ = _poses(models[2:], rng, 20)
    batch.replace(1, models[2])
    scenes = np.ones(len(poses), dtype=int)
    reference = models[2].image(sensor, poses)
    np.testing.assert_allclose(batch.image(sensor, poses, scenes=scenes), reference, rtol=0,
                               atol=1e-12 * np.abs(reference).max())
    one = batch.image(sensor, np.stack([poses[0], poses[1]]))  # pose k in scene k
    np.testing.assert_allclose(one[1], reference[1], rtol=0,
                               atol=1e-12 * np.abs(reference).max())


def test_the_batch_checks_its_arguments(models):
    batch = SceneBatch(models)
    with pytest.raises(ParameterError, match="sensor"):
        batch.image(RingSensor(receptors=8), np.zeros((3, 3)))
    with pytest.raises(ParameterError, match="scenes"):
        batch.image(RingSensor(receptors=16, radius=0.075), np.zeros((2, 3)),
                    scenes=np.array([0, 5]))
    with pytest.raises(ParameterError, match="models"):
        SceneBatch([])


def test_parts_drawn_from_the_scene_equal_the_models(models, libraries, rng):
    sensor = RingSensor(receptors=16, radius=0.075, current=0.001)
    parts = [SceneParts.of_scene(m.scene, libraries["field" if s < 2 else "corridor"])
             for s, m in enumerate(models)]
    assert all(p.kinds[0] is SceneParts.of_model(m).kinds[0] for p, m in zip(parts, models,
                                                                          strict=True))
    poses, scenes = _poses(models, rng, 40)
    reference = np.concatenate([models[s].image(sensor, poses[k:k + 1])
                                for k, s in enumerate(scenes)])
    got = SceneBatch(parts).image(sensor, poses, scenes=scenes)
    np.testing.assert_allclose(got, reference, rtol=0, atol=1e-12 * np.abs(reference).max())
