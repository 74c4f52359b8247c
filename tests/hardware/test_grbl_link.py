"""GrblStage against GRBL 1.1 peers on pseudo-terminals: axes from the first status report, and
links that garble a share of the status replies (as serial lines beside stepper drivers do)."""

from __future__ import annotations

import logging
import math
import os

import numpy as np
import pytest

from electrolocation.errors import LinkLostError, ParameterError, ProtocolError
from electrolocation.hardware.stage import GrblStage

FAST = {"startup_delay": 0.0, "poll_interval": 0.001}

# noise bytes a disturbed line delivers in place of a character (none is a digit, so a
# substituted byte is detectable; a digit turned into another digit is not, see the stage)
NOISE = [b"u", b"#", b"%", b"\xff", b"\x87", b"\xc3", b"\x00", b"?", b"|", b","]


class Garbler:
    """Garbles a share ``rate`` of a GRBL peer's status reports on their way to the host.

    Each report draws from a seeded generator whether (and how) it is garbled: a byte replaced
    by noise, the line cut short, or its line end lost (the host sees a line that never
    ends). ``garbled`` records the kind of each garbled report, ``reports`` counts all of them.
    It wraps the peer's ``send``, so the peer keeps speaking the protocol around it.
    """

    def __init__(self, peer, *, rate: float, seed: int,
                 kinds=("substitute", "truncate", "no-end")) -> None:
        self.peer = peer
        self.rate = rate
        self.kinds = kinds
        self.rng = np.random.default_rng(seed)
        self.garbled: list[str] = []
        self.reports = 0
        self._send = peer.send
        peer.send = self.send

    def _write(self, data: bytes) -> None:
        peer = self.peer
        with peer._lock:
            if not peer._closed:
                try:
                    os.write(peer.master, data)
                except OSError:
                    pass

    def send(self, text: str) -> None:
        if not text.startswith("<"):
            self._send(text)
            return
        self.reports += 1
        data = text.encode()
        if self.rng.random() >= self.rate:
            self._write(data + b"\r\n")
            return
        kind = str(self.rng.choice(list(self.kinds)))
        self.garbled.append(kind)
        if kind == "substitute":  # never the leading '<': that is still a report, garbled
            at = int(self.rng.integers(1, len(data)))
            noise = NOISE[int(self.rng.integers(len(NOISE)))]
            unused = range(data.index(b"|FS:"), data.index(b"WCO:") + 3)
            if data[at:at + 1] == noise or at in unused:
                # the same byte, or the FS field and WCO key, which the host does not need:
                # garble the state word instead, so that every garbled report tells
                noise, at = b"\xff", 1
            data = data[:at] + noise + data[at + 1:]
            self._write(data + b"\r\n")
        elif kind == "truncate":
            self._write(data[: int(self.rng.integers(1, len(data)))] + b"\r\n")
        else:
            self._write(data)


@pytest.fixture
def peers(grbl_peer):
    """``peers(axes=…, garble={rate, seed, kinds})`` → (peer, garbler or None)."""

    def make(garble=None, **kwargs):
        peer = grbl_peer(**kwargs)
        return peer, (Garbler(peer, **garble) if garble is not None else None)

    return make


# --- axes from the first status report --------------------------------------------------------


def test_defaults_drive_a_stock_three_axis_grbl(peers):
    peer, _ = peers(axes="XYZ")
    stage = GrblStage(peer.port, **FAST)
    try:
        assert (stage.axes, stage.yaw_axis) == ("XYZ", "Z")
        stage.move_to(0.010, -0.005, 0.2, 0.1)
        move = peer.lines[-1]
        assert move.startswith("G90 G21 G93 G1 X10.000 Y-5.000 Z11.459 F")
        assert " A" not in move
        # the peer's own position: the yaw turned the Z channel by 0.2 rad in degrees
        np.testing.assert_allclose(peer.position, [10.0, -5.0, math.degrees(0.2)], atol=2e-3)
        np.testing.assert_allclose(stage.position(), [0.010, -0.005, 0.2], atol=2e-5)
        assert stage.describe()["axes"] == "XYZ"
    finally:
        stage.close()


def test_defaults_use_a_on_a_four_axis_grbl(peers):
    peer, _ = peers(axes="XYZA")
    stage = GrblStage(peer.port, **FAST)
    try:
        assert (stage.axes, stage.yaw_axis) == ("XYZA", "A")
        stage.move_to(0.0, 0.02, -0.5, 0.1)
        assert " A-28.648 " in peer.lines[-1] and " Z" not in peer.lines[-1]
        np.testing.assert_allclose(peer.position, [0.0, 20.0, 0.0, math.degrees(-0.5)],
                                   atol=2e-3)
    finally:
        stage.close()


@pytest.mark.parametrize(("board", "settings", "expected"), [
    ("XYZ", {"axes": "XYZA"}, 'set axes = "XYZ" and yaw_axis = "Z"'),
    ("XYZ", {"axes": "XYZA", "yaw_axis": "A"}, 'set axes = "XYZ" and yaw_axis = "Z"'),
    ("XYZ", {"axes": "XYZA", "yaw_axis": "Z"}, 'set axes = "XYZ" (GrblStage'),
    ("XYZ", {"yaw_axis": "A"}, 'set yaw_axis = "Z"'),
    ("XYZA", {"axes": "XYZ"}, 'set axes = "XYZA" (GrblStage'),
])
def test_settings_that_disagree_with_the_board_say_what_to_set(peers, board, settings,
                                                               expected):
    peer, _ = peers(axes=board)
    with pytest.raises(ProtocolError) as info:
        GrblStage(peer.port, **settings, **FAST)
    message = str(info.value)
    assert expected in message
    assert f"reports {len(board)} axes" in message and '"auto"' in message


def test_matching_explicit_settings_are_kept(peers):
    peer, _ = peers(axes="XYZA")
    stage = GrblStage(peer.port, axes="xyza", yaw_axis="z", **FAST)
    try:
        assert (stage.axes, stage.yaw_axis) == ("XYZA", "Z")
        stage.move_to(0.0, 0.0, 0.1, 0.1)
        assert " Z5.730 " in peer.lines[-1]
    finally:
        stage.close()


@pytest.mark.parametrize(("settings", "name"), [
    ({"axes": "XXZ"}, "axes"), ({"axes": "XZA"}, "axes"), ({"axes": "XY"}, "axes"),
    ({"axes": "XYQ"}, "axes"), ({"yaw_axis": "X"}, "yaw_axis"), ({"yaw_axis": "AB"}, "yaw_axis"),
    ({"axes": "XYZ", "yaw_axis": "A"}, "yaw_axis"), ({"max_unreadable": 0}, "max_unreadable"),
])
def test_bad_axis_settings_are_refused_before_connecting(settings, name):
    with pytest.raises(ParameterError) as info:
        GrblStage("/nonexistent/port", **settings, **FAST)
    assert info.value.parameter == name


# --- garbled status reports -------------------------------------------------------------------


@pytest.mark.parametrize(("axes", "rate", "seed", "reports"), [
    ("XYZ", 0.01, 1, 400), ("XYZA", 0.01, 2, 400), ("XYZ", 0.1, 3, 150), ("XYZA", 0.25, 4, 150),
])
def test_moves_complete_through_a_garbling_link(peers, axes, rate, seed, reports):
    peer, garbler = peers(axes=axes, speed_up=5.0, garble={"rate": rate, "seed": seed})
    stage = GrblStage(peer.port, reply_timeout=0.5, **FAST)
    rng = np.random.default_rng(seed)
    moves = 0
    try:
        # move until the link has carried ``reports`` status reports (whatever the speed of
        # the machine running the test, the seeded garbling then reaches the same reports)
        while garbler.reports < reports and moves < 200:
            x, y = rng.uniform(-0.02, 0.02, size=2)
            yaw = float(rng.uniform(-0.5, 0.5))
            stage.move_to(float(x), float(y), yaw, 0.1)
            moves += 1
            # the peer's own position: Z carries the yaw on XYZ, A on XYZA (Z then stays 0)
            expected = [1000 * x, 1000 * y, math.degrees(yaw)]
            if axes == "XYZA":
                expected = [1000 * x, 1000 * y, 0.0, math.degrees(yaw)]
            np.testing.assert_allclose(peer.position, expected, atol=2e-3)
    finally:
        stage.close()
    assert garbler.reports >= reports
    # the link really garbled reports, of every kind (the test can fail if the peer does not)
    assert len(garbler.garbled) >= max(1, int(0.3 * rate * garbler.reports))
    if rate >= 0.1:
        assert set(garbler.garbled) == {"substitute", "truncate", "no-end"}


def test_garbled_report_is_logged_with_its_raw_bytes(peers, caplog):
    peer, garbler = peers(axes="XYZ", garble={"rate": 0.0, "seed": 5, "kinds": ("substitute",)})
    stage = GrblStage(peer.port, reply_timeout=0.5, **FAST)
    try:
        # garble exactly the next report: garbling is switched off once it has gone out
        send = garbler.send

        def once(text):
            send(text)
            if text.startswith("<"):
                garbler.rate = 0.0

        peer.send = once
        garbler.rate = 1.0
        first = garbler.reports
        with caplog.at_level(logging.WARNING, logger="electrolocation.hardware.stage.grbl"):
            report = stage.status()
        assert report.state == "Idle" and garbler.reports == first + 2
        assert len(garbler.garbled) == 1
        warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
        assert len(warnings) == 1
        assert "unreadable status report b'<" in warnings[0] and "1 in a row" in warnings[0]
    finally:
        stage.close()


def test_only_unreadable_replies_fault_naming_what_happened(peers):
    peer, garbler = peers(axes="XYZ", garble={"rate": 0.0, "seed": 6,
                                              "kinds": ("substitute", "truncate")})
    stage = GrblStage(peer.port, reply_timeout=1.0, max_unreadable=4, **FAST)
    try:
        garbler.rate = 1.0
        with pytest.raises(ProtocolError) as info:
            stage.status()
    finally:
        stage.close()
    message = str(info.value)
    assert "4 status reports in a row were unreadable" in message and "garbles" in message
    assert "no status report" not in message and not isinstance(info.value, LinkLostError)
    assert info.value.check and "cable" in info.value.check


def test_lost_line_ends_fault_at_the_deadline_as_unreadable(peers):
    peer, garbler = peers(axes="XYZA", garble={"rate": 0.0, "seed": 7, "kinds": ("no-end",)})
    stage = GrblStage(peer.port, reply_timeout=0.6, max_unreadable=50, **FAST)
    try:
        garbler.rate = 1.0
        with pytest.raises(ProtocolError) as info:
            stage.status()
    finally:
        stage.close()
    message = str(info.value)
    assert "no readable status report within 0.6 s" in message
    assert "a line without its end" in message and not isinstance(info.value, LinkLostError)


def test_a_silent_controller_is_still_a_lost_link(peers):
    peer, _ = peers(axes="XYZ")
    stage = GrblStage(peer.port, reply_timeout=0.3, **FAST)
    try:
        peer.send = lambda text: None  # the firmware stops answering
        with pytest.raises(LinkLostError, match=r"no status report within 0\.3 s"):
            stage.status()
    finally:
        stage.close()


def test_rig_configuration_defaults_to_reading_the_axes():
    from electrolocation.errors import ConfigError
    from electrolocation.hardware.config import load_rig_config

    stage = load_rig_config(None).stage
    assert (stage.axes, stage.yaw_axis) == ("auto", "auto")
    stage = load_rig_config(None, ["stage.axes='XYZ'", "stage.yaw_axis='Z'"]).stage
    assert (stage.axes, stage.yaw_axis) == ("XYZ", "Z")
    with pytest.raises(ConfigError, match=r"stage\.yaw_axis"):
        load_rig_config(None, ["stage.yaw_axis='ZA'"])


def test_a_dry_run_of_the_tunnel_completes_through_a_garbling_link(peers, tmp_path,
                                                                    check_complete_files):
    """The must-show of issue 16: simulated DAQ, the real GrblStage with its defaults on a
    stock 3-axis GRBL 1.1 peer, and a link that garbles 1 status report in 100: two trials of
    the tunnel run to the end, and the garbled reports were really there."""
    import json

    from electrolocation.hardware.clock import SimulatedClock
    from electrolocation.hardware.config import load_rig_config
    from electrolocation.hardware.runlog import read_log
    from electrolocation.jobs.rig import _calibration_for, run_session, save_calibration, set_up

    simulated = load_rig_config(None, [], scenario="tunnel").all_simulated()
    setup = set_up(simulated, clock=SimulatedClock())
    try:
        nominal = save_calibration(tmp_path / "nominal.json", _calibration_for(setup, None)[0])
    finally:
        setup.close()
    peer, garbler = peers(axes="XYZ", speed_up=200.0, garble={"rate": 0.01, "seed": 11})
    cfg = load_rig_config(None, [
        "stage.driver='grbl'", f"stage.port='{peer.port}'", "stage.startup_delay=0.0",
        "stage.poll_interval=0.002", "workspace.x=[-0.5, 1.5]", "workspace.y=[-0.5, 0.5]",
        "stage.travel_feed=0.5", "control.duration=3.0"], scenario="tunnel")
    assert cfg.stage.axes == "auto" and not cfg.simulated
    setup = set_up(cfg)
    outcome = run_session(cfg, tmp_path / "run", calibration=nominal, trials=[0, 1],
                          figures=False, setup=setup)
    out = tmp_path / "run"
    assert json.loads((out / "state.json").read_text())["status"] == "completed"
    records = read_log(out / "log.jsonl").records
    assert [r["kind"] for r in records].count("fault") == 0
    assert len([r for r in records if r["kind"] == "iteration"]) == outcome.result.iterations
    assert outcome.result.iterations == 2 * (setup.settings.steps + 1)
    assert garbler.garbled and garbler.reports > 100
    assert "manifest.json" in check_complete_files(out)
