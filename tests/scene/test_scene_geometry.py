"""Scenes: obstacle validation, overlap rules, clearance and collision queries, mirroring."""

import numpy as np
import pytest
from shapely.geometry import Polygon

from electrolocation import Pose
from electrolocation.errors import GeometryError, ParameterError
from electrolocation.materials import PRESETS, Material
from electrolocation.scene import (
    Obstacle,
    Scene,
    circle,
    cluttered_corridor,
    ellipse,
    enclosure,
    obstacle_field,
    plates_tunnel,
    polygon,
    rectangle,
    wall,
)

AL, WOOD = PRESETS["aluminium"], PRESETS["wood"]


def test_polygons_are_oriented_with_outward_normals():
    # given clockwise, stored counter-clockwise; holes clockwise
    ring = polygon([(0, 0), (0, 1), (1, 1), (1, 0)], AL)
    assert ring.geometry.exterior.is_ccw
    tank = enclosure((-1, 1), (-0.5, 0.5), 0.02, PRESETS["glass"])
    assert tank.is_enclosure and not tank.geometry.interiors[0].is_ccw


@pytest.mark.parametrize(
    ("make", "needle"),
    [
        (lambda: polygon([(0, 0), (2, 2), (2, 0), (0, 1)], AL), "Self-intersection"),
        (lambda: polygon([(0, 0), (1, 0), (2, 0)], AL), "zero area"),
        (lambda: polygon([(0, 0), (1, 0)], AL), "at least three"),
        (lambda: rectangle((0, 0), (0, 1), AL), "max > min"),
        (lambda: wall((0, 0), (0, 0), 0.01, AL), "zero length"),
        (lambda: circle((0, 0), -0.1, AL), "radius=-0.1"),
        (lambda: ellipse((0, 0), (0.1, 0.0), AL), "semi_axes\\[1\\]=.*0.0"),
        (lambda: polygon([(0, 0), (1, 0), (1, np.nan)], AL), "finite"),
        (lambda: Obstacle("not a polygon", AL), "shapely Polygon"),
        (lambda: polygon([(0, 0), (1, 0), (1, 1)], AL, holes=[[(5, 5), (6, 5), (6, 6)]]),
         "invalid polygon"),
    ],
)
def test_invalid_shapes_are_refused(make, needle):
    # GeometryError for shapes, ParameterError (its base) for bad numbers
    with pytest.raises(ParameterError, match=needle):
        make()


def test_negative_material_values_are_refused():
    with pytest.raises(ParameterError, match="conductivity=-1"):
        Material("bad", -1.0, 1.0)
    with pytest.raises(ParameterError, match="relative_permittivity=-2"):
        Material("bad", 1.0, -2.0)


def test_overlapping_or_touching_obstacles_of_different_materials_are_refused():
    with pytest.raises(GeometryError, match="overlap"):
        Scene((rectangle((0, 1), (0, 1), AL, "a"), circle((1, 1), 0.2, WOOD, "b")))
    with pytest.raises(GeometryError, match="touch"):
        Scene((rectangle((0, 1), (0, 1), AL, "a"), rectangle((1, 2), (0, 1), WOOD, "b")))
    # the same material may overlap (merged into one body by the solver)
    scene = Scene((rectangle((0, 1), (0, 1), AL), circle((1, 1), 0.2, AL)))
    assert len(scene.obstacles) == 2


def test_water_must_conduct_at_dc():
    with pytest.raises(ParameterError, match="water"):
        Scene((), Material("dry", 0.0, 80.0), 0.0)
    assert Scene((), Material("dielectric water", 0.0, 80.0), 100.0).water_admittivity.imag > 0


def test_clearance_of_rectangles_and_circles_is_exact():
    scene = Scene((rectangle((-1, 1), (0.2, 0.3), AL), circle((0, -0.5), 0.1, WOOD)))
    poses = Pose(np.zeros(4), np.array([0.0, 0.19, 0.25, -0.2]), np.zeros(4))
    gap = scene.clearance(poses, 0.05)
    # 0.2 − 0.05; 0.01 − 0.05 (overlap); inside: −0.05 − 0.05; circle: 0.3 − 0.1 − 0.05
    np.testing.assert_allclose(gap, [0.15, -0.04, -0.1, 0.15], atol=2e-6)
    np.testing.assert_array_equal(scene.collides(poses, 0.05), [False, True, True, False])


def test_clearance_is_batched_and_matches_pointwise(rng):
    scene = cluttered_corridor("mixed")
    poses = Pose(rng.uniform(-1, 1, (3, 5)), rng.uniform(-0.2, 0.2, (3, 5)),
                 rng.uniform(-3, 3, (3, 5)))
    batch = scene.clearance(poses, 0.0375)
    assert batch.shape == (3, 5)
    one = [scene.clearance(poses[i, j], 0.0375) for i in range(3) for j in range(5)]
    np.testing.assert_allclose(batch.reshape(-1), np.array(one).reshape(-1), rtol=0, atol=0)


def test_empty_scene_has_infinite_clearance():
    assert np.isinf(Scene().clearance([0.0, 0.0, 0.0], 0.1))
    assert Scene().is_empty and Scene().size == 0.0


def test_enclosure_clearance_measures_to_the_inner_wall():
    tank = Scene((enclosure((-0.5, 0.5), (-0.3, 0.3), 0.01, PRESETS["glass"]),))
    np.testing.assert_allclose(tank.clearance([0.0, 0.2, 0.0], 0.05), 0.05, atol=1e-12)
    assert tank.clearance([0.0, 0.305, 0.0], 0.0) < 0  # in the glass


def test_mirrored_scene_mirrors_every_obstacle():
    scene = obstacle_field("mixed")
    mirrored = scene.mirrored()
    for a, b in zip(scene.obstacles, mirrored.obstacles, strict=True):
        flipped = np.asarray(b.geometry.exterior.coords) * [1, -1]
        assert Polygon(flipped).symmetric_difference(a.geometry).area < 1e-12
        if a.outline is not None:
            assert b.outline.center == (a.outline.center[0], -a.outline.center[1])


def test_builders_give_the_chapter_4_environments():
    tunnel = plates_tunnel(0.15)
    assert [o.geometry.bounds for o in tunnel.obstacles] == [
        (-1.5, 0.15, 1.5, 0.16), (-1.5, -0.16, 1.5, -0.15)]
    for case in ("conducting", "insulating", "mixed"):
        kinds = {tunnel.is_conductive(o) for o in cluttered_corridor(case).obstacles}
        assert kinds == {"conducting": {True}, "insulating": {False},
                         "mixed": {True, False}}[case]
    field = obstacle_field("conducting", rows=2, columns=3)
    assert len(field.obstacles) == 2 * 3 + 2
    with pytest.raises(GeometryError, match="overlap"):
        obstacle_field(radius=0.2, spacing=0.3)
