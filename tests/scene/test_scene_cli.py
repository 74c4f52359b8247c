"""``electrolocation scene`` and the scene figure."""

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from electrolocation.cli import main
from electrolocation.plots._style import CONDUCTOR_COLOUR, INSULATOR_COLOUR
from electrolocation.plots.scene import scene_figure
from electrolocation.scene import load_scene


def test_scene_show_writes_a_png(tmp_path, capsys):
    out = tmp_path / "corridor.png"
    assert main(["scene", "show", "cluttered-corridor-mixed", "--out", str(out),
                 "--pose", "0,0.02,0.1"]) == 0
    text = capsys.readouterr().out
    assert "L1" in text and "wood" in text and out.stat().st_size > 10_000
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
