"""``electrolocation scene`` and the scene figure."""

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrow, PathPatch

from electrolocation.cli import main
from electrolocation.plots._style import CONDUCTOR_COLOUR, INSULATOR_COLOUR
from electrolocation.plots.scene import scene_figure
from electrolocation.scene import load_scene


def test_scene_show_writes_a_png(tmp_path, capsys, check_png):
    out = tmp_path / "corridor.png"
    assert main(["scene", "show", "cluttered-corridor-mixed", "--out", str(out),
                 "--pose", "0,0.02,0.1"]) == 0
    text = capsys.readouterr().out
    assert "L1" in text and "wood" in text
    check_png(out)  # what it draws: test_scene_figure_draws_every_obstacle_and_the_sensor
    assert main(["scene", "list"]) == 0
    assert "plates-tunnel" in capsys.readouterr().out


def test_scene_show_errors(capsys):
    assert main(["scene", "show", "no-such-scene"]) == 2
    assert "scene='no-such-scene': unknown name" in capsys.readouterr().err
    assert main(["scene", "show", "plates-tunel"]) == 2
    assert "did you mean 'plates-tunnel'" in capsys.readouterr().err


def test_materials_are_coloured_by_class():
    figure = scene_figure(load_scene("cluttered-corridor-mixed"), poses=np.array([[0, 0, 0]]))
    assert isinstance(figure, Figure)
    faces = {tuple(np.round(p.get_facecolor()[:3], 3)) for p in figure.axes[0].patches
             if p.get_label() and not p.get_label().startswith("_")}
    expected = {tuple(np.round(matplotlib.colors.to_rgb(c), 3))
                for c in (CONDUCTOR_COLOUR, INSULATOR_COLOUR)}
    assert faces == expected


def test_scene_figure_draws_every_obstacle_and_the_sensor():
    scene = load_scene("cluttered-corridor-mixed")
    pose = (0.1, 0.02, 0.6)
    (ax,) = scene_figure(scene, poses=np.array([pose]), sensor_radius=0.04).axes
    shapes = [p for p in ax.patches if isinstance(p, PathPatch)]
    assert len(shapes) == len(scene.obstacles) > 1
    for patch, obstacle in zip(shapes, scene.obstacles, strict=True):
        vertices = patch.get_path().vertices
        lower, upper = vertices.min(axis=0), vertices.max(axis=0)
        np.testing.assert_allclose([*lower, *upper], obstacle.geometry.bounds, atol=1e-12)
    (disc,) = [p for p in ax.patches if isinstance(p, Circle)]
    assert tuple(disc.center) == pose[:2] and disc.radius == 0.04
    (arrow,) = [p for p in ax.patches if isinstance(p, FancyArrow)]
    tip = arrow.get_path().vertices  # the arrow points along the heading from the centre
    along = (tip - pose[:2]) @ np.array([np.cos(pose[2]), np.sin(pose[2])])
    assert along.min() == pytest.approx(0.0, abs=0.01) and along.max() > 0.04
    xmin, ymin, xmax, ymax = scene.bounds
    assert ax.get_xlim()[0] < xmin and ax.get_xlim()[1] > xmax
    assert ax.get_ylim()[0] < ymin and ax.get_ylim()[1] > ymax
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert ax.get_title().startswith(f"{scene.name} — {len(scene.obstacles)} obstacle(s)")
    materials = {o.material.name for o in scene.obstacles}
    legend = [t.get_text().split(" (")[0] for t in ax.get_legend().get_texts()]
    assert sorted(legend) == sorted(materials)  # one entry per material
