"""The nearest-image guard: exact arcs, exact interpolation, and the override rule on fields
whose answer is known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.control.guard import (
    FEATURE_FLOOR,
    EgocentricGrid,
    ImageLookup,
    NearestImageGuard,
    arc_points,
    image_features,
)
from electrolocation.errors import ParameterError
from electrolocation.navigate import Navigator
from electrolocation.vehicle import Unicycle

SPEED, LIMIT, RING = 0.5, 2.0 * np.pi, 0.075
GRID = EgocentricGrid.around(behind=0.10, ahead=0.35, side=0.25, spacing=0.025)


def _lookup(fields, images=None):
    """A lookup of the given fields, each stored with a distinct image."""
    fields = np.asarray(fields, dtype=float)
    if images is None:
        images = np.zeros((len(fields), 8))
        for row in range(len(fields)):
            images[row, row % 8] = 1e-4 * (row + 1)
    return ImageLookup(image_features(images, 3e-5), fields, GRID, 3e-5), images


def _left_wall(distance):
    """The signed distance to the half-plane ``y ≥ distance`` on the grid (a wall on the left)."""
    gy = np.broadcast_to(GRID.y[None, :], GRID.shape)
    return distance - gy


def _guard(lookup, **changes):
    settings = dict(ring_radius=RING, speed=SPEED, turn_rate_limit=LIMIT, horizon=0.15,
                    clearance=0.01, gain=0.005)
    settings.update(changes)
    return NearestImageGuard(lookup, **settings)


def test_arcs_are_the_unicycle_s_motion_and_a_circle():
    vehicle = Unicycle(speed=SPEED, turn_rate_limit=100.0)
    rates = np.array([-2 * np.pi, -1.0, 0.0, 1e-9, 0.7, 2 * np.pi])
    points = arc_points(rates, speed=SPEED, horizon=0.15, points=8)
    assert points.shape == (6, 8, 2)
    pose = np.zeros((6, 3))
    for k in range(8):  # the vehicle's own exact step, taken eight times
        pose = vehicle.step(pose, rates, 0.15 / SPEED / 8)
        np.testing.assert_allclose(points[:, k], pose[:, :2], atol=1e-12)
    # on a circle of radius U/ω about (0, U/ω): |p − c| = U/ω at every point
    radius = SPEED / rates[-1]
    np.testing.assert_allclose(np.hypot(points[-1, :, 0], points[-1, :, 1] - radius), radius,
                               rtol=1e-12)
    # straight ahead: the points are evenly spaced on the x axis up to the horizon
    np.testing.assert_allclose(points[2, :, 0], 0.15 * np.arange(1, 9) / 8, atol=1e-15)
    np.testing.assert_allclose(points[2, :, 1], 0.0, atol=1e-15)


def test_bilinear_sampling_is_exact_on_a_plane_and_clamped_outside():
    gx, gy = np.meshgrid(GRID.x, GRID.y, indexing="ij")
    fields = np.stack([0.3 + 2.0 * gx - 0.5 * gy, -1.0 + gx + gy])
    rng = np.random.default_rng(3)
    inside = np.column_stack([rng.uniform(-0.10, 0.35, 50), rng.uniform(-0.25, 0.25, 50)])
    points = np.stack([inside, inside[::-1]])
    values = GRID.sample(fields, points)
    np.testing.assert_allclose(values[0], 0.3 + 2.0 * inside[:, 0] - 0.5 * inside[:, 1],
                               atol=1e-12)
    np.testing.assert_allclose(values[1], -1.0 + inside[::-1, 0] + inside[::-1, 1],
                               atol=1e-12)
    outside = np.array([[[1.0, 0.0], [-1.0, 5.0]]])
    np.testing.assert_allclose(GRID.sample(fields[:1], outside)[0],
                               [0.3 + 2.0 * 0.35, 0.3 + 2.0 * -0.10 - 0.5 * 0.25], atol=1e-12)


def test_features_ignore_what_every_receptor_shares():
    rng = np.random.default_rng(5)
    images = rng.normal(0.0, 1e-4, (4, 16))
    base = image_features(images, 3e-5)
    np.testing.assert_allclose(image_features(images + 0.7, 3e-5), base, atol=1e-8)
    np.testing.assert_allclose(image_features(2.0 * images, 6e-5), base, atol=1e-12)
    # a receptor at the median has the floor's feature
    flat = np.zeros((1, 5))
    np.testing.assert_allclose(image_features(flat, 3e-5), np.log(FEATURE_FLOOR))
    with pytest.raises(ParameterError, match="reference_voltage"):
        image_features(images, 0.0)
    with pytest.raises(ParameterError, match="images"):
        image_features(images[0], 3e-5)


def test_nearest_returns_the_field_of_the_image_nearest_in_features():
    fields = np.stack([_left_wall(0.1), _left_wall(0.2), np.full(GRID.shape, 0.3)])
    lookup, images = _lookup(fields)
    # each stored image, with a common offset and a small perturbation, finds its own field
    rng = np.random.default_rng(11)
    noisy = images + 0.4 + rng.normal(0.0, 1e-7, images.shape)
    np.testing.assert_array_equal(lookup.nearest(noisy), fields.astype(np.float32))
    # with two neighbours, the nearer object of the two fields: the 0.1 m wall wins over the
    # 0.2 m one, and the empty field adds nothing
    both = lookup.nearest(images[:1], neighbours=2)[0]
    second = int(np.argmin(np.linalg.norm(lookup.features[1:] - lookup.features[0], axis=1))) + 1
    np.testing.assert_array_equal(both, np.minimum(fields[0], fields[second]).astype(np.float32))
    np.testing.assert_array_equal(lookup.nearest(images, neighbours=3),
                                  np.broadcast_to(fields.min(axis=0), fields.shape)
                                  .astype(np.float32))
    with pytest.raises(ParameterError, match="receptors"):
        lookup.nearest(images[:, :4])
    with pytest.raises(ParameterError, match="neighbours"):
        lookup.nearest(images, neighbours=0)


def _expected_choice(wall, wanted, guard):
    """The rule, from the circle's closed form (not the guard's arcs or grid)."""
    times = guard.horizon / SPEED * np.arange(1, guard.points + 1) / guard.points

    def clearance(rate):
        if abs(rate) < 1e-12:
            y = np.zeros_like(times)
        else:
            y = SPEED / rate * (1.0 - np.cos(rate * times))
        return np.min(wall - y) - RING

    own = clearance(wanted)
    if own >= guard.clearance:
        return wanted
    every = np.array([clearance(r) for r in guard.rates])
    if every.max() <= own + guard.gain:
        return wanted
    safe = every >= guard.clearance
    if safe.any():
        return guard.rates[safe][np.argmin(np.abs(guard.rates[safe] - wanted))]
    return guard.rates[np.argmax(every)]


@pytest.mark.parametrize("wall", [0.09, 0.12, 0.16])
def test_a_turn_into_a_wall_is_replaced_by_the_nearest_rate_that_keeps_clear(wall):
    lookup, images = _lookup([_left_wall(wall)])
    guard = _guard(lookup)
    wanted = np.array([LIMIT, 3.0, 0.0, -2.0, 1.0])
    got = guard.apply(wanted, np.repeat(images, wanted.size, axis=0))
    expected = [_expected_choice(wall, w, guard) for w in wanted]
    np.testing.assert_allclose(got, expected, atol=1e-12)
    # what it returns keeps the clearance (or is the best there is), and it did override a
    # full left turn into the nearer walls
    if wall <= 0.12:
        assert got[0] < LIMIT


def test_a_safe_command_is_passed_on_unchanged_and_a_hopeless_field_overrides_nothing():
    lookup, images = _lookup([np.full(GRID.shape, 0.3), np.full(GRID.shape, 0.05)])
    guard = _guard(lookup)
    wanted = np.array([1.234, -7.5])  # beyond the limit: passed on as it is, unclipped
    np.testing.assert_array_equal(guard.apply(wanted, images[[0, 0]]), wanted)
    # everywhere 5 cm (under the ring's 7.5 cm): no arc is better, so no override
    np.testing.assert_array_equal(guard.apply(wanted, images[[1, 1]]), wanted)
    assert guard.overrides == 0


def test_without_a_safe_arc_it_takes_the_widest():
    # an obstacle dead ahead at 0.14 m and the left open: only the hardest left turn gains
    gx = np.broadcast_to(GRID.x[:, None], GRID.shape)
    gy = np.broadcast_to(GRID.y[None, :], GRID.shape)
    field = np.minimum(np.hypot(gx - 0.14, gy + 0.02) - 0.02, 0.3)
    lookup, images = _lookup([field])
    guard = _guard(lookup)
    got = guard.apply(np.array([0.0]), images)
    every = guard.arc_clearance(lookup.fields, guard.rates[None, :])[0]
    assert every.max() < guard.clearance  # no arc keeps the clearance here
    assert got[0] == guard.rates[np.argmax(every)] and got[0] > 0


def test_the_navigator_applies_the_guard_between_controller_and_limit():
    lookup, images = _lookup([_left_wall(0.12)])
    guard = _guard(lookup)

    class Left:
        def reset(self, count):
            pass

        def command(self, estimates, *, dt, index):
            return np.full(len(index), 50.0)

    class Zero:
        receptors = 8

        def reset(self, count):
            pass

        def estimate(self, images, *, dt, index, previous_commands):
            return np.zeros((len(index), 2))

    vehicle = Unicycle(speed=SPEED, turn_rate_limit=LIMIT)
    plain = Navigator(Zero(), Left(), vehicle)
    guarded = Navigator(Zero(), Left(), vehicle, guard=guard)
    for nav in (plain, guarded):
        nav.reset(2)
    both = np.repeat(images, 2, axis=0)
    assert np.all(plain.step(both, 0.05) == LIMIT)
    expected = _expected_choice(0.12, LIMIT, guard)
    assert expected < LIMIT
    np.testing.assert_allclose(guarded.step(both, 0.05), expected)
    # a flagged reading holds its last command: the guard is not asked
    held = guarded.step(both, 0.05, valid=np.array([True, False]))
    np.testing.assert_allclose(held, expected)
    with pytest.raises(ParameterError, match="guard"):
        Navigator(Zero(), Left(), vehicle, guard=object())


@pytest.mark.parametrize(("name", "changes"), [
    ("rates", {"rates": 20}), ("rates", {"rates": 1}), ("horizon", {"horizon": 0.0}),
    ("clearance", {"clearance": -0.01}), ("ring_radius", {"ring_radius": -1.0}),
])
def test_bad_guard_settings_are_named(name, changes):
    lookup, _ = _lookup([_left_wall(0.1)])
    with pytest.raises(ParameterError, match=name):
        _guard(lookup, **changes)


def test_bad_lookups_are_named():
    with pytest.raises(ParameterError, match="fields"):
        ImageLookup(np.zeros((2, 8)), np.zeros((2, 3, 3)), GRID, 3e-5)
    with pytest.raises(ParameterError, match="features"):
        ImageLookup(np.full((1, 8), np.nan), np.zeros((1, *GRID.shape)), GRID, 3e-5)
    with pytest.raises(ParameterError, match="x"):
        EgocentricGrid(np.array([0.0, 0.1, 0.3]), GRID.y)
