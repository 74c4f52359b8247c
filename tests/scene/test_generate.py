"""``electrolocation scene generate``: random fields and corridors, reproducible and passable."""

import itertools
import math
import shlex

import pytest
import shapely
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import LineString

from electrolocation.cli import main
from electrolocation.errors import ParameterError
from electrolocation.scenario import load_scenario
from electrolocation.scene import load_scene
from electrolocation.scene.generate import generate_scene, generator_defaults, passable

#: Modest, reproducible property runs: a fixed sequence of examples, no database, no deadline.
PROPERTY = settings(max_examples=20, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

CASES = list(itertools.product(("field", "corridor"), ("1m", "tank"),
                               ("conductive", "insulating", "mixed")))
FRAME = ("barricade", "wall", "tank")  # names of the bodies that are not drawn


def _write(tmp_path, generated, name="scene.toml"):
    path = tmp_path / name
    path.write_bytes(generated.toml().encode("utf-8"))
    return path


def _drawn(obstacle) -> bool:
    return not any(word in obstacle.name for word in FRAME)


def _independent_gaps(scene):
    """Water gaps between the loaded scene's bodies, from their shapely polygons.

    A pair whose polygons meet must be an object standing on its own wall (same material);
    pairs of frame parts (barricades, walls, tank) are not counted.
    """
    gaps = []
    for a, b in itertools.combinations(scene.obstacles, 2):
        if not (_drawn(a) or _drawn(b)):
            continue
        if a.geometry.intersects(b.geometry):
            wall, thing = (a, b) if not _drawn(a) else (b, a)
            assert "wall" in wall.name and thing.name.split()[0] in ("block", "wedge"), (a, b)
            assert wall.material == thing.material
            continue
        gaps.append(a.geometry.distance(b.geometry))
    return gaps


def _course_connects(scene, start_x, finish_x, half_width, clearance):
    """The start line and the finish line in one piece of the free course (own shapely code)."""
    course = shapely.box(start_x, -half_width, finish_x, half_width)
    grown = shapely.union_all([o.geometry.buffer(clearance) for o in scene.obstacles])
    free = course.difference(grown)
    start = LineString([(start_x, -half_width), (start_x, half_width)])
    finish = LineString([(finish_x, -half_width), (finish_x, half_width)])
    return any(p.intersects(start) and p.intersects(finish) for p in getattr(free, "geoms", [free]))


def _header_value(text: str, key: str) -> str:
    for line in text.splitlines():
        if line.startswith(f"#   {key} = "):
            return line.split(" = ", 1)[1]
    raise AssertionError(f"{key} not in the header")


# -- reproducibility ----------------------------------------------------------------------


@pytest.mark.parametrize("kind, scale", [("field", "1m"), ("corridor", "tank")])
def test_same_seed_same_bytes_other_seed_other_bytes(kind, scale):
    first = generate_scene(kind, seed=11, scale=scale, materials="mixed").toml().encode()
    again = generate_scene(kind, seed=11, scale=scale, materials="mixed").toml().encode()
    other = generate_scene(kind, seed=12, scale=scale, materials="mixed").toml().encode()
    assert first == again
    assert first != other


def test_cli_writes_the_file_atomically_and_the_header_command_reproduces_it(tmp_path, capsys):
    out = tmp_path / "fields" / "field.toml"
    assert main(["scene", "generate", "field", "--seed", "7", "--out", str(out),
                 "--materials", "mixed", "--density", "1.1:2.2"]) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out}" in printed and "cylinders" in printed and "narrowest" in printed
    assert sorted(p.name for p in out.parent.iterdir()) == ["field.toml"]  # no temporary left
    data = out.read_bytes()
    text = data.decode("utf-8")
    assert text.startswith("# Random obstacle field")
    assert _header_value(text, "seed") == "7" and _header_value(text, "materials") == "mixed"
    assert _header_value(text, "density") == "[1.1, 2.2]"
    scene = load_scene(out)
    assert scene.name == "random-field-1m-mixed-seed7"
    # the command in the header names every parameter and draws the same file again
    (command,) = [line for line in text.splitlines() if line.startswith("#   electrolocation ")]
    args = shlex.split(command[len("#   electrolocation "):])
    assert args[-2:] == ["--out", "FILE"]
    again = tmp_path / "again.toml"
    assert main([*args[:-1], str(again)]) == 0
    assert again.read_bytes() == data
    # the same arguments again: the same bytes; an existing file needs --overwrite
    assert main(["scene", "generate", "field", "--seed", "7", "--out", str(out),
                 "--materials", "mixed"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(["scene", "generate", "field", "--seed", "7", "--out", str(out),
                 "--materials", "mixed", "--overwrite"]) == 0
    assert out.read_bytes() == data  # the default density band is 1.1:2.2 at 1 m scale


def test_cli_errors_name_the_option(tmp_path, capsys):
    out = str(tmp_path / "x.toml")
    for args, option in [
        (["field", "--min-gap", "0.1"], "--min-gap="),
        (["field", "--radius-min", "0.2", "--radius-max", "0.1"], "--radius-max="),
        (["fild"], "KIND='fild'"),
        (["field", "--scale", "2m"], "--scale='2m'"),
        (["corridor", "--no-barricades"], "--no-barricades="),
        (["field", "--count", "80", "--attempts", "2"], "--count=80"),
    ]:
        assert main(["scene", "generate", *args, "--seed", "1", "--out", out]) == 2, args
        err = capsys.readouterr().err
        assert option in err, (args, err)
    assert not (tmp_path / "x.toml").exists()


# -- every scene loads, keeps the gap rule and is passable ---------------------------------


@pytest.mark.parametrize("kind, scale, materials", CASES)
def test_generated_scenes_load_keep_the_gap_rule_and_are_passable(tmp_path, kind, scale,
                                                                    materials):
    for seed in (0, 1):
        generated = generate_scene(kind, seed=seed, scale=scale, materials=materials)
        p = generated.parameters
        scene = load_scene(_write(tmp_path, generated))
        assert len(scene.obstacles) == len(generated.obstacles)
        drawn = [o for o in scene.obstacles if _drawn(o)]
        assert len(drawn) == generated.count > 0
        gaps = _independent_gaps(scene)
        # polygons of circles lie inside the circles: their distances are never smaller
        assert min(gaps) >= p["min_gap"] - 1e-9
        assert min(gaps) == pytest.approx(generated.narrowest_gap, abs=1e-4)
        assert generated.narrowest_gap <= p["max_narrowest_gap"]
        assert p["min_gap"] >= 2 * (p["sensor_radius"] + p["margin"]) - 1e-12
        clearance = p["sensor_radius"] + p["margin"]
        assert _course_connects(scene, generated.start_x, generated.finish_x,
                                generated.half_width, clearance)
        # clear of the start region, inside the band
        for o in drawn:
            xmin, ymin, xmax, ymax = o.geometry.bounds
            assert generated.band_start - 1e-9 <= xmin and xmax <= generated.finish_x + 1e-9
            assert -generated.half_width - 0.1 <= ymin and ymax <= generated.half_width + 0.1
        start = shapely.box(generated.start_x - p["sensor_radius"] - 0.05, -generated.half_width,
                            generated.band_start, generated.half_width)
        assert not any(o.geometry.intersects(start) for o in drawn)


def test_materials_follow_the_built_in_roles(tmp_path):
    generated = generate_scene("field", seed=3, materials="mixed")
    scene = load_scene(_write(tmp_path, generated))
    for o in scene.obstacles:
        y = o.geometry.centroid.y
        expected = "aluminium" if y < 0 else "wood"
        assert o.material.name == expected, o.name
    # the files' roles are those of the built-in scenarios, so a scenario can reassign them
    for kind, scale, scenario in [("field", "1m", "field-mixed"),
                                  ("field", "tank", "tank-field-mixed"),
                                  ("corridor", "1m", "corridor-mixed"),
                                  ("corridor", "tank", "tank-corridor-mixed")]:
        generated = generate_scene(kind, seed=1, scale=scale, materials="conductive")
        roles = load_scenario(scenario).environment.roles
        scene = load_scene(_write(tmp_path, generated, f"{kind}-{scale}.toml"), roles=roles)
        assert {o.material.name for o in scene.obstacles} - {"glass"} == set(roles.values())


def test_passable_finds_a_blocked_course():
    wall = shapely.box(1.0, -1.0, 1.1, 1.0)  # across the whole course
    assert not passable([wall], start_x=0.0, finish_x=2.0, half_width=1.0, clearance=0.05)
    gate = [shapely.box(1.0, -1.0, 1.1, -0.15), shapely.box(1.0, 0.15, 1.1, 1.0)]
    assert passable(gate, start_x=0.0, finish_x=2.0, half_width=1.0, clearance=0.14)
    assert not passable(gate, start_x=0.0, finish_x=2.0, half_width=1.0, clearance=0.15)
    assert passable([], start_x=0.0, finish_x=2.0, half_width=1.0, clearance=0.5)


# -- density ------------------------------------------------------------------------------


@PROPERTY
@given(seed=st.integers(0, 2**32 - 1), where=st.floats(0.0, 1.0), width=st.floats(0.0, 1.0),
       scale=st.sampled_from(["1m", "tank"]))
def test_density_within_the_requested_band(seed, where, width, scale):
    # bands inside the default range (about half the built-in field's density up to it), wide
    # enough to hold a whole count: 1/area is 0.15 per m² at 1 m scale, 1.25 in the tank
    low, high, least = (1.1, 2.2, 0.15) if scale == "1m" else (4.4, 8.8, 1.3)
    start = low + where * (high - low - least)
    band = (round(start, 4), round(start + least + width * (high - start - least), 4))
    generated = generate_scene("field", seed=seed, scale=scale, density=band)
    assert band[0] - 1e-9 <= generated.density <= band[1] + 1e-9
    assert generated.narrowest_gap <= generated.parameters["max_narrowest_gap"]
    assert generated.parameters["density"] == band


def test_a_band_without_a_whole_count_is_refused():
    with pytest.raises(ParameterError, match="no whole number of obstacles") as caught:
        generate_scene("field", seed=0, density=(2.0, 2.03))  # 13.7-13.9 cylinders in 6.84 m²
    assert caught.value.parameter == "density"


@pytest.mark.parametrize("density", [1.1, 1.6, 2.2, 2.5])
def test_densities_from_half_the_built_in_field_to_beyond_it(density):
    for seed in range(3):
        generated = generate_scene("field", seed=seed, density=density)
        assert abs(generated.density - density) <= 0.5 / generated.area
        assert generated.narrowest_gap <= 0.4
    built_in = generator_defaults("field", "1m")
    assert 15 / (built_in["length"] * 2 * built_in["half_width"]) == pytest.approx(2.19, abs=0.01)


def test_count_and_no_barricades():
    generated = generate_scene("field", seed=4, count=9, barricades=False)
    assert generated.count == 9
    assert not [o for o in generated.obstacles if o.fixed]
    assert generated.parameters["density"] is None and generated.parameters["count"] == 9


# -- parameters ---------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs, parameter", [
    ({"kind": "maze"}, "kind"),
    ({"scale": "2m"}, "scale"),
    ({"materials": "metal"}, "materials"),
    ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"),
    ({"radius_min": -0.1}, "radius_min"),
    ({"radius_min": 0.12, "radius_max": 0.08}, "radius_max"),
    ({"radius_step": 0.0}, "radius_step"),
    ({"radius_step": -0.01}, "radius_step"),
    ({"min_gap": 0.2}, "min_gap"),
    ({"min_gap": 0.3, "max_narrowest_gap": 0.25}, "max_narrowest_gap"),
    ({"density": -1.0}, "density"),
    ({"density": (2.0, 1.0)}, "density"),
    ({"density": 1.5, "count": 4}, "count"),
    ({"count": -1}, "count"),
    ({"length": 0.0}, "length"),
    ({"length": 0.2}, "length"),
    ({"scale": "tank", "length": 1.5}, "length"),
    ({"half_width": 0.3}, "half_width"),
    ({"scale": "tank", "half_width": 0.55}, "half_width"),
    ({"sensor_radius": 0.0}, "sensor_radius"),
    ({"margin": -0.01}, "margin"),
    ({"attempts": 0}, "attempts"),
    ({"kind": "corridor", "barricades": False}, "barricades"),
    ({"count": 80, "attempts": 2}, "count"),
    ({"density": 9.0, "attempts": 2}, "density"),
])
def test_parameter_errors_name_the_parameter(kwargs, parameter):
    arguments = {"seed": 1, **kwargs}
    kind = arguments.pop("kind", "field")
    with pytest.raises(ParameterError) as caught:
        generate_scene(kind, **arguments)
    assert caught.value.parameter == parameter
    assert str(caught.value).startswith(f"{parameter}=")


def test_defaults_follow_the_built_in_scenes():
    one = generator_defaults("field", "1m")
    assert (one["radius_min"], one["radius_max"]) == (0.06, 0.14)
    assert one["half_width"] == 0.95 and one["finish_x"] == pytest.approx(4.0)
    assert one["min_gap"] == pytest.approx(2 * (0.075 + 0.05))
    tank = generator_defaults("field", "tank")
    assert tank["radius_min"] == tank["radius_max"] == 0.075  # the tank's 15 cm cylinders
    assert tank["half_width"] == 0.47 and tank["finish_x"] == pytest.approx(0.45)
    assert math.isclose(tank["min_gap"], 2 * (0.0375 + 0.0125))


def test_radius_step_draws_radii_from_its_grid_and_the_command_keeps_it(tmp_path):
    drawn = generate_scene("field", seed=5, radius_min=0.06, radius_max=0.14, radius_step=0.02)
    radii = [o.value("radius") for o in drawn.drawn]
    steps = [(r - 0.06) / 0.02 for r in radii]
    assert all(abs(k - round(k)) < 1e-9 and 0 <= round(k) <= 4 for k in steps)
    assert len(set(radii)) > 1  # still random among the grid's five radii
    out = tmp_path / "again.toml"
    assert main([*drawn.command(), "--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == drawn.toml()
    # without a step, the file is what it was before the option existed: no header line for it
    assert "radius_step" not in generate_scene("field", seed=5).toml()
