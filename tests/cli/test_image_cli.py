import json

import numpy as np
import pytest

from electrolocation.cli import main
from electrolocation.field import Tunnel
from electrolocation.sensor import RingSensor


def test_tunnel_image_json(capsys):
    assert main(["image", "--model", "tunnel", "--half-width", "0.15", "--pose", "0,0.03,0.1",
                 "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert set(payload) >= {"gamma", "poses", "images", "units"}
    assert len(payload["gamma"]) == 16
    assert len(payload["images"]) == 1 and len(payload["images"][0]) == 16
    expected = Tunnel(0.15).image(RingSensor(), [0.0, 0.03, 0.1])
    np.testing.assert_allclose(payload["images"][0], expected, rtol=1e-12)
    assert payload["units"]["images"] == "V"


def test_several_poses_and_table_output(capsys):
    assert main(["image", "--model", "arena", "--radius", "0.5", "--pose", "0.3,0,0",
                 "--pose", "0,0.2,1.0", "--receptors", "8"]) == 0
    out = capsys.readouterr().out
    assert "pose 2 (mV)" in out
    assert len([line for line in out.splitlines() if line.strip().startswith(("0", "7"))]) >= 2


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--model", "tunel", "--pose", "0,0,0"], "did you mean 'tunnel'"),
        (["--model", "tunnel", "--half-width", "-1", "--pose", "0,0,0"], "half_width=-1"),
        (["--model", "tunnel", "--pose", "0,0.14,0"], "a receptor lies on or beyond"),
        (["--model", "arena", "--radius", "0.2", "--pose", "0.19,0,0"], "arena boundary"),
        (["--model", "wall", "--pose", "0,0.1,0", "--receptors", "2"], "receptors=2"),
        (["--model", "wall", "--pose", "0,0.1,0", "--boundary", "conductr"], "did you mean"),
        (["--model", "wall", "--pose", "0,0.1,0", "--radius", "1"], "--radius"),
    ],
)
def test_bad_input_is_one_clear_line(capsys, argv, needle):
    assert main(["image", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("pose", ["0,0", "a,b,c", "0,nan,0"])
def test_malformed_pose_names_the_option(capsys, pose):
    with pytest.raises(SystemExit) as info:
        main(["image", "--model", "tunnel", "--pose", pose])
    assert info.value.code == 2
    assert "--pose" in capsys.readouterr().err


def test_figures_ch2_writes_pngs(tmp_path, check_png):
    # what the figures draw is tested on image_variation itself (tests/plots)
    assert main(["figures", "ch2", "--out", str(tmp_path)]) == 0
    names = ["fig2_5_wall.png", "fig2_7_tunnel.png"]
    assert sorted(p.name for p in tmp_path.glob("*.png")) == names
    for name in names:
        check_png(tmp_path / name)
