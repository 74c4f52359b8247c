"""Analytic images: boundary conditions, symmetries, series tolerance, cross-checks, bad input."""

import itertools

import numpy as np
import pytest

from electrolocation import Pose, RingSensor
from electrolocation.errors import GeometryError, ParameterError, UnknownNameError
from electrolocation.field import Arena, Tunnel, Wall, make_model
from electrolocation.field.base import FieldModel, free_space_potential

SENSOR = RingSensor()
SIGMA = 0.01  # default water


def _random_tunnel_poses(rng, n, half_width, margin=0.01):
    reach = half_width - SENSOR.radius - margin
    return Pose(rng.uniform(-1, 1, n), rng.uniform(-reach, reach, n), rng.uniform(-np.pi, np.pi, n))


def brute_force_tunnel(model: Tunnel, pose, orders: int = 20000) -> np.ndarray:
    """Independent reference: the image series summed directly to ``orders`` per side."""
    receptors = SENSOR.receptor_positions(pose)
    charges = SENSOR.electrode_positions(pose)
    q = SENSOR.electrode_currents
    total = np.zeros(SENSOR.receptors)
    for mirror, offset, period, sign, skip in model._families():
        orders_l = np.arange(-orders, orders + 1)
        if skip:
            orders_l = orders_l[orders_l != 0]
        dx = charges[:, 0][None, :] - receptors[:, 0][:, None]
        image_y = mirror * charges[:, 1][None, :] + offset + period * orders_l[:, None]
        dy = image_y[None, :, :] - receptors[:, 1][:, None, None]
        total += sign * np.sum(q / np.sqrt(dx[:, None, :] ** 2 + dy**2), axis=(1, 2))
    return total / (4 * np.pi * SIGMA)


def test_models_satisfy_the_protocol():
    for model in (Wall(), Tunnel(), Arena()):
        assert isinstance(model, FieldModel)


# --- boundary conditions --------------------------------------------------------------------


def test_grounded_wall_total_potential_vanishes_on_the_wall():
    pose = Pose(0.2, 0.07, 0.6)
    points = np.stack([np.linspace(-0.5, 0.5, 41), np.zeros(41)], axis=-1)
    total = free_space_potential(SENSOR, pose, points, SIGMA) + Wall().image_potential(
        SENSOR, pose, points
    )
    scale = np.max(np.abs(free_space_potential(SENSOR, pose, points, SIGMA)))
    assert np.max(np.abs(total)) < 1e-12 * scale


@pytest.mark.parametrize("wall_y", [0.15, -0.15])
def test_grounded_tunnel_total_potential_vanishes_on_both_walls(wall_y):
    model = Tunnel(0.15, rtol=1e-9)
    pose = Pose(0.0, 0.05, 0.4)
    points = np.stack([np.linspace(-0.4, 0.4, 33), np.full(33, wall_y)], axis=-1)
    free = free_space_potential(SENSOR, pose, points, SIGMA)
    total = free + model.image_potential(SENSOR, pose, points)
    # the series tolerance is relative to the image; the free potential on the wall is of the
    # same order, so 1e-7 of its peak is a strict bound for rtol = 1e-9
    assert np.max(np.abs(total)) < 1e-7 * np.max(np.abs(free))


@pytest.mark.parametrize("boundary", ["insulator", "mixed"])
def test_insulating_tunnel_wall_carries_no_normal_current(boundary):
    kwargs = {"boundary": "insulator"} if boundary == "insulator" else {
        "upper": "insulator", "lower": "conductor"}
    model = Tunnel(0.15, rtol=1e-10, **kwargs)
    pose = Pose(0.0, 0.04, -0.3)
    h = 1e-5
    x = np.linspace(-0.3, 0.3, 25)

    def total(y):
        points = np.stack([x, np.full_like(x, y)], axis=-1)
        return free_space_potential(SENSOR, pose, points, SIGMA) + model.image_potential(
            SENSOR, pose, points
        )

    normal_field = (total(0.15 + h) - total(0.15 - h)) / (2 * h)
    free_field = (
        free_space_potential(SENSOR, pose, np.stack([x, np.full_like(x, 0.15 + h)], -1), SIGMA)
        - free_space_potential(SENSOR, pose, np.stack([x, np.full_like(x, 0.15 - h)], -1), SIGMA)
    ) / (2 * h)
    assert np.max(np.abs(normal_field)) < 1e-5 * np.max(np.abs(free_field))


def test_grounded_sphere_total_potential_vanishes_on_the_sphere():
    model = Arena(0.5)
    pose = Pose(0.3, -0.1, 2.0)
    angle = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    points = 0.5 * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    free = free_space_potential(SENSOR, pose, points, SIGMA)
    total = free + model.image_potential(SENSOR, pose, points)
    assert np.max(np.abs(total)) < 1e-12 * np.max(np.abs(free))


def test_insulating_sphere_has_no_normal_current():
    model = Arena(0.5, boundary="insulator")
    pose = Pose(0.25, 0.1, -1.0)
    angle = np.linspace(0, 2 * np.pi, 60, endpoint=False)
    direction = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
    h = 1e-6

    def total(r):
        points = r * direction
        return free_space_potential(SENSOR, pose, points, SIGMA) + model.image_potential(
            SENSOR, pose, points
        )

    normal = (total(0.5) - total(0.5 - 2 * h)) / (2 * h)
    free = (free_space_potential(SENSOR, pose, 0.5 * direction, SIGMA)
            - free_space_potential(SENSOR, pose, (0.5 - 2 * h) * direction, SIGMA)) / (2 * h)
    assert np.max(np.abs(normal)) < 1e-4 * np.max(np.abs(free))


# --- symmetries and structure ----------------------------------------------------------------


@pytest.mark.parametrize(
    "model",
    [
        Tunnel(0.15, rtol=1e-11),
        Tunnel(0.15, boundary="insulator", rtol=1e-11),
        Arena(0.5),
        Arena(0.5, boundary="insulator"),
    ],
    ids=["tunnel-c", "tunnel-i", "arena-c", "arena-i"],
)
def test_mirrored_pose_gives_mirrored_image(model):
    pose = Pose(0.3, 0.05, 0.4)
    mirrored = Pose(0.3, -0.05, -0.4)
    image = model.image(SENSOR, pose)
    mirror_image = model.image(SENSOR, mirrored)
    reflected_index = (-np.arange(SENSOR.receptors)) % SENSOR.receptors
    # exact for the arena; for the tunnel the truncation windows of the two poses differ, so the
    # symmetry holds to the series tolerance
    np.testing.assert_allclose(mirror_image, image[reflected_index], rtol=1e-9)


@pytest.mark.parametrize("boundary", ["conductor", "insulator"])
def test_centred_tunnel_image_has_no_sine_harmonics(boundary):
    image = Tunnel(0.15, boundary=boundary, rtol=1e-12).image(SENSOR, Pose(0.0, 0.0, 0.0))
    gamma = SENSOR.gamma
    scale = np.sum(np.abs(image))
    for n in range(1, SENSOR.receptors // 2):
        assert abs(np.sum(image * np.sin(n * gamma))) < 1e-11 * scale
    # the odd cosine harmonics vanish too (the image is symmetric about the heading axis and
    # about the cross axis), while the even ones carry the image
    assert abs(np.sum(image * np.cos(gamma))) < 1e-11 * scale
    assert abs(np.sum(image * np.cos(2 * gamma))) > 1e-3 * scale


def test_image_peaks_towards_the_nearer_wall_and_grows():
    model = Tunnel(0.15)
    images = model.image(SENSOR, Pose(0.0, np.array([0.02, 0.05, 0.08]), 0.0))
    # receptor 4 looks to the left (gamma = 90 deg), towards the wall at y = +a
    assert np.all(np.argmax(images, axis=-1) == 4)
    assert np.all(np.diff(images.max(axis=-1)) > 0)


def test_insulating_wall_image_is_exactly_the_negative_of_the_conducting_one(rng):
    poses = Pose(rng.uniform(-1, 1, 20), rng.uniform(0.05, 0.5, 20), rng.uniform(-3, 3, 20))
    conducting = Wall("conductor").image(SENSOR, poses)
    insulating = Wall("insulator").image(SENSOR, poses)
    np.testing.assert_array_equal(insulating, -conducting)


def test_batched_images_equal_per_pose_images(rng):
    poses = _random_tunnel_poses(rng, 12, 0.15).reshape(3, 4)
    for model in (Tunnel(0.15), Tunnel(0.15, upper="insulator"), Arena(0.6), Wall()):
        if isinstance(model, Wall):
            batch = Pose(poses.x, np.abs(poses.y) + 0.05, poses.theta)
        elif isinstance(model, Arena):
            batch = Pose(0.3 * poses.x, poses.y, poses.theta)
        else:
            batch = poses
        batched = model.image(SENSOR, batch)
        assert batched.shape == (3, 4, 16)
        for i in range(3):
            for j in range(4):
                np.testing.assert_allclose(batched[i, j], model.image(SENSOR, batch[i, j]),
                                           rtol=1e-12)


# --- the tunnel series -----------------------------------------------------------------------


@pytest.mark.parametrize(
    "walls",
    [("conductor", "conductor"), ("insulator", "insulator"), ("conductor", "insulator")],
)
def test_tunnel_series_meets_its_tolerance(rng, walls):
    rtol = 1e-6
    model = Tunnel(0.15, upper=walls[0], lower=walls[1], rtol=rtol)
    poses = _random_tunnel_poses(rng, 6, 0.15, margin=0.002)
    result = model.evaluate(SENSOR, poses)
    for i in range(6):
        reference = brute_force_tunnel(model, poses[i])
        error = np.max(np.abs(result.image[i] - reference)) / np.max(np.abs(reference))
        assert error <= rtol
        # the reported estimate bounds the true error
        assert error <= result.error_estimate[i] + 1e-9
        assert result.error_estimate[i] <= rtol


def test_tunnel_series_converges_monotonically():
    model = Tunnel(0.15, boundary="insulator")
    pose = Pose(0.0, -0.06, 0.5)
    reference = brute_force_tunnel(model, pose)
    errors = [
        np.max(np.abs(model.evaluate(SENSOR, pose, terms=terms).image - reference))
        for terms in range(1, 6)
    ]
    assert all(later < earlier for earlier, later in itertools.pairwise(errors))
    assert errors[-1] < 1e-8 * np.max(np.abs(reference))


def test_tighter_tolerance_uses_more_terms():
    pose = Pose(0.0, 0.0, 0.0)
    loose = Tunnel(0.15, rtol=1e-3).evaluate(SENSOR, pose)
    tight = Tunnel(0.15, rtol=1e-10).evaluate(SENSOR, pose)
    assert tight.terms > loose.terms


# --- cross-checks between models -------------------------------------------------------------


def test_wide_tunnel_near_one_wall_approaches_the_single_wall():
    a = 20.0
    tunnel = Tunnel(a).image(SENSOR, Pose(0.0, a - 0.08, 0.3))
    # the tunnel wall at y = +a seen from y = a - 0.08 is the wall on y = 0 seen from 0.08,
    # mirrored (heading -0.3, receptor order reversed)
    wall = Wall().image(SENSOR, Pose(0.0, 0.08, -0.3))[(-np.arange(16)) % 16]
    np.testing.assert_allclose(tunnel, wall, rtol=2e-4)


def test_large_sphere_near_its_boundary_approaches_the_wall():
    a = 200.0
    arena = Arena(a).image(SENSOR, Pose(a - 0.08, 0.0, 0.4))
    # the wall is at x = a; rotate: in the wall frame the outward direction is -y
    wall = Wall().image(SENSOR, Pose(0.0, 0.08, 0.4 - np.pi / 2))
    np.testing.assert_allclose(arena, wall, rtol=5e-3)


def test_corrected_kelvin_images_differ_from_eq_2_4():
    """Eq. 2.4's factor a/d = b/a instead of a/b gives an image that violates the boundary."""
    a = 0.5
    pose = Pose(0.35, 0.0, 0.0)
    points = np.array([[a, 0.0]])
    charges = SENSOR.electrode_positions(pose)
    b = np.hypot(charges[:, 0], charges[:, 1])
    image_pos = charges * (a * a / b**2)[:, None]
    distance = np.hypot(*(points - image_pos).T)
    eq_2_4 = -(b / a) * SENSOR.electrode_currents / distance / (4 * np.pi * SIGMA)
    free = free_space_potential(SENSOR, pose, points, SIGMA)
    ours = Arena(a).image_potential(SENSOR, pose, points)
    assert abs(free[0] + ours[0]) < 1e-12 * abs(free[0])
    assert abs(free[0] + eq_2_4.sum()) > 0.1 * abs(free[0])


# --- bad input -------------------------------------------------------------------------------


def test_receptor_beyond_a_tunnel_wall_is_rejected():
    with pytest.raises(GeometryError, match="tunnel wall") as info:
        Tunnel(0.15).image(SENSOR, [[0.0, 0.0, 0.0], [0.0, 0.15 - 0.0375, 0.0]])
    assert info.value.parameter == "poses"
    assert "pose 1" in str(info.value) and "0.1125" in str(info.value)


def test_receptor_on_or_behind_the_wall_is_rejected():
    with pytest.raises(GeometryError, match="wall at y = 0"):
        Wall().image(SENSOR, [0.0, 0.03, 0.0])


def test_receptor_outside_the_arena_is_rejected():
    with pytest.raises(GeometryError, match="arena"):
        Arena(0.5).image(SENSOR, [0.47, 0.0, 0.0])


@pytest.mark.parametrize(
    ("factory", "name"),
    [
        (lambda: Tunnel(0.0), "half_width"),
        (lambda: Tunnel(-0.1), "half_width"),
        (lambda: Arena(0.0), "radius"),
        (lambda: Tunnel(0.15, rtol=0.0), "rtol"),
    ],
)
def test_non_positive_sizes_are_rejected(factory, name):
    with pytest.raises(ParameterError) as info:
        factory()
    assert info.value.parameter == name


def test_nan_pose_is_rejected_by_every_model():
    for model in (Wall(), Tunnel(), Arena()):
        with pytest.raises(ParameterError, match="finite"):
            model.image(SENSOR, [0.0, np.nan, 0.0])


def test_unknown_model_and_boundary_names_suggest_the_nearest():
    with pytest.raises(UnknownNameError, match="did you mean 'tunnel'"):
        make_model("tunel")
    with pytest.raises(UnknownNameError, match="did you mean 'insulator'"):
        Tunnel(0.15, boundary="insulater")
