"""BEM bad input: clear errors and warnings with the numbers."""

import warnings

import numpy as np
import pytest

from electrolocation import RingSensor
from electrolocation.errors import AccuracyWarning, GeometryError, ParameterError, UnknownNameError
from electrolocation.field.bem import BemModel
from electrolocation.materials import PRESETS
from electrolocation.scene import Scene, circle, enclosure, load_scene, plates_tunnel

SENSOR = RingSensor()


@pytest.fixture(scope="module")
def tunnel():
    return BemModel(plates_tunnel(length=0.8), panel_size=0.02)


@pytest.mark.parametrize(("pose", "needle"), [
    ([0.0, 0.12, 0.0], "overlaps or touches obstacle 'upper plate'"),
    ([0.0, 0.155, 0.0], "overlaps or touches"),
])
def test_sensor_overlapping_an_obstacle(tunnel, pose, needle):
    with pytest.raises(GeometryError, match=needle):
        tunnel.image(SENSOR, pose)


def test_sensor_touching_an_obstacle():
    # binary fractions: the disc of radius 1/16 at y = 1/16 touches the face y = 1/8 exactly
    model = BemModel(plates_tunnel(0.125, length=0.5), panel_size=0.02)
    with pytest.raises(GeometryError, match=r"clearance 0 m"):
        model.image(RingSensor(radius=0.0625), [0.0, 0.0625, 0.0])


def test_coarse_panels_warn_with_the_numbers(tunnel):
    with pytest.warns(AccuracyWarning) as caught:
        tunnel.image(SENSOR, [0.0, 0.1, 0.0])
    messages = " | ".join(str(w.message) for w in caught)
    assert "12.5 mm from obstacle 'upper plate', whose panels are 20 mm long" in messages
    assert "use panel_size ≤ 12 mm" in messages
    assert "closer than the 20 mm the wavenumber rule resolves" in messages
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tunnel.image(SENSOR, [0.0, 0.0, 0.0])  # 7.5 cm from both walls: no warning


def test_thin_insulators_warn():
    plate = Scene(load_scene("insulating-tunnel").obstacles[:1])  # 1 cm of PVC
    with pytest.warns(AccuracyWarning, match=r"about 9\.97 mm thick.*use panel_size ≤ 3\.3 mm"):
        BemModel(plate, panel_size=0.01, k_step=2.0)


def test_the_blind_ring_is_refused_in_2d():
    with pytest.raises(ParameterError, match=r"ring sensor is blind.*\(R/d\)\^m"):
        BemModel(plates_tunnel(), dimension="2d")


def test_empty_scene_says_the_image_is_zero():
    with pytest.warns(UserWarning, match="every electric image is zero"):
        model = BemModel(Scene())
    image = model.image(SENSOR, [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    assert image.shape == (2, 16) and np.all(image == 0)
    with pytest.warns(UserWarning, match="zero"):
        BemModel(Scene((circle((0, 1), 0.1, PRESETS["water"]),)))  # invisible obstacle


def test_ill_posed_enclosures_are_refused():
    tank = Scene((enclosure((-0.5, 0.5), (-0.3, 0.3), 0.01, PRESETS["glass"]),))
    with pytest.raises(ParameterError, match="defined only up to a constant"):
        BemModel(tank, dimension="2d", electrodes="dipole")
    with pytest.raises(ParameterError, match="defined only up to a constant"):
        BemModel(tank, depth=0.3)
    with pytest.raises(ParameterError, match="cannot drive current"):
        BemModel(tank, electrodes="monopole")


@pytest.mark.parametrize(("kwargs", "error", "needle"), [
    ({"dimension": "3d"}, UnknownNameError, "did you mean '2d'"),
    ({"electrodes": "quadrupole"}, UnknownNameError, "electrodes='quadrupole'"),
    ({"panel_size": -0.01}, ParameterError, "panel_size=-0.01"),
    ({"k_step": 3.0}, ParameterError, "k_step=3.0"),
    ({"dimension": "2d", "electrodes": "dipole", "depth": 0.3}, ParameterError, "depth=0.3"),
    ({"sensor_depth": 0.1}, ParameterError, "needs a finite depth"),
    ({"depth": 0.3, "sensor_depth": 0.5}, ParameterError, "less than the depth"),
    ({"depth": 10.0, "min_distance": 0.001}, ParameterError, "cosine modes"),
])
def test_invalid_model_parameters(kwargs, error, needle):
    with pytest.raises(error, match=needle):
        BemModel(load_scene("single-plate"), **kwargs)


def test_invalid_calls(tunnel):
    with pytest.raises(ParameterError, match="RingSensor"):
        tunnel.image("sensor", [0, 0, 0])
    with pytest.raises(GeometryError, match="inside or on an obstacle"):
        tunnel.potential([[0.0, 0.155]], [1.0], [[0.0, 0.0]])
    with pytest.raises(ParameterError, match="currents"):
        tunnel.potential([[0.0, 0.0]], [1.0, 2.0], [[0.0, 0.01]])
    with pytest.raises(ParameterError, match="wavenumber"):
        tunnel.modal_potential([[0.0, 0.0]], [1.0], [[0.0, 0.01]], -1.0)
