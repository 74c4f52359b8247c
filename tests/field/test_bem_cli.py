"""``electrolocation image --model bem``: the shipped plates tunnel agrees with the analytic one."""

import json

import numpy as np
import pytest

from electrolocation.cli import main


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_plates_tunnel_agrees_with_the_analytic_tunnel(capsys):
    """The issue's acceptance check: 1 % of the analytic image's peak-to-peak variation."""
    bem = _json(capsys, ["image", "--model", "bem", "--scene", "plates-tunnel", "--pose",
                         "0,0.03,0.1", "--json"])
    tunnel = _json(capsys, ["image", "--model", "tunnel", "--half-width", "0.15", "--pose",
                            "0,0.03,0.1", "--json"])
    assert set(tunnel) <= set(bem)  # same format, one extra key
    assert bem["parameters"]["scene"] == "plates-tunnel" and bem["units"]["images"] == "V"
    a, b = np.array(bem["images"]), np.array(tunnel["images"])
    assert a.shape == b.shape == (1, 16)
    assert np.max(np.abs(a - b)) < 0.01 * np.ptp(b)
    assert np.max(np.abs(bem["images_quadrature"])) < 1e-3 * np.ptp(b)


def test_scene_file_and_text_output(tmp_path, capsys):
    path = tmp_path / "cylinder.toml"
    path.write_text('[[obstacle]]\nshape = "circle"\ncenter = [0, 0.12]\nradius = 0.04\n'
                    'material = "steel"\n')
    assert main(["image", "--model", "bem", "--scene", str(path), "--dimension", "2d",
                 "--electrodes", "dipole", "--pose", "0,0,0", "--pose", "0,-0.02,0.3"]) == 0
    out = capsys.readouterr().out
    assert "bem image of scene" in out and "pose 2 (mV)" in out


@pytest.mark.parametrize(("argv", "needle"), [
    (["--model", "bem", "--pose", "0,0,0"], "needs --scene"),
    (["--model", "bem", "--scene", "plates-tunel", "--pose", "0,0,0"], "did you mean"),
    (["--model", "bem", "--scene", "plates-tunnel", "--dimension", "2d", "--pose", "0,0,0"],
     "blind"),
    (["--model", "bem", "--scene", "plates-tunnel", "--half-width", "0.1", "--pose", "0,0,0"],
     "--half-width"),
    (["--model", "tunnel", "--scene", "plates-tunnel", "--pose", "0,0,0"], "only for --model bem"),
    (["--model", "bem", "--scene", "single-plate", "--pose", "0,0.02,0"], "overlaps"),
])
def test_errors(capsys, argv, needle):
    assert main(["image", *argv]) == 2
    assert needle in capsys.readouterr().err
