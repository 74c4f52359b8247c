"""Fast scene model: against the direct BEM, the field-model contract, fallback, sensors.

The models are tabulated over small regions next to small obstacles with coarse settings, so
that each builds in a few seconds; the tolerance is the issue's (1 % of the direct image's
peak-to-peak, at poses at least one panel length from every obstacle).
"""

import warnings

import numpy as np
import pytest

from electrolocation import Pose, RingSensor
from electrolocation.errors import AccuracyWarning, GeometryError, ParameterError
from electrolocation.field.base import FieldModel
from electrolocation.field.fast import FastSceneModel, FastSettings, scene_model
from electrolocation.field.fast.build import fourier_coefficients
from electrolocation.field.fast.chebyshev import (
    barycentric_weights,
    chebyshev_points,
    lagrange_basis,
    trailing_coefficients,
)
from electrolocation.materials import PRESETS, Material
from electrolocation.scene import Scene, circle

SENSOR = RingSensor()
PANEL = 0.01
REGION = (0.085, -0.03, 0.145, 0.03)
COARSE = FastSettings(nodes=5, rotations=2, tolerance=1e-2, max_cell=0.06)

CASES = {
    "conducting": (Scene((circle((0.0, 0.0), 0.03, PRESETS["aluminium"]),)), None),
    "insulating, finite depth": (Scene((circle((0.0, 0.0), 0.035, PRESETS["pvc"]),)), 0.3),
    "complex contrast": (Scene((circle((0.0, 0.0), 0.03, Material("lossy", 0.002, 4e5)),),
                               frequency=1000.0), None),
    "mixed": (Scene((circle((0.0, 0.0), 0.03, PRESETS["aluminium"]),
                     circle((0.23, 0.0), 0.035, PRESETS["pvc"]))), None),
}


def _build(scene, depth=None, settings=COARSE, **options):
    return scene_model(scene, SENSOR, panel_size=PANEL, depth=depth, settings=settings,
                       bounds=REGION, cache=False, **options)


@pytest.fixture(scope="module")
def models():
    return {name: _build(scene, depth) for name, (scene, depth) in CASES.items()}


def _random_poses(scene, rng, count=120):
    x0, y0, x1, y1 = REGION
    poses = np.column_stack([rng.uniform(x0, x1, count), rng.uniform(y0, y1, count),
                             rng.uniform(-np.pi, np.pi, count)])
    return poses[scene.clearance(poses, SENSOR.radius) >= PANEL]


@pytest.mark.parametrize("case", list(CASES))
def test_images_match_the_direct_bem_within_one_percent(models, case):
    model = models[case]
    poses = _random_poses(model.scene, np.random.default_rng(11))
    served = model.resolved(poses)
    assert served.mean() > 0.5  # most of the region is tabulated, not left to the fallback
    poses = poses[served]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        reference = model.direct.image(SENSOR, poses)
    images = model.image(SENSOR, poses)
    peak_to_peak = reference.max(axis=-1) - reference.min(axis=-1)
    error = np.abs(images - reference).max(axis=-1) / peak_to_peak
    assert error.max() <= 0.01, f"{case}: max error {error.max():.3%} of peak-to-peak"


def test_model_satisfies_the_field_model_contract(models):
    model = models["conducting"]
    assert isinstance(model, FieldModel)
    assert isinstance(model, FastSceneModel)
    rng = np.random.default_rng(3)
    poses = Pose(rng.uniform(0.1, 0.13, (2, 3)), rng.uniform(-0.015, 0.015, (2, 3)),
                 rng.uniform(-np.pi, np.pi, (2, 3)))
    batch = model.image(SENSOR, poses)
    assert batch.shape == (2, 3, SENSOR.receptors)
    single = np.array([[model.image(SENSOR, poses[i, j]) for j in range(3)] for i in range(2)])
    assert single.shape == (2, 3, SENSOR.receptors)
    np.testing.assert_allclose(batch, single, rtol=1e-12, atol=0.0)
    assert model.image(SENSOR, [0.12, 0.0, 0.3]).shape == (SENSOR.receptors,)
    # circles exact here, their 256-gon in the scene: within 1e-4 of the radius
    np.testing.assert_allclose(model.clearance(poses, SENSOR.radius),
                               model.scene.clearance(poses, SENSOR.radius), rtol=0, atol=3e-6)
    with pytest.raises(ParameterError):
        model.image(SENSOR, [0.12, 0.0])
    with pytest.raises(ParameterError):
        model.image(SENSOR, [0.12, np.nan, 0.0])


def test_heading_enters_through_the_ring_rotation(models):
    """Turning by one receptor spacing shifts the image by one receptor (exact symmetry)."""
    model = models["mixed"]
    pose = np.array([0.11, 0.01, 0.37])
    turned = pose + np.array([0.0, 0.0, 2 * np.pi / SENSOR.receptors])
    np.testing.assert_allclose(model.image(SENSOR, turned),
                               np.roll(model.image(SENSOR, pose), -1), rtol=1e-10, atol=1e-16)


def test_images_scale_with_the_current_and_other_sensors_are_refused(models):
    model = models["conducting"]
    pose = [0.12, 0.01, 0.2]
    doubled = RingSensor(current=2 * SENSOR.current)
    np.testing.assert_allclose(model.image(doubled, pose), 2 * model.image(SENSOR, pose),
                               rtol=1e-12)
    for other in (RingSensor(receptors=8), RingSensor(radius=0.05)):
        with pytest.raises(ParameterError, match="built for 16 receptors"):
            model.image(other, pose)
    with pytest.raises(ParameterError):
        model.image("sensor", pose)


def test_poses_outside_the_table_fall_back_to_the_direct_solve(models):
    model = models["conducting"]
    outside = np.array([[0.3, 0.0, 0.1],        # beyond the tabulated region
                        [0.074, 0.0, 0.0]])     # 6.5 mm from the disc: not resolved
    assert not model.resolved(outside).any()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        expected = model.direct.image(SENSOR, outside)
        got = model.image(SENSOR, outside)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    with pytest.raises(GeometryError):  # the direct model refuses a disc overlapping the disc
        model.image(SENSOR, [0.05, 0.0, 0.0])
    strict = FastSceneModel(model.scene, SENSOR, model.table, model.bem_settings,
                            fallback="raise")
    with pytest.raises(GeometryError, match="outside the region"):
        strict.image(SENSOR, outside)
    with pytest.raises(ParameterError):
        FastSceneModel(model.scene, SENSOR, model.table, model.bem_settings, fallback="guess")


def test_tabulated_cells_keep_their_clearance(models):
    """No tabulated point lets the sensor disc nearer an obstacle than node_clearance."""
    model = models["mixed"]
    table = model.table
    assert table.collars, "the mixed scene's cylinders should have collars"
    rng = np.random.default_rng(5)
    u = rng.uniform(0, 1, (len(table.leaf_lo), 20, 1))
    points = table.leaf_lo[:, None, :] + u * (table.leaf_hi - table.leaf_lo)[:, None, :]
    for number, tree in enumerate(table.collars):  # collar leaves are in (α, r)
        leaves = tree.leaf[tree.leaf >= 0]
        alpha, r = points[leaves, :, 0], points[leaves, :, 1]
        centre = table.collar_centre[number]
        points[leaves] = np.stack([centre[0] + r * np.cos(alpha),
                                   centre[1] + r * np.sin(alpha)], axis=-1)
    gap = model.scene.clearance(np.concatenate([points, 0 * points[..., :1]], axis=-1),
                                SENSOR.radius)
    assert gap.min() >= COARSE.node_clearance * PANEL * (1 - 1e-6)


def test_chebyshev_interpolation_is_exact_for_polynomials():
    count = 5
    nodes, weights = chebyshev_points(count), barycentric_weights(count)
    u = np.linspace(-1, 1, 17)
    basis = lagrange_basis(u, nodes, weights)
    polynomial = lambda x: 0.3 - 2 * x + x**3 - 0.5 * x**4  # noqa: E731 - degree p - 1
    np.testing.assert_allclose(basis @ polynomial(nodes), polynomial(u), atol=1e-13)
    np.testing.assert_allclose(basis.sum(axis=1), 1.0, atol=1e-14)
    # trailing coefficients: zero for degree ≤ p − 3, non-zero for degree p − 1
    grid = np.stack(np.meshgrid(nodes, nodes, indexing="ij"), axis=-1)
    low = (1 + grid[..., 0] * grid[..., 1] ** 2)[None, :, :, None]
    high = (grid[..., 0] ** 4 + grid[..., 1])[None, :, :, None]
    along_x, along_y = trailing_coefficients(low)
    assert along_x[0] < 1e-13 and along_y[0] < 1e-13
    along_x, along_y = trailing_coefficients(high)
    assert along_x[0] > 0.1 and along_y[0] < 1e-13


def test_fourier_coefficients_reproduce_the_samples():
    count = 32
    angles = 2 * np.pi * np.arange(count) / count
    samples = 0.2 + np.cos(3 * angles) - 0.4 * np.sin(5 * angles) + 0.1 * np.cos(16 * angles)
    coefficients = fourier_coefficients(samples)
    a, b = coefficients[: count // 2 + 1], coefficients[count // 2 + 1:]
    np.testing.assert_allclose(a[[0, 3, 16]], [0.2, 1.0, 0.1], atol=1e-14)
    np.testing.assert_allclose(b[5 - 1], -0.4, atol=1e-14)
    orders = np.arange(count // 2 + 1)
    rebuilt = (a * np.cos(orders * angles[:, None])).sum(axis=1) + (
        b * np.sin(orders[1:-1] * angles[:, None])).sum(axis=1)
    np.testing.assert_allclose(rebuilt, samples, atol=1e-13)


def _check_locate(tree, table, points):
    leaf = tree.locate(points)
    found = leaf >= 0
    assert found.any() and not found.all()
    lo, hi = table.leaf_lo[leaf[found]], table.leaf_hi[leaf[found]]
    assert np.all((points[found] >= lo - 1e-12) & (points[found] <= hi + 1e-12))
    # brute force: a point in none of this tree's tabulated leaf boxes is reported unresolved
    own = tree.leaf[tree.leaf >= 0]
    inside = np.any(np.all((points[:, None, :] >= table.leaf_lo[None, own] - 1e-12)
                           & (points[:, None, :] < table.leaf_hi[None, own] + 1e-12), axis=-1),
                    axis=1)
    assert np.array_equal(found, inside)


def test_cell_tree_locates_points_in_their_leaves(models):
    plain = _build(CASES["conducting"][0], settings=FastSettings(
        nodes=5, rotations=2, tolerance=1e-2, max_cell=0.06, discs=False))
    assert not plain.table.collars and plain.table.discs is None
    rng = np.random.default_rng(8)
    x0, y0, x1, y1 = REGION
    points = np.column_stack([rng.uniform(x0 - 0.01, x1 + 0.01, 500),
                              rng.uniform(y0 - 0.01, y1 + 0.01, 500)])
    _check_locate(plain.table.tree, plain.table, points)
    # a collar's tree, in its (α, r) coordinates
    table = models["mixed"].table
    inner, outer = table.collar_inner[0], table.collar_outer[0]
    polar = np.column_stack([rng.uniform(-np.pi, np.pi, 500),
                             rng.uniform(inner - 0.01, outer + 0.01, 500)])
    _check_locate(table.collars[0], table, polar)
    # and the plain table is accurate too (the whole scene tabulated, no cylinder split off)
    poses = _random_poses(plain.scene, np.random.default_rng(12))
    poses = poses[plain.resolved(poses)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        reference = plain.direct.image(SENSOR, poses)
    error = np.abs(plain.image(SENSOR, poses) - reference).max(axis=-1) / np.ptp(reference, axis=-1)
    assert len(poses) > 20 and error.max() <= 0.01


def test_settings_are_validated():
    with pytest.raises(ParameterError):
        FastSettings(nodes=2)
    with pytest.raises(ParameterError):
        FastSettings(tolerance=0.0)
    with pytest.raises(ParameterError):
        FastSettings(margin=-1.0)
    scene = CASES["conducting"][0]
    with pytest.raises(ParameterError):
        scene_model(scene, SENSOR, bounds=(0.1, 0.0, 0.0, 0.1), cache=False)
    with pytest.raises(ParameterError):
        scene_model("obstacle-field", SENSOR, cache=False)


def test_scenarios_choose_the_scene_model():
    from electrolocation.errors import ConfigError
    from electrolocation.scenario import load_scenario

    assert load_scenario("field-conductive").environment.scene_model == "fast"
    direct = load_scenario("field-conductive", ["environment.scene_model='direct'"])
    assert direct.environment.scene_model == "direct"
    with pytest.raises(ConfigError):
        load_scenario("field-conductive", ["environment.scene_model='quick'"])


def test_a_scenario_region_is_what_the_fast_model_tabulates(monkeypatch):
    from electrolocation import assembly
    from electrolocation.errors import ConfigError
    from electrolocation.field import fast
    from electrolocation.scenario import load_scenario

    scenario = load_scenario("field-conductive")
    assert scenario.environment.region == (-0.4, -0.95, 4.4, 0.95)  # between the barricades
    seen = {}

    def capture(scene, sensor, **options):
        seen.update(options)
        return "model"

    monkeypatch.setattr(fast, "scene_model", capture)
    assert assembly.build_model(scenario.environment, RingSensor()) == "model"
    assert seen["bounds"] == (-0.4, -0.95, 4.4, 0.95)
    for bad in ("[0.0, 0.0, -1.0, 1.0]", "[0.0, 0.0, 1.0]", "[0.0, 0.0, inf, 1.0]"):
        with pytest.raises(ConfigError, match="region"):
            load_scenario("field-conductive", [f"environment.region={bad}"])


def test_signed_distance_matches_the_scene():
    from electrolocation.field.fast.model import _SignedDistance
    from electrolocation.scene import enclosure, rectangle

    scene = Scene((enclosure((-0.5, 0.5), (-0.4, 0.4), 0.02, PRESETS["glass"]),
                   circle((0.1, 0.1), 0.05, PRESETS["aluminium"]),
                   rectangle((-0.2, -0.1), (-0.2, 0.1), PRESETS["pvc"], angle=0.3)))
    points = np.random.default_rng(4).uniform(-0.6, 0.6, (400, 2))
    np.testing.assert_allclose(_SignedDistance(scene)(points), scene.signed_distance(points),
                               rtol=0, atol=1e-5)
    empty = _SignedDistance(Scene())(points)
    assert np.all(np.isinf(empty))


def test_the_shared_field_model_checker_passes(models):
    from electrolocation.testing import check_field_model

    poses = np.array([[0.11, 0.0, 0.0], [0.12, 0.01, 0.3], [0.1, -0.01, -1.0],
                      [0.13, 0.005, 2.0]])
    for name in ("conducting", "mixed"):
        assert models[name].resolved(poses).all()  # the table itself is checked
        check_field_model(models[name], poses=poses)
