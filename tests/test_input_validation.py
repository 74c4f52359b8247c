"""Bad input refused at the boundary with the package's own errors (issue: reliability).

Each case is one a new user met: a traceback, a silently wrong run, or an error naming the
wrong option.
"""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest

from electrolocation.cli import main
from electrolocation.errors import ConfigError, ElectrolocationError, ParameterError
from electrolocation.field.analytic import Arena, Tunnel, Wall
from electrolocation.navigate._start import check_initial_poses
from electrolocation.scenario import DEFAULT_DOUBLE_POLE, load_scenario
from electrolocation.scene import load_scene
from electrolocation.scene.bitmap import MAX_BITMAP_PIXELS, obstacles_from_bitmap, read_bitmap
from electrolocation.sensor import MAX_RECEPTORS, RingSensor

# --- field models: clearance of a disc of negative radius ---------------------------------------


@pytest.mark.parametrize("model", [Wall(), Tunnel(half_width=0.15), Arena(radius=0.5)],
                         ids=["wall", "tunnel", "arena"])
@pytest.mark.parametrize("radius", [-1.0, -1e-9, math.nan, math.inf])
def test_clearance_refuses_a_radius_that_is_not_a_length(model, radius):
    with pytest.raises(ParameterError) as info:
        model.clearance([0.0, 0.05, 0.0], radius)
    assert info.value.parameter == "radius"


def test_clearance_of_a_point_is_still_allowed():
    # the check must not refuse the valid edge: radius 0 is the pose's own distance
    assert float(Wall().clearance([0.0, 0.07, 0.0], 0.0)) == pytest.approx(0.07)


# --- the sensor: a bounded receptor count ---------------------------------------------------


def test_receptor_count_is_bounded():
    assert RingSensor(receptors=MAX_RECEPTORS).receptors == MAX_RECEPTORS
    with pytest.raises(ParameterError, match=r"receptors=1025: must be at most 1024"):
        RingSensor(receptors=MAX_RECEPTORS + 1)


def test_image_cli_refuses_a_huge_receptor_count_at_once(capsys):
    status = main(["image", "--model", "wall", "--pose", "0,0.1,0", "--receptors", "100000"])
    err = capsys.readouterr().err
    assert status == 2
    assert "receptors=100000: must be at most 1024" in err and "Traceback" not in err


def test_scenario_receptor_count_is_bounded(tmp_path):
    path = tmp_path / "many.toml"
    path.write_text(_scenario_text(sensor="[sensor]\nreceptors = 100000\n"))
    with pytest.raises(ConfigError, match=r"sensor\.receptors"):
        load_scenario(path)


# --- bitmaps: a stated pixel limit instead of Pillow's DecompressionBombError ---------------


def _png_header_only(width: int, height: int) -> bytes:
    """A PNG whose header claims ``width × height`` pixels (enough for Pillow to refuse)."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)  # 8-bit grey
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b""))
            + chunk(b"IEND", b""))


@pytest.mark.parametrize(("width", "height"), [(16000, 16000), (6000, 6000), (25_000_001, 1)])
def test_huge_bitmaps_are_refused_with_the_stated_limit(tmp_path, width, height):
    path = tmp_path / "huge.png"
    path.write_bytes(_png_header_only(width, height))
    with pytest.raises(ParameterError) as info:
        read_bitmap(path)
    assert info.value.parameter == "bitmap"
    assert f"{MAX_BITMAP_PIXELS:,} pixels (MAX_BITMAP_PIXELS)" in str(info.value)


def test_bitmap_at_the_limit_is_not_refused_for_its_size(tmp_path):
    # 5000 × 5000 is exactly the limit: whatever else goes wrong, it is not the size
    path = tmp_path / "limit.png"
    path.write_bytes(_png_header_only(5000, 5000))
    with pytest.raises(ParameterError) as info:
        read_bitmap(path)  # the header-only file has no pixel data
    assert "MAX_BITMAP_PIXELS" not in str(info.value)


def test_huge_grey_arrays_are_refused_before_conversion():
    from electrolocation.materials import PRESETS

    huge = np.broadcast_to(np.float64(1.0), (5001, 5000))  # no memory behind it
    with pytest.raises(ParameterError, match="MAX_BITMAP_PIXELS"):
        obstacles_from_bitmap(huge, scale=1e-3, material=next(iter(PRESETS.values())))


# --- scenarios: control period, omitted sections --------------------------------------------


def _scenario_text(*, simulation: str = "duration = 2.0\ncontrol_period = 0.05\n",
                   controller: str = "", sensor: str = "") -> str:
    return ('name = "probe"\n[environment]\nmodel = "tunnel"\nhalf_width = 0.15\n'
            f"{sensor}{controller}[simulation]\n{simulation}"
            "initial_poses = [[0.0, 0.05, 0.0]]\n")


def test_control_period_longer_than_duration_is_refused(tmp_path):
    path = tmp_path / "long-step.toml"
    path.write_text(_scenario_text(simulation="duration = 2.0\ncontrol_period = 3.0\n"))
    with pytest.raises(ConfigError) as info:
        load_scenario(path)
    assert info.value.key == "simulation.control_period"
    assert "must not be longer than simulation.duration (2 s)" in str(info.value)


def test_control_period_equal_to_duration_is_allowed(tmp_path):
    path = tmp_path / "one-step.toml"
    path.write_text(_scenario_text(simulation="duration = 2.0\ncontrol_period = 2.0\n"))
    assert load_scenario(path).simulation.control_period == 2.0


def test_scenario_without_controller_uses_the_documented_default(tmp_path):
    from electrolocation.assembly import assemble

    path = tmp_path / "no-controller.toml"
    path.write_text(_scenario_text())
    scenario = load_scenario(path)
    assert scenario.controller.double_pole == DEFAULT_DOUBLE_POLE == -1.75
    assemble(scenario)  # the gains are built, no "give exactly one of …"


def test_controller_given_other_gains_gets_no_default_double_pole(tmp_path):
    path = tmp_path / "poles.toml"
    path.write_text(_scenario_text(controller="[controller]\npoles = [-1.5, -2.0]\n"))
    controller = load_scenario(path).controller
    assert controller.double_pole is None and controller.poles == (-1.5, -2.0)


def test_guide_states_what_may_be_omitted():
    from pathlib import Path

    guide = (Path(__file__).resolve().parents[1] / "docs" / "guide.md").read_text()
    assert "every section but `environment` and `simulation` may be omitted" in guide
    assert "no [controller]: double_pole = -1.75" in guide


# --- design and figures command lines -------------------------------------------------------


def test_design_operating_point_error_names_its_option(capsys):
    status = main(["design", "--operating-point", "0,x,0"])
    err = capsys.readouterr().err
    assert status == 2
    assert "--operating-point='0,x,0'" in err and "--pose" not in err


def test_design_bem_does_not_blame_an_option_never_given(capsys):
    status = main(["design", "--model", "bem"])
    err = capsys.readouterr().err
    assert status == 2
    assert "--boundary" not in err and "analytic models" in err


def test_design_boundary_still_works(capsys):
    assert main(["design", "--model", "wall", "--boundary", "insulator", "--json"]) == 0
    assert '"boundary": "insulator"' in capsys.readouterr().out


def test_figures_quick_is_refused_where_it_means_nothing(tmp_path, capsys):
    out = tmp_path / "figures"
    status = main(["figures", "ch3", "--quick", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2
    assert "--quick" in err and "only with the mixed set" in err
    assert not out.exists()  # refused before any work


# --- initial poses --------------------------------------------------------------------------


def test_initial_poses_inside_the_tunnel_pass():
    sensor = RingSensor()
    poses = check_initial_poses(Tunnel(half_width=0.15), sensor, [[0.0, 0.05, 0.0],
                                                                 [0.0, -0.1, 0.6]])
    np.testing.assert_array_equal(poses, [[0.0, 0.05, 0.0], [0.0, -0.1, 0.6]])


@pytest.mark.parametrize(("pose", "what"), [
    ([0.0, 0.3, 0.0], "touches or overlaps"),   # beyond the wall at y = 0.15
    ([0.0, 0.13, 0.0], "touches or overlaps"),  # centre inside, ring across the wall
    ([0.0, 0.1125, 0.0], "touches or overlaps"),  # ring on the wall: 0.15 - 0.0375
    ([math.nan, 0.0, 0.0], "finite"),
])
def test_initial_poses_outside_the_tunnel_are_refused(pose, what):
    with pytest.raises(ConfigError) as info:
        check_initial_poses(Tunnel(half_width=0.15), RingSensor(), [[0.0, 0.0, 0.0], pose],
                            source="tunnel.toml")
    assert info.value.key == "simulation.initial_poses[1]"
    assert str(info.value).startswith("tunnel.toml: simulation.initial_poses[1]: ")
    assert what in str(info.value)


def test_initial_pose_inside_an_obstacle_is_refused():
    scene = load_scene("two-cylinders")  # an aluminium cylinder at (0, 0.12), r = 0.04
    sensor = RingSensor()
    assert check_initial_poses(scene, sensor, [[0.0, -0.01, 0.0]]).shape == (1, 3)
    with pytest.raises(ConfigError, match=r"initial_poses\[0\].*overlaps"):
        check_initial_poses(scene, sensor, [[0.0, 0.12, 0.0]])


def test_initial_pose_errors_are_package_errors():
    with pytest.raises(ElectrolocationError):
        check_initial_poses(Arena(radius=0.5), RingSensor(), [[0.6, 0.0, 0.0]])
    with pytest.raises(ConfigError, match="shape"):
        check_initial_poses(Arena(radius=0.5), RingSensor(), [[0.0, 0.0]])
