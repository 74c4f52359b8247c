"""The superposed model of random fields: straight frame plus isolated cylinders.

Checked against the direct BEM of the same scene (not against the tables' own output): the
frame's strip table is exact along the barricades, a scene's image is within the stated
interaction bound of the direct one, poses too close for a table are solved directly, and
tables are shared between scenes (translating a cylinder translates its image).
"""

import warnings

import numpy as np
import pytest

from electrolocation import RingSensor
from electrolocation.errors import AccuracyWarning, ParameterError
from electrolocation.field.bem import BemModel
from electrolocation.field.fast.superposed import SceneLibrary, SuperposedSceneModel
from electrolocation.materials import PRESETS
from electrolocation.scene import Scene, circle, polygon, rectangle
from electrolocation.testing import check_field_model

pytestmark = pytest.mark.filterwarnings("ignore::electrolocation.errors.AccuracyWarning")

SENSOR = RingSensor(radius=0.075)
PANEL = 0.04
BEM = {"dimension": "2.5d", "panel_size": PANEL}
AL, WOOD = PRESETS["aluminium"], PRESETS["wood"]
FRAME = (rectangle((-0.5, 1.5), (-0.58, -0.5), AL, "lower barricade"),
         rectangle((-0.5, 1.5), (0.5, 0.58), WOOD, "upper barricade"))
SIZE = Scene(FRAME).size


def _scene(*cylinders):
    return Scene((*FRAME, *cylinders), name="test field")


def _direct(scene, poses):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        return BemModel(scene, scene_size=SIZE, **BEM).image(SENSOR, poses)


@pytest.fixture(scope="module")
def library():
    return SceneLibrary(SENSOR, BEM, scene_size=SIZE, reach=3.0)


def _poses(model, count, seed, *, clearance=PANEL, x=(0.2, 0.8)):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        pose = [rng.uniform(*x), rng.uniform(-0.4, 0.4), rng.uniform(-np.pi, np.pi)]
        if model.clearance(np.array(pose), SENSOR.radius) >= clearance:
            out.append(pose)
    return np.array(out)


def _mean_free(images):
    return images - images.mean(axis=-1, keepdims=True)


def test_frame_alone_equals_the_direct_bem_along_the_barricades(library):
    scene = _scene()
    model = SuperposedSceneModel.from_scene(scene, library)
    poses = _poses(model, 24, seed=1)
    direct = _direct(scene, poses)
    error = np.abs(model.image(SENSOR, poses) - direct).max()
    assert error <= 1e-3 * np.ptp(direct, axis=1).max()


def test_one_cylinder_within_the_interaction_bound(library):
    # With one cylinder what is left out is its interaction with the barricades: the
    # mean-free image within 2 % of the direct image's largest peak-to-peak (docs/solver.md).
    scene = _scene(circle((0.5, 0.05), 0.1, AL, "c"))
    model = SuperposedSceneModel.from_scene(scene, library)
    poses = _poses(model, 24, seed=2)
    direct = _direct(scene, poses)
    error = np.abs(_mean_free(model.image(SENSOR, poses)) - _mean_free(direct))
    assert error.max() <= 0.02 * np.ptp(direct, axis=1).max()
    # and near the cylinder, where its own image dominates, within 2 % of each pose's own
    near = poses[model.clearance(poses, SENSOR.radius) < 0.1]
    assert len(near) >= 3
    d = _direct(scene, near)
    e = np.abs(_mean_free(model.image(SENSOR, near)) - _mean_free(d)).max(axis=1)
    assert np.all(e <= 0.02 * np.ptp(d, axis=1))


def test_poses_closer_than_the_tables_are_solved_directly(library):
    cylinder = circle((0.5, 0.0), 0.1, AL, "c")
    scene = _scene(cylinder)
    model = SuperposedSceneModel.from_scene(scene, library)
    gap = 0.3 * PANEL  # inside the table's inner radius (one panel)
    r = 0.1 + SENSOR.radius + gap
    poses = np.array([[0.5 - r, 0.0, 0.4], [0.5, r, -1.0]])
    got = model.image(SENSOR, poses)
    assert np.all(np.isfinite(got))
    alone = _direct(Scene((cylinder,)), poses)
    frame = _direct(Scene(FRAME), poses)
    # frame strip + the isolated cylinder's own direct solve, as the docs say
    assert np.allclose(got, alone + frame, rtol=0, atol=1e-3 * np.ptp(alone, axis=1).max())


def test_tables_are_shared_and_translation_moves_the_image(library):
    a = SuperposedSceneModel.from_scene(_scene(circle((0.4, 0.1), 0.08, WOOD, "c")), library)
    kinds, solves = library.kinds, library.solves
    b = SuperposedSceneModel.from_scene(_scene(circle((0.6, 0.1), 0.08, WOOD, "c")), library)
    assert (library.kinds, library.solves) == (kinds, solves)
    poses = _poses(a, 12, seed=3, x=(0.2, 0.6))
    moved = poses + np.array([0.2, 0.0, 0.0])
    assert np.allclose(b.image(SENSOR, moved), a.image(SENSOR, poses), rtol=1e-9, atol=1e-15)


def test_contract(library):
    model = SuperposedSceneModel.from_scene(
        _scene(circle((0.5, 0.0), 0.1, AL, "c")), library)
    check_field_model(model, sensor=SENSOR,
                      poses=np.array([[0.2, 0.2, 0.1], [0.8, -0.25, 2.0], [0.5, 0.3, -1.0]]))


def test_scenes_it_cannot_model_are_refused(library):
    with pytest.raises(ParameterError, match="barricade on each side"):
        SuperposedSceneModel.from_scene(Scene((circle((0.5, 0.0), 0.1, AL),)), library)
    wedge = polygon([(0.0, -0.5), (1.0, -0.5), (0.5, -0.3)], AL, "wedge")
    with pytest.raises(ParameterError, match="straight"):
        SuperposedSceneModel.from_scene(Scene((*FRAME, wedge)), library)
    with pytest.raises(ParameterError, match="sensor"):
        SuperposedSceneModel.from_scene(_scene(), library).image(RingSensor(), [0.5, 0, 0])


def test_a_scenario_selects_it(tmp_path):
    from electrolocation.assembly import build_model
    from electrolocation.scenario import SceneEnvironment

    path = tmp_path / "field.toml"
    path.write_text(
        'name = "small field"\nfrequency = 100.0\nwater = "water"\n\n'
        '[[obstacle]]\nshape = "rectangle"\nx = [-0.5, 1.5]\ny = [-0.58, -0.5]\n'
        'material = "aluminium"\n\n'
        '[[obstacle]]\nshape = "rectangle"\nx = [-0.5, 1.5]\ny = [0.5, 0.58]\n'
        'material = "aluminium"\n\n'
        '[[obstacle]]\nshape = "circle"\ncenter = [0.5, 0.1]\nradius = 0.1\n'
        'material = "aluminium"\n', encoding="utf-8")
    env = SceneEnvironment(model="scene", scene=str(path), panel_size=PANEL,
                           scene_model="superposed")
    model = build_model(env, SENSOR)
    assert isinstance(model, SuperposedSceneModel)
    poses = np.array([[0.2, -0.2, 0.3], [0.8, 0.35, -2.0]])
    direct = BemModel(model.scene, **BEM).image(SENSOR, poses)
    error = np.abs(_mean_free(model.image(SENSOR, poses)) - _mean_free(direct))
    assert error.max() <= 0.02 * np.ptp(direct, axis=1).max()
