"""The superposed model of random fields: the frame plus isolated cylinders.

Checked against the direct BEM of the same scene (not against the tables' own output): the
frame's strip table is exact along the barricades, a scene's image is within the stated
interaction bound of the direct one (straight barricades and a tank), poses too close for a
table are solved directly, tables are shared between scenes (translating a cylinder translates
its image; a tank's frame is tabulated once, and a second library loads it from the disk
cache), and a cylinder beyond its table's reach is left out within the stated bound.
"""

import dataclasses
import warnings

import numpy as np
import pytest

from electrolocation import RingSensor
from electrolocation.errors import AccuracyWarning, ParameterError
from electrolocation.field.bem import BemModel
from electrolocation.field.fast import FastSettings
from electrolocation.field.fast.superposed import (
    PlaneTable,
    SceneLibrary,
    StripTable,
    SuperposedSceneModel,
    frame_region,
)
from electrolocation.materials import PRESETS
from electrolocation.scene import Scene, circle, rectangle
from electrolocation.scene.files import load_scene
from electrolocation.scene.generate import generate_scene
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
    across = rectangle((0.0, 0.2), (-0.3, 0.3), AL, "plate across the course")
    with pytest.raises(ParameterError, match="crosses y = 0"):
        SuperposedSceneModel.from_scene(Scene((*FRAME, across)), library)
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


# -- beyond a disc table's reach ------------------------------------------------------------


def test_a_cylinder_beyond_its_reach_is_left_out_within_the_bound(library):
    # library.reach = 3 m: at x = -2.2 m the near cylinder is within reach, the far one not.
    near, far = circle((0.2, 0.1), 0.1, AL, "near"), circle((1.2, -0.2), 0.1, AL, "far")
    model = SuperposedSceneModel.from_scene(_scene(near, far), library)
    poses = np.array([[-2.2, 0.0, 0.3], [-6.5, 0.1, -2.0], [0.5, -0.3, 1.0]])
    got = model.image(SENSOR, poses)
    assert np.all(np.isfinite(got))
    # what is left out is exactly the far cylinder (and at x = -6.5 m both)
    assert np.allclose(got[0], SuperposedSceneModel.from_scene(_scene(near), library).image(
        SENSOR, poses[0]), rtol=1e-12, atol=0.0)
    assert np.allclose(got[1], SuperposedSceneModel.from_scene(_scene(), library).image(
        SENSOR, poses[1]), rtol=1e-12, atol=0.0)
    # a pose in reach of both still sees both
    both = _direct(_scene(near, far), poses[2:])
    assert np.abs(_mean_free(got[2:]) - _mean_free(both)).max() <= 0.02 * np.ptp(both)
    # the bound: the direct image of the cylinder alone, at 1.5 and 3 times the reach
    unit = RingSensor(radius=SENSOR.radius, current=1.0)
    alone = SuperposedSceneModel.from_scene(_scene(far), library)
    assert 0.0 < alone.far_bound < 1e-4  # V/A: 0.1 µV at the default 1 mA
    r = np.array([1.5, 3.0])[:, None] * library.reach
    distant = np.column_stack([1.2 - r, np.full_like(r, -0.2), np.array([[0.4], [2.0]])])
    isolated = _direct(Scene((far,)), distant) / SENSOR.current * unit.current
    assert np.abs(isolated).max() <= alone.far_bound


# -- tank scale: a glass tank around two short barricade plates -----------------------------

TANK_SENSOR = RingSensor(radius=0.0375)
TANK_PANEL = 0.04  # coarse for the tests (the scenarios: 1 cm, 6 mm plates, 3 cm glass)
TANK_BEM = {"dimension": "2.5d", "panel_size": TANK_PANEL}
#: The course's middle (the tests' frame table; poses outside are the frame's direct solves).
TANK_REGION = (-0.45, -0.35, 0.45, 0.35)


def _tank(seed, tmp_path):
    path = tmp_path / f"tank-{seed}.toml"
    path.write_text(generate_scene("field", scale="tank", seed=seed,
                                   materials="conductive").toml(), encoding="utf-8")
    scene = load_scene(path)
    coarse = [dataclasses.replace(o, panel_size=2 * TANK_PANEL if o.is_enclosure else None)
              for o in scene.obstacles]
    return dataclasses.replace(scene, obstacles=tuple(coarse))


def _tank_library(folder, size):
    return SceneLibrary(TANK_SENSOR, TANK_BEM, scene_size=size, reach=2.0 * size,
                        tolerance=1e-3, rotations=4, region=TANK_REGION, cache_dir=folder,
                        frame_settings=FastSettings(tolerance=3e-2, nodes=5))


@pytest.fixture(scope="module")
def tank(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tank")
    fields = [_tank(seed, folder) for seed in (0, 1)]
    library = _tank_library(folder / "cache", fields[0].size)
    return library, fields, folder / "cache"


def _tank_poses(model, count, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        pose = [rng.uniform(-0.55, 0.55), rng.uniform(-0.43, 0.43), rng.uniform(-np.pi, np.pi)]
        if model.clearance(np.array(pose), TANK_SENSOR.radius) >= TANK_PANEL:
            out.append(pose)
    return np.array(out)


def test_tank_frame_region_is_the_course_water(tmp_path):
    frame = Scene(tuple(o for o in _tank(0, tmp_path).obstacles if o.outline is None))
    assert frame_region(frame) == pytest.approx((-0.6, -0.47, 0.6, 0.47), abs=1e-12)


def test_tank_field_within_the_interaction_bound(tank):
    # Steel cylinders between aluminium plates in a glass tank, against the direct BEM of the
    # whole field: the mean-free image within 4 % of the largest peak-to-peak (measured
    # 1.7 %; the frame alone misses by 28 %, the cylinders alone by 68 %). Poses beyond the
    # table's region (near the plates, the tank's ends) come from the frame's direct BEM.
    library, (field, _), _ = tank
    model = SuperposedSceneModel.from_scene(field, library)
    assert isinstance(model._strip, PlaneTable)
    poses = _tank_poses(model, 12, seed=4)
    covered = model._strip.covers(poses[:, 1], poses[:, 0])
    assert 0 < covered.sum() < len(poses)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        direct = BemModel(field, scene_size=field.size, **TANK_BEM).image(TANK_SENSOR, poses)
        frame = BemModel(model._frame_model.scene, scene_size=field.size,
                         **TANK_BEM).image(TANK_SENSOR, poses[covered])
    error = np.abs(_mean_free(model.image(TANK_SENSOR, poses)) - _mean_free(direct))
    assert error.max() <= 0.04 * np.ptp(direct, axis=1).max()
    # the frame's table itself: the frame's direct BEM (measured 1e-5 of its peak-to-peak)
    table = model._strip.image(TANK_SENSOR.receptors, poses[covered, 1], poses[covered, 2],
                               poses[covered, 0]) * TANK_SENSOR.current
    assert np.abs(table - frame).max() <= 1e-3 * np.ptp(frame, axis=1).max()


def test_tank_frame_is_built_once_and_cached(tank):
    library, (first, second), cache = tank
    a = SuperposedSceneModel.from_scene(first, library)
    frames, solves = library.frames, library.solves
    b = SuperposedSceneModel.from_scene(second, library)
    assert (library.frames, library.solves) == (frames, solves) == (1, solves)
    assert b._strip is a._strip and b._frame_model is a._frame_model
    # a second process (another library on the same cache) loads the frame, solving nothing
    again = _tank_library(cache, first.size)
    c = SuperposedSceneModel.from_scene(first, again)
    assert c._strip.solves == 0 and c._strip is not a._strip
    poses = _tank_poses(a, 6, seed=5)
    served = c._strip.covers(poses[:, 1], poses[:, 0]) & c._frame_model.resolved(poses)
    assert np.allclose(c.image(TANK_SENSOR, poses[served]), a.image(TANK_SENSOR, poses[served]),
                       rtol=1e-12, atol=0.0)
    # the rest: the loaded frame's fallback is its direct BEM built on first need, in single
    # precision (the built one's is the double direct model the table was built with)
    assert np.allclose(c.image(TANK_SENSOR, poses[~served]),
                       a.image(TANK_SENSOR, poses[~served]), rtol=1e-6, atol=0.0)


def test_straight_frames_keep_the_strip(library):
    model = SuperposedSceneModel.from_scene(_scene(), library)
    assert isinstance(model._strip, StripTable)
    y = np.array([-0.2, 0.1])
    assert np.array_equal(model._strip.covers(y), model._strip.covers(y, np.array([0.0, 9.0])))
