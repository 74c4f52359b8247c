"""``rig run`` warns that it ignores a scenario's ``[sensor.noise]`` (the DAQ has its own)."""

import json
import warnings

import pytest

from electrolocation.cli import main
from electrolocation.jobs.rig.rigsetup import warn_ignored_sensor_noise
from electrolocation.scenario import load_scenario


def test_no_warning_without_sensor_noise():
    scenario = load_scenario("tunnel")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert warn_ignored_sensor_noise(scenario) is None
    # samples and seed shape the noise but add none
    quiet = load_scenario("tunnel", ["sensor.noise.samples=100", "sensor.noise.seed=3"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert warn_ignored_sensor_noise(quiet) is None


@pytest.mark.parametrize("overrides, named, option", [
    (["sensor.noise.noise=0.001"], "noise=0.001", "--rig-set simulation.noise=0.001"),
    (["sensor.noise.gain_tolerance=0.02"], "gain_tolerance=0.02",
     "--rig-set simulation.gain_tolerance=0.02"),
    (["sensor.noise.quantum=1e-5"], "quantum=1e-05", "--rig-set simulation.noise=..."),
])
def test_warning_names_the_terms_and_the_rig_option(overrides, named, option):
    scenario = load_scenario("tunnel", overrides)
    with pytest.warns(UserWarning, match=r"\[sensor\.noise\]") as caught:
        message = warn_ignored_sensor_noise(scenario)
    assert str(caught[0].message) == message
    assert named in message and option in message and "ignored" in message


def test_rig_run_warns_about_sensor_noise(tmp_path, capsys):
    out = tmp_path / "rig"
    with pytest.warns(UserWarning, match=r"\[sensor\.noise\].*--rig-set simulation\.noise="):
        status = main(["rig", "run", "--simulated", "tunnel", "--out", str(out), "--trial", "0",
                       "--no-figures", "--set", "simulation.duration=0.5",
                       "--set", "sensor.noise.noise=0.001"])
    assert status in (0, 1), capsys.readouterr().err  # ran (too short to converge: 1)
    assert json.loads((out / "state.json").read_text())["status"] == "completed"
