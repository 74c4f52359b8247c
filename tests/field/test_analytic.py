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


SIGNS = {"conductor": -1.0, "insulator": 1.0}  # grounded: opposite-sign images; insulating: same


def _reflected_images(y, half_width, upper, lower, reflections):
    """Images of charges at heights ``y`` in walls at ``y = ±a``, built from the physics alone.

    An image in one wall is reflected again in the other, so the images are the chains of
    successive reflections that start at the upper wall (``y → 2a − y``) or at the lower one
    (``y → −2a − y``); each reflection multiplies the charge by that wall's sign. Returns the
    heights, shape ``(2·reflections, J)``, and signs, shape ``(2·reflections,)``, of every image
    made by 1 … ``reflections`` reflections (the real charges themselves are not included).
    """
    heights, signs = [], []
    for first in ("upper", "lower"):
        height, sign, wall = np.array(y, dtype=float), 1.0, first
        for _ in range(reflections):
            if wall == "upper":
                height, sign, wall = 2 * half_width - height, sign * SIGNS[upper], "lower"
            else:
                height, sign, wall = -2 * half_width - height, sign * SIGNS[lower], "upper"
            heights.append(height)
            signs.append(sign)
    return np.array(heights), np.array(signs)


def direct_image_sum(pose, half_width, upper, lower, reflections, points=None):
    """Potential (V) of the images truncated at ``reflections`` per chain, at the receptors (or
    at ``points``), summed charge by charge as ``q / (4π σ r)``."""
    where = SENSOR.receptor_positions(pose) if points is None else np.asarray(points)
    charges = SENSOR.electrode_positions(pose)
    heights, signs = _reflected_images(charges[:, 1], half_width, upper, lower, reflections)
    dx = charges[None, None, :, 0] - where[None, :, None, 0]
    dy = heights[:, None, :] - where[None, :, None, 1]
    terms = signs[:, None, None] * SENSOR.electrode_currents / np.hypot(dx, dy)
    return terms.sum(axis=(0, 2)) / (4 * np.pi * SIGMA)


def _expected_order(upper, lower):
    """Order p of the truncation error ~ n⁻ᵖ of the direct image sum.

    Every image is a copy of the sensor's neutral, dipole-free charge set, so its potential falls
    off like D⁻³ and the tail beyond n images sums to ~n⁻². Between a pair of insulating walls all
    images have one sign and that is the rate; when a conductor is involved, consecutive images
    2a apart carry opposite signs and cancel to leading order, leaving ~n⁻³.
    """
    return 2.0 if upper == lower == "insulator" else 3.0


def reference_tunnel(pose, half_width=0.15, upper="conductor", lower="conductor", n=1000):
    """Richardson-extrapolated direct image sum and a bound on its error, both in volts.

    The sums at ``n``, ``2n`` and ``4n`` reflections confirm the expected order p (the ratio of
    successive differences is 2ᵖ) before their limit is extrapolated.
    """
    s1, s2, s4 = (direct_image_sum(pose, half_width, upper, lower, k * n) for k in (1, 2, 4))
    ratio = np.max(np.abs(s2 - s1)) / np.max(np.abs(s4 - s2))
    p = _expected_order(upper, lower)
    assert abs(np.log2(ratio) - p) < 0.15, (upper, lower, ratio)
    coarse = s2 + (s2 - s1) / (2**p - 1)
    reference = s4 + (s4 - s2) / (2**p - 1)
    # the extrapolation removes the n⁻ᵖ term; the change between the two extrapolations bounds
    # what remains of the finer one (its residual falls off faster than n⁻ᵖ)
    return reference, np.max(np.abs(reference - coarse))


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


@pytest.mark.parametrize("walls", [("conductor", "conductor"), ("insulator", "insulator"),
                                   ("conductor", "insulator")])
def test_tunnel_images_have_the_tunnels_symmetries(walls):
    """The tunnel is invariant under translation along x and under the reflection x → −x; a
    sensor on the centre line at θ = 0 is also mirrored by y → −y when both walls are equal.
    Each reflection maps receptor k (angle γ) onto receptor −k (angle −γ)."""
    model = Tunnel(0.15, upper=walls[0], lower=walls[1], rtol=1e-12)
    mirror = (-np.arange(SENSOR.receptors)) % SENSOR.receptors
    # x → −x maps heading θ onto π − θ: a sensor facing across the tunnel maps onto itself
    for y in (-0.06, 0.0, 0.09):
        image = model.image(SENSOR, Pose(0.0, y, np.pi / 2))
        np.testing.assert_allclose(image[mirror], image, rtol=1e-10)
        np.testing.assert_allclose(model.image(SENSOR, Pose(0.37, y, np.pi / 2)), image,
                                   rtol=1e-10)
    centred = model.image(SENSOR, Pose(0.0, 0.0, 0.0))
    if walls[0] == walls[1]:
        np.testing.assert_allclose(centred[mirror], centred, rtol=1e-10)
    else:  # the conductor above and the insulator below: no up-down symmetry
        assert np.max(np.abs(centred[mirror] - centred)) > 1e-3 * np.max(np.abs(centred))


@pytest.mark.parametrize("y", [-0.08, 0.0, 0.05, 0.1])
def test_conducting_walls_raise_the_image_and_insulating_walls_lower_it(y):
    """Each receptor (a sink) is nearest its own images: the conductor's are sources (a positive
    image), the insulator's sinks (negative), as for the single wall where they are exact
    opposites."""
    pose = Pose(0.0, y, 0.4)
    assert np.all(Tunnel(0.15, boundary="conductor").image(SENSOR, pose) > 0)
    assert np.all(Tunnel(0.15, boundary="insulator").image(SENSOR, pose) < 0)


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
        reference, bound = reference_tunnel(poses[i], 0.15, *walls)
        scale = np.max(np.abs(reference))
        assert bound < 1e-3 * rtol * scale  # the reference is good enough to judge rtol
        error = np.max(np.abs(result.image[i] - reference)) / scale
        assert error <= rtol
        # the reported estimate bounds the true error
        assert error <= result.error_estimate[i] + 1e-9
        assert result.error_estimate[i] <= rtol


@pytest.mark.parametrize(
    "walls",
    [("conductor", "conductor"), ("insulator", "insulator"), ("insulator", "conductor")],
)
def test_tunnel_potential_off_the_receptors_matches_the_direct_sum(walls):
    """The image potential anywhere inside (the symmetric fast paths do not apply there)."""
    pose = Pose(0.1, 0.03, -0.7)
    points = np.array([[0.0, 0.0], [0.2, -0.1], [-0.3, 0.12], [0.1, 0.14]])
    model = Tunnel(0.15, upper=walls[0], lower=walls[1], rtol=1e-10)
    ours = model.image_potential(SENSOR, pose, points)
    s2, s4 = (direct_image_sum(pose, 0.15, *walls, n, points) for n in (2000, 4000))
    p = _expected_order(*walls)
    reference = s4 + (s4 - s2) / (2**p - 1)
    np.testing.assert_allclose(ours, reference, rtol=0, atol=1e-8 * np.max(np.abs(reference)))


def test_wall_image_is_the_single_mirrored_charge_set(rng):
    """One wall on y = 0: every electrode has one image at (x, −y) of the wall's sign."""
    for boundary, sign in SIGNS.items():
        for _ in range(5):
            pose = Pose(rng.uniform(-1, 1), rng.uniform(0.04, 0.5), rng.uniform(-np.pi, np.pi))
            receptors = SENSOR.receptor_positions(pose)
            charges = SENSOR.electrode_positions(pose)
            distance = np.hypot(receptors[:, None, 0] - charges[None, :, 0],
                                receptors[:, None, 1] + charges[None, :, 1])
            expected = sign * (SENSOR.electrode_currents / distance).sum(-1) / (4 * np.pi * SIGMA)
            np.testing.assert_allclose(Wall(boundary).image(SENSOR, pose), expected, rtol=1e-12)


def test_tunnel_series_converges_monotonically():
    pose = Pose(0.0, -0.06, 0.5)
    model = Tunnel(0.15, boundary="insulator")
    reference, bound = reference_tunnel(pose, 0.15, "insulator", "insulator")
    scale = np.max(np.abs(reference))
    assert bound < 1e-9 * scale
    errors = [
        np.max(np.abs(model.evaluate(SENSOR, pose, terms=terms).image - reference))
        for terms in range(1, 6)
    ]
    assert all(later < earlier for earlier, later in itertools.pairwise(errors))
    assert errors[-1] < 1e-8 * scale


def test_tighter_tolerance_uses_more_terms():
    pose = Pose(0.0, 0.0, 0.0)
    loose = Tunnel(0.15, rtol=1e-3).evaluate(SENSOR, pose)
    tight = Tunnel(0.15, rtol=1e-10).evaluate(SENSOR, pose)
    assert tight.terms > loose.terms


# --- cross-checks between models -------------------------------------------------------------


@pytest.mark.parametrize("boundary", ["conductor", "insulator"])
def test_wide_tunnel_near_one_wall_approaches_the_single_wall(boundary):
    a = 20.0
    tunnel = Tunnel(a, boundary=boundary).image(SENSOR, Pose(0.0, a - 0.08, 0.3))
    # the tunnel wall at y = +a seen from y = a - 0.08 is the wall on y = 0 seen from 0.08,
    # mirrored (heading -0.3, receptor order reversed)
    wall = Wall(boundary).image(SENSOR, Pose(0.0, 0.08, -0.3))[(-np.arange(16)) % 16]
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
