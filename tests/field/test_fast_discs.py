"""Isolated cylinders of the fast scene model: their polar tables against the direct BEM.

The decomposition ``Φ = Σ_d Φ_d + Φ_rest`` rests on three facts, each tested here against the
direct solver rather than the tables' own output: a panelled circle's images repeat with the
panel period around it (so a table over one period in ``α`` is complete), the polar table
reproduces the isolated cylinder's direct images, and what is left of a scene's image once the
isolated images are taken off is small and smooth next to a cylinder.
"""

import warnings

import numpy as np
import pytest

from electrolocation import RingSensor
from electrolocation.errors import AccuracyWarning
from electrolocation.field.bem import BemModel
from electrolocation.field.fast.discs import _periodic_weights, build_discs, disc_obstacles
from electrolocation.materials import PRESETS
from electrolocation.scene import Scene, circle, rectangle

SENSOR = RingSensor(current=1.0)
PANEL = 0.01
BEM = {"dimension": "2.5d", "panel_size": PANEL, "electrodes": "ring", "depth": None,
       "sensor_depth": None, "min_distance": None, "k_step": 0.5,
       "perfect_conductor_contrast": 1e6}
SCENE = Scene((
    circle((0.0, 0.0), 0.03, PRESETS["aluminium"]),
    circle((0.32, 0.05), 0.04, PRESETS["pvc"]),
    rectangle((-0.2, 0.5), (-0.25, -0.22), PRESETS["aluminium"]),
))
BOUNDS = (-0.15, -0.2, 0.5, 0.25)


def _quiet(call, *args):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        return call(*args)


@pytest.fixture(scope="module")
def discs():
    return build_discs(SCENE, SENSOR, BEM, clearance=0.5, bounds=BOUNDS)


@pytest.fixture(scope="module")
def alone():
    size = SCENE.size
    return [BemModel(Scene((SCENE.obstacles[i],)), **BEM, scene_size=size)
            for i in disc_obstacles(SCENE)]


def test_only_separate_circles_are_split_off():
    touching = Scene((circle((0.0, 0.0), 0.03, PRESETS["aluminium"]),
                      circle((0.05, 0.0), 0.03, PRESETS["aluminium"]),   # overlaps the first
                      circle((0.3, 0.0), 0.03, PRESETS["aluminium"])))
    assert disc_obstacles(touching) == [2]
    assert disc_obstacles(SCENE) == [0, 1]


def test_a_panelled_circle_repeats_with_the_panel_period(alone):
    model = alone[0]
    period = 2 * np.pi / model.panels.count
    r, alpha, heading = 0.03 + 0.075 + 0.008, 0.3, 1.1
    poses = np.array([[r * np.cos(a), r * np.sin(a), a + heading]
                      for a in (alpha, alpha + period, alpha + 5 * period)])
    images = _quiet(model.image, SENSOR, poses)
    scale = np.ptp(images[0])
    np.testing.assert_allclose(images[1:], images[[0, 0]], rtol=0, atol=1e-9 * scale)
    # and half a period away it differs: the ripple the tables carry is real at 8 mm
    half = np.array([[r * np.cos(alpha + period / 2), r * np.sin(alpha + period / 2),
                      alpha + period / 2 + heading]])
    assert np.abs(_quiet(model.image, SENSOR, half) - images[0]).max() > 1e-4 * scale


def test_polar_tables_reproduce_the_isolated_direct_images(discs, alone):
    rng = np.random.default_rng(21)
    poses = np.column_stack([rng.uniform(BOUNDS[0], BOUNDS[2], 300),
                             rng.uniform(BOUNDS[1], BOUNDS[3], 300),
                             rng.uniform(-np.pi, np.pi, 300)])
    r = np.hypot(poses[:, None, 0] - discs.centre[None, :, 0],
                 poses[:, None, 1] - discs.centre[None, :, 1])
    poses = poses[np.all(r >= discs.inner[None, :], axis=1)]
    assert len(poses) > 200
    reference = sum(_quiet(model.image, SENSOR, poses) for model in alone)
    error = np.abs(discs.image(SENSOR, poses) - reference).max(axis=1) / np.ptp(reference, axis=1)
    assert error.max() < 1e-3


def test_closer_than_the_table_is_not_a_number(discs):
    pose = np.array([[discs.centre[0, 0] + discs.offset[0] - 1e-3, 0.0, 0.0]])
    assert np.isnan(discs.image(SENSOR, pose)).all()


def test_the_rest_is_small_and_smooth_next_to_a_cylinder(discs):
    """Most of the image near a cylinder is the cylinder alone; the rest changes slowly."""
    whole = BemModel(SCENE, **BEM)
    y = np.linspace(0.0, 0.02, 5)                    # sensor 0–2 cm beyond one panel length
    r = 0.03 + 0.075 + PANEL + y
    poses = np.column_stack([r * np.cos(2.0), r * np.sin(2.0), np.full_like(r, 0.4)])
    full = _quiet(whole.image, SENSOR, poses)
    rest = full - discs.image(SENSOR, poses)
    scale = np.ptp(full, axis=1)
    assert np.all(np.ptp(rest, axis=1) < 0.01 * scale)
    # the whole image changes by tens of percent over these 2 cm; the rest by far less
    assert np.abs(np.diff(full, axis=0)).max() > 0.1 * scale.min()
    assert np.abs(np.diff(rest, axis=0)).max() < 0.003 * scale.min()


@pytest.mark.parametrize("count", [1, 4, 5, 8])
def test_periodic_weights_interpolate_trigonometric_polynomials(count):
    x = np.linspace(-0.7, 1.9, 37)
    samples = np.arange(count) / count
    weights = np.empty((len(x), count))
    for row, value in zip(weights, x, strict=True):
        _periodic_weights(value, row)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-12)
    top = (count - 1) // 2        # harmonics an odd or even count resolves exactly
    for n in range(top + 1):
        for f in (np.cos, np.sin):
            np.testing.assert_allclose(weights @ f(2 * np.pi * n * samples),
                                       f(2 * np.pi * n * x), atol=1e-10)
