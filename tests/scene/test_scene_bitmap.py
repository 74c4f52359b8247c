"""Bitmap import: dark pixels are obstacle; scale, origin, holes, and errors."""

import numpy as np
import pytest
from PIL import Image

from electrolocation.errors import ConfigError, GeometryError, ParameterError
from electrolocation.materials import PRESETS
from electrolocation.scene import load_scene, obstacles_from_bitmap, read_bitmap

AL = PRESETS["aluminium"]


def _disc_image(size=200, radius=40.0, centre=(120.0, 80.0)):
    rows, cols = np.mgrid[0:size, 0:size]
    return np.where(np.hypot(cols + 0.5 - centre[0], rows + 0.5 - centre[1]) < radius, 0.0, 1.0)


def test_a_drawn_disc_has_the_right_area_and_position():
    """Tolerance: a traced pixel boundary is within half a pixel of the true circle, so the
    area is within ≈ perimeter·½ px (2 %) and the centroid within a fraction of a pixel."""
    scale = 0.002
    obstacles = obstacles_from_bitmap(_disc_image(), scale=scale, material=AL, origin=(1.0, -1.0))
    assert len(obstacles) == 1
    shape = obstacles[0].geometry
    radius = 40 * scale
    assert abs(shape.area - np.pi * radius**2) < 0.02 * np.pi * radius**2
    # column 120 → x = 1 + 120·s; row 80 from the top of 200 rows → y = −1 + (200 − 80)·s
    np.testing.assert_allclose(shape.centroid.coords[0], (1.24, -0.76), atol=0.25 * scale)


def test_holes_thresholds_and_small_specks():
    image = np.ones((100, 100))
    image[20:80, 20:80] = 0.0   # a dark square …
    image[40:60, 40:60] = 1.0   # … around water
    image[5, 5] = 0.0           # a one-pixel speck, dropped by min_area
    image[90:95, 90:95] = 0.6   # light grey: obstacle only for threshold > 0.6
    (square,) = obstacles_from_bitmap(image, scale=0.01, material=AL)
    assert square.is_enclosure
    np.testing.assert_allclose(square.geometry.area, 0.36 - 0.04, rtol=0.02)
    assert len(obstacles_from_bitmap(image, scale=0.01, material=AL, threshold=0.7)) == 2


def test_png_round_trip_and_shipped_drawing(tmp_path):
    path = tmp_path / "drawing.png"
    Image.fromarray((255 * _disc_image()).astype(np.uint8)).save(path)
    np.testing.assert_array_equal(read_bitmap(path), _disc_image())
    assert len(obstacles_from_bitmap(path, scale=0.001, material=AL)) == 1
    drawn = load_scene("drawn-corridor")
    assert len(drawn.obstacles) == 3 and drawn.bounds[0] == pytest.approx(-1.2, abs=0.01)


def test_bitmap_errors(tmp_path):
    with pytest.raises(GeometryError, match="no dark region"):
        obstacles_from_bitmap(np.ones((10, 10)), scale=0.01, material=AL)
    with pytest.raises(ParameterError, match="scale=-1"):
        obstacles_from_bitmap(_disc_image(), scale=-1, material=AL)
    with pytest.raises(ParameterError, match="threshold"):
        obstacles_from_bitmap(_disc_image(), scale=0.01, material=AL, threshold=1.5)
    (tmp_path / "not.png").write_text("text")
    with pytest.raises(ParameterError, match="cannot be read"):
        read_bitmap(tmp_path / "not.png")
    scene = tmp_path / "s.toml"
    scene.write_text('[[bitmap]]\nfile = "missing.png"\nscale = 0.01\nmaterial = "wood"\n')
    with pytest.raises(ConfigError, match=r"bitmap\[0\].*no such file"):
        load_scene(scene)
