"""``electrolocation rig`` and ``RIG.toml``."""

from __future__ import annotations

import json
import sys

import pytest

from electrolocation.cli import main
from electrolocation.errors import ConfigError
from electrolocation.hardware.config import load_rig_config
from electrolocation.jobs.rig import resolve_scenario

RIG_TOML = """
scenario = "tunnel"
[control]
speed = 0.05
step = 0.0125
[workspace]
x = [0.0, 1.05]
y = [0.0, 1.05]
[frame]
origin = [0.05, 0.5]
[stage]
driver = "grbl"
port = "/dev/ttyACM7"
[relay]
driver = "serial"
"""


def test_rig_run_simulated_writes_everything(tmp_path, capsys):
    out = tmp_path / "rig"
    status = main(["rig", "run", "--simulated", "tunnel", "--out", str(out), "--trial", "0",
                   "--set", "simulation.duration=3"])
    printed = capsys.readouterr().out
    # 3 s is too short to settle: the run's own result failed, exit 1 (not 0, not a crash)
    assert "NOT all converged" in printed and status == 1
    assert "processing's share of the loop" in printed and "acquire" in printed
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["timing"]) >= {"acquire", "process", "move", "stop", "start"}
    assert summary["rig"]["devices"]["daq"]["driver"] == "simulated"
    assert len(summary["trajectories"]) == 1
    for name in ("log.jsonl", "state.json", "calibration.json", "rig.toml", "scenario.toml",
                 "trajectories.nc", "trajectories.png", "composite.png", "timing.png",
                 "reading.png", "manifest.json"):
        assert (out / name).exists(), name


def test_rig_run_fault_message_and_exit_status(tmp_path, capsys):
    out = tmp_path / "fault"
    status = main(["rig", "run", "--simulated", "tunnel", "--out", str(out), "--trial", "0",
                   "--no-figures", "--inject", "stage:alarm@2"])
    assert status == 3
    err = capsys.readouterr().err
    assert "FAULT (stage-alarm)" in err and "motors off" in err and "check:" in err
    assert json.loads((out / "state.json").read_text())["status"] == "fault"


def test_calibrate_then_run_with_it_and_check(tmp_path, capsys):
    calibration = tmp_path / "nominal.json"
    assert main(["rig", "calibrate", "--simulated", "tunnel", "--out", str(calibration),
                 "--readings", "5"]) == 0
    data = json.loads(calibration.read_text())
    assert data["readings"] == 5 and data["metadata"]["sample_rate"] == 15625.0
    # a 1 s run cannot settle: exit 1 (the run's own result), with every file written
    assert main(["rig", "run", "--simulated", "tunnel", "--out", str(tmp_path / "r"),
                 "--trial", "1", "--no-figures", "--quiet", "--calibration", str(calibration),
                 "--set", "simulation.duration=1"]) == 1
    assert (tmp_path / "r" / "manifest.json").is_file()
    # a calibration of other settings is refused, naming the mismatch
    assert main(["rig", "run", "--simulated", "tunnel", "--out", str(tmp_path / "x"),
                 "--calibration", str(calibration), "--rig-set", "daq.samples=700"]) == 2
    assert "samples" in capsys.readouterr().err
    assert main(["rig", "check", "--simulated", "tunnel"]) == 0
    assert "all devices answered" in capsys.readouterr().out


def test_missing_driver_names_what_to_install(tmp_path, capsys, monkeypatch):
    rig = tmp_path / "RIG.toml"
    rig.write_text(RIG_TOML)
    monkeypatch.setitem(sys.modules, "serial", None)
    assert main(["rig", "check", "--config", str(rig)]) == 2
    err = capsys.readouterr().err
    assert "pyserial" in err and "pip install 'electrolocation[hardware]'" in err


def test_rig_config_validation_and_resolution(tmp_path):
    rig = tmp_path / "RIG.toml"
    rig.write_text(RIG_TOML)
    config = load_rig_config(rig)
    scenario = resolve_scenario(config)
    assert scenario.vehicle.speed == 0.05
    assert scenario.simulation.control_period == pytest.approx(0.25)  # 1.25 cm at 5 cm/s
    with pytest.raises(ConfigError, match="did you mean 'speed'"):
        load_rig_config(rig, ["control.sped=0.1"])
    rig.write_text(RIG_TOML.replace("[workspace]\nx = [0.0, 1.05]\ny = [0.0, 1.05]\n", ""))
    with pytest.raises(ConfigError, match="workspace"):
        load_rig_config(rig)
    with pytest.raises(ConfigError, match="step or control_period"):
        load_rig_config(None, ["control.step=0.01", "control.control_period=0.2"])


def test_rig_needs_a_source(capsys):
    assert main(["rig", "run", "--out", "/tmp/never"]) == 2
    assert "--simulated SCENARIO or --config" in capsys.readouterr().err
