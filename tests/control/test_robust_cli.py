"""``electrolocation robust`` and ``electrolocation figures robust`` end to end."""

import json

import numpy as np
import pytest

from electrolocation.cli import main
from electrolocation.cli import robust as robust_cli
from electrolocation.control.feedback import Gains
from electrolocation.jobs.robust import (
    THESIS_GAINS,
    THESIS_SPEED,
    ThesisC,
    analyse_robustness,
)

SMALL = ["--widths", "0.1:0.2:4"]


def test_json_end_to_end(capsys):
    assert main(["robust", *SMALL, "--duration", "3", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert {"fits", "margins", "mu_peak", "mu_peak_frequency"} <= set(payload)
    assert set(payload["margins"]) == {"complex_independent", "real_repeated", "linear_sweep",
                                       "simulated"}
    assert [f["element"] for f in payload["fits"]] == ["b1/y", "b2/theta", "b3/y", "b4/theta"]
    assert payload["settings"]["half_widths"] == pytest.approx(np.linspace(0.1, 0.2, 4))
    assert payload["settings"]["gains"]["k_theta"] == pytest.approx(-3.5)  # the tunnel scenario
    simulated = payload["margins"]["simulated"]
    assert len(simulated["half_widths"]) == 4 and simulated["duration"] == 3.0
    assert payload["mu_peak"] == pytest.approx(
        1.0 / payload["margins"]["complex_independent"]["margin"])


def test_thesis_c_json_reproduces_the_api(capsys):
    assert main(["robust", "--thesis-c", *SMALL, "--duration", "1", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    report = analyse_robustness(ThesisC(), [0.1, 0.2 / 1.5, 0.2 / 1.2, 0.2], 0.15, THESIS_SPEED,
                                Gains(*THESIS_GAINS), simulate=False)
    assert payload["mu_peak"] == pytest.approx(report.complex_independent.mu_peak, rel=1e-9)
    margin = payload["margins"]["complex_independent"]["margin"]
    assert margin == pytest.approx(1.0 / payload["mu_peak"], rel=1e-12)
    # not the text's 13.63 %: the margins test derives the difference from the closed form
    assert abs(margin - 0.1363) > 7e-4
    assert payload["settings"]["control_period"] == 0.01
    assert payload["margins"]["real_repeated"]["decrease"] is None


def test_table_output(capsys):
    assert main(["robust", "--thesis-c", *SMALL, "--duration", "1", "--json"]) == 0
    margin = json.loads(capsys.readouterr().out)["margins"]["complex_independent"]["margin"]
    assert main(["robust", "--thesis-c", *SMALL, "--duration", "1"]) == 0
    out = capsys.readouterr().out
    # the table states the same margin as the JSON, in per cent
    for needle in (f"(a) complex independent elements (μ): {100 * margin:.2f} %",
                   "(b) one real parameter",
                   "(c) linear loop", "(d) simulations", "Eq. 3.11 B"):
        assert needle in out


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--widths", "0.1:0.2:3"], "--widths=[0.1, 0.15, 0.2]: 3 distinct width(s)"),
        (["--widths", "0.03:0.2:5"], "--widths=0.03: half-width 0.03 m leaves no room"),
        (["--widths", "0.1:0.2:4", "--nominal-half-width", "0.3"],
         "--nominal-half-width=0.3: must lie within"),
        (["--widths", "0.1:0.2"], "--widths='0.1:0.2': expected MIN:MAX:N"),
        (["--widths", "0.2:0.1:5"], "MIN < MAX"),
        (["--widths", "0.1:0.2:4", "--duration", "0"], "--duration=0.0: must be positive"),
        (["--widths", "0.1:0.2:4", "--control-period", "-1"], "--control-period=-1.0"),
    ],
)
def test_bad_input_is_one_clear_line(capsys, argv, needle):
    assert main(["robust", *argv]) == 2
    err = capsys.readouterr().err
    assert needle in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_figures_robust(tmp_path, monkeypatch, check_png):
    monkeypatch.setattr(robust_cli, "_DEFAULT_WIDTHS", "0.1:0.2:4")
    monkeypatch.setitem(robust_cli._DEFAULTS, "designed", (None, 2.0))
    assert main(["figures", "robust", "--out", str(tmp_path)]) == 0
    # what the figures draw is tested on mu_figure, fits_figure and width_figure (tests/plots)
    for name in ("fig3_3_mu.png", "robust_fits.png", "robust_widths.png"):
        check_png(tmp_path / name)
