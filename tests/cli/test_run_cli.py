import json

import numpy as np
import xarray as xr

from electrolocation.cli import main


def test_run_writes_the_results_folder(tmp_path, capsys, check_png):
    out = tmp_path / "run"
    status = main(["run", "tunnel", "--out", str(out), "--set", "simulation.duration=3"])
    summary = json.loads((out / "summary.json").read_text())
    # 3 s is too short for every start to settle: the run's own result failed (exit 1)
    assert summary["all_converged"] is False and status == 1
    assert summary["scenario"] == "tunnel"
    rows = summary["trajectories"]
    assert len(rows) >= 4
    for key in ("initial_pose", "collided", "min_clearance", "final_lateral_error",
                "final_heading_error", "settling_time", "steady_state_offset"):
        assert key in rows[0]
    assert "duration = 3.0" in (out / "scenario.toml").read_text()
    data = xr.open_dataset(out / "trajectories.nc")
    assert data.sizes["time"] == 61 and data["image"].attrs["units"] == "V"
    np.testing.assert_allclose(data["y"].values[0], [row["initial_pose"][1] for row in rows])
    data.close()
    # what the figures draw is tested in tests/plots; here, that the run wrote all of them
    for name in ("trajectories.png", "states.png", "command.png", "composite.png"):
        check_png(out / name)
    assert "settled" in capsys.readouterr().out


def test_run_reports_a_bad_override(tmp_path, capsys):
    assert main(["run", "tunnel", "--out", str(tmp_path), "--set", "vehicle.sped=1"]) == 2
    assert "did you mean 'speed'" in capsys.readouterr().err


def test_design_json(capsys):
    assert main(["design", "--model", "tunnel", "--half-width", "0.15", "--harmonics", "4",
                 "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["harmonics"] == ["a0", "a1", "b1", "a2", "b2", "a3", "b3", "a4", "b4"]
    assert np.shape(payload["C"]) == (9, 2) and np.shape(payload["C_pinv"]) == (2, 9)
    assert len(payload["extraction"]["y"]) == 16 and len(payload["extraction"]["theta"]) == 16
    assert payload["operating_point"] == [0.0, 0.0]


def test_figures_ch3(tmp_path, capsys, check_png):
    assert main(["figures", "ch3", "--out", str(tmp_path)]) == 0
    names = ("fig3_1_extraction.png", "fig3_7_extraction_abs.png", "fig3_4_tunnel.png",
             "fig3_5_arena.png")
    assert sorted(p.name for p in tmp_path.glob("*.png")) == sorted(names)
    assert capsys.readouterr().out.count("wrote ") == len(names)
    for name in names:
        check_png(tmp_path / name)



def test_unstable_gains_warn_and_strict_refuses(tmp_path, capsys):
    import pytest

    from electrolocation.errors import StabilityWarning
    from electrolocation.scenario import dump_scenario, load_scenario

    text = dump_scenario(load_scenario("tunnel")).replace(
        "double_pole = -1.75", "k_y = 20.0\nk_theta = -1.0")
    path = tmp_path / "unstable.toml"
    path.write_text(text)
    argv = ["run", str(path), "--out", str(tmp_path / "out"), "--no-figures", "--quiet",
            "--set", "simulation.duration=0.5"]
    with pytest.warns(StabilityWarning, match="unstable"):
        main(argv)
    assert main([*argv, "--strict"]) == 2
    assert "unstable" in capsys.readouterr().err
