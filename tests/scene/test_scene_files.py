"""TOML scene files: the format, shipped scenes, and errors naming file, key and value."""

import numpy as np
import pytest

from electrolocation.errors import ConfigError, UnknownNameError
from electrolocation.scene import cluttered_corridor, load_scene, parse_scene, shipped_scenes

FULL = """
name = "all shapes"
frequency = 50.0
material_set = "presets"
water = {conductivity = 0.02, relative_permittivity = 80}

[materials.brass]
conductivity = 1.5e7

[[obstacle]]
shape = "rectangle"
x = [0.2, 0.4]
y = [0.1, 0.2]
angle = 0.3
material = "brass"

[[obstacle]]
shape = "wall"
start = [-1, -0.5]
end = [1, -0.5]
thickness = 0.01
material = "wood"

[[obstacle]]
shape = "circle"
center = [-0.3, 0.2]
radius = 0.05
material = "aluminium"
perfect_conductor = true

[[obstacle]]
shape = "ellipse"
center = [0.0, 0.3]
semi_axes = [0.06, 0.03]
angle = 0.5
material = "pvc"

[[obstacle]]
shape = "polygon"
points = [[0.5, -0.2], [0.7, -0.2], [0.6, 0.0]]
material = {conductivity = 0.5}

[[obstacle]]
shape = "enclosure"
x = [-2, 2]
y = [-1, 1]
thickness = 0.02
material = "glass"
"""


def _write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_every_shape_and_material_form_parses(tmp_path):
    scene = load_scene(_write(tmp_path, FULL))
    assert scene.name == "all shapes" and scene.frequency == 50.0
    assert scene.water.conductivity == 0.02
    assert [o.material.name for o in scene.obstacles] == [
        "brass", "wood", "aluminium", "pvc", "obstacle[4] material", "glass"]
    assert scene.obstacles[2].perfect_conductor is True
    assert scene.obstacles[5].is_enclosure
    np.testing.assert_allclose(scene.obstacles[0].geometry.area, 0.02, rtol=1e-12)


def test_shipped_plates_tunnel_is_the_issue_geometry():
    scene = load_scene("plates-tunnel")
    bounds = sorted(o.geometry.bounds for o in scene.obstacles)
    assert bounds == [(-1.5, -0.16, 1.5, -0.15), (-1.5, 0.15, 1.5, 0.16)]
    assert {o.material.name for o in scene.obstacles} == {"aluminium"}
    assert scene.water.name == "water"


def test_every_shipped_scene_loads_and_the_corridor_matches_its_builder():
    names = shipped_scenes()
    assert {"plates-tunnel", "cluttered-corridor", "drawn-corridor", "glass-tank"} <= set(names)
    for name in names:
        assert load_scene(name).obstacles
    for shipped, built in zip(load_scene("cluttered-corridor-mixed").obstacles,
                              cluttered_corridor("mixed").obstacles, strict=True):
        assert shipped.geometry.symmetric_difference(built.geometry).area < 1e-10
        assert shipped.material == built.material


@pytest.mark.parametrize(
    ("edit", "key", "needle"),
    [
        (("radius = 0.05", "raduis = 0.05"), "obstacle[2].raduis", "did you mean 'radius'"),
        (('shape = "circle"', 'shape = "circel"'), "obstacle[2].shape", "did you mean 'circle'"),
        (('material = "aluminium"', 'material = "aluminum"'), "obstacle[2].material",
         "did you mean 'aluminium'"),
        (("radius = 0.05", "radius = -0.05"), "obstacle[2]", "radius=-0.05"),
        (("radius = 0.05", 'radius = "big"'), "obstacle[2].radius", "must be a number"),
        (("conductivity = 1.5e7", "conductivity = -3"), "materials.brass", "conductivity=-3"),
        (("relative_permittivity = 80", "relative_permittivity = -80"), "water",
         "relative_permittivity=-80"),
        (("frequency = 50.0", "frequncy = 50.0"), "frequncy", "did you mean 'frequency'"),
        (("perfect_conductor = true", "perfect_conductor = 1"), "obstacle[2].perfect_conductor",
         "true or false"),
        (('points = [[0.5, -0.2], [0.7, -0.2], [0.6, 0.0]]',
          'points = [[0, 0], [2, 2], [2, 0], [0, 1]]'), "obstacle[4]", "Self-intersection"),
        (('points = [[0.5, -0.2], [0.7, -0.2], [0.6, 0.0]]', 'points = [[0, 0], [1, 0], [2, 0]]'),
         "obstacle[4]", "zero area"),
        (('center = [-0.3, 0.2]', 'center = [0.3, 0.15]'), "obstacle", "overlap"),
        (("thickness = 0.01\n", ""), "obstacle[1].thickness", "missing"),
    ],
)
def test_errors_name_file_key_and_value(tmp_path, edit, key, needle):
    assert edit[0] in FULL
    path = _write(tmp_path, FULL.replace(edit[0], edit[1], 1))
    with pytest.raises(ConfigError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(str(path)) and key in message and needle in message, message


def test_invalid_toml_and_unknown_names(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scene(_write(tmp_path, "name = [unclosed"))
    with pytest.raises(UnknownNameError, match="did you mean 'plates-tunnel'"):
        load_scene("plates-tunel")
    with pytest.raises(UnknownNameError, match=r"existing \.toml file"):
        load_scene(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="must be an array of tables"):
        parse_scene({"obstacle": 3})
