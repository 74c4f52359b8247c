"""GRBL stage: recorded transcripts replayed byte for byte, and a pseudo-terminal GRBL peer."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

from electrolocation.errors import (
    LinkLostError,
    ParameterError,
    ProtocolError,
    StageAlarm,
    StageError,
    TargetNotReachedError,
)
from electrolocation.hardware.stage import GrblStage, parse_status

FAST = {"startup_delay": 0.0, "poll_interval": 0.001}


# --- replayed transcripts -------------------------------------------------------------------


def test_connect_and_move_replay(replay):
    link = replay("grbl_connect_move.txt")
    stage = GrblStage(link, **FAST)
    stage.move_to(0.0125, 0.0, 0.1, 0.05)
    np.testing.assert_allclose(stage.position(), [0.0125, 0.0, math.radians(5.730)], atol=1e-9)
    assert link.finished


def test_home_replay_uses_work_offsets(replay):
    link = replay("grbl_home.txt")
    stage = GrblStage(link, **FAST)
    assert stage.last_status.state == "Alarm"
    stage.home()
    np.testing.assert_allclose(stage.last_position, [0.0, 0.0, 0.0], atol=1e-12)
    assert link.finished


def test_error_reply_raises_stage_error(replay):
    stage = GrblStage(replay("grbl_error.txt"), **FAST)
    with pytest.raises(StageError) as info:
        stage.move_to(0.01, 0.0, 0.0, 0.05)
    assert info.value.code == 9
    assert "alarm" in str(info.value)


def test_alarm_during_move_raises(replay):
    stage = GrblStage(replay("grbl_alarm.txt"), **FAST)
    with pytest.raises(StageAlarm) as info:
        stage.move_to(0.01, 0.0, 0.0, 0.05)
    assert info.value.code == 1
    assert "hard limit" in str(info.value)


def test_hold_resume_and_reset_replay(replay):
    link = replay("grbl_hold_reset.txt")
    stage = GrblStage(link, **FAST)
    stage.stop()
    assert stage.state() == "Hold"
    stage.resume()
    with pytest.raises(StageAlarm) as info:
        stage.reset()
    assert info.value.code == 3


@pytest.mark.parametrize(
    ("line", "state", "position"),
    [
        ("<Idle|MPos:1.000,2.000,3.000,90.000|FS:0,0>", "Idle", [1e-3, 2e-3, math.pi / 2]),
        ("<Run|WPos:-5.5,0.25,0,180|FS:500,0|Pn:X>", "Run", [-5.5e-3, 0.25e-3, math.pi]),
        ("<Hold:1|MPos:10,10,0,0|FS:0,0|WCO:4,5,0,0>", "Hold", [6e-3, 5e-3, 0.0]),
    ],
)
def test_status_reports(line, state, position):
    report = parse_status(line, 4)
    assert report.state == state
    offset = report.offset if report.offset is not None else np.zeros(4)
    work = report.work if report.work is not None else report.machine - offset
    np.testing.assert_allclose([work[0] / 1e3, work[1] / 1e3, math.radians(work[3])], position)


@pytest.mark.parametrize("line", ["<Idle,MPos:0.000,0.000,0.000,WPos:0.000,0.000,0.000>",
                                  "<Idle|MPos:1,2|FS:0,0>", "<Idle|FS:0,0>", "ok"])
def test_malformed_status_is_rejected(line):
    with pytest.raises(ProtocolError):
        parse_status(line, 4)


def test_axis_settings_are_validated(replay):
    with pytest.raises(ParameterError, match="yaw_axis"):
        GrblStage(replay("grbl_connect_move.txt"), yaw_axis="Y", **FAST)


# --- a GRBL peer on a pseudo-terminal -------------------------------------------------------


def test_pty_move_home_and_yaw_axis_letter(grbl_peer):
    peer = grbl_peer()
    stage = GrblStage(peer.port, **FAST)
    stage.move_to(0.010, -0.005, 0.2, 0.1)
    np.testing.assert_allclose(stage.position(), [0.010, -0.005, 0.2], atol=2e-5)
    assert peer.lines[-1].startswith("G90 G21 G93 G1 X10.000 Y-5.000 A11.459 F")
    stage.home()
    np.testing.assert_allclose(stage.position(), 0.0, atol=1e-9)
    stage.close()
    z = grbl_peer()
    stage = GrblStage(z.port, yaw_axis="Z", axes="XYZA", **FAST)
    stage.move_to(0.0, 0.0, math.radians(30.0), 0.1)
    assert " Z30.000 " in z.lines[-1]
    stage.close()


def test_pty_feed_hold_from_another_thread(grbl_peer):
    peer = grbl_peer(speed_up=0.5)  # slow: the move takes 0.4 s
    stage = GrblStage(peer.port, **FAST)
    failure = []

    def move():
        try:
            stage.move_to(0.01, 0.0, 0.0, 0.05)
        except StageError as error:
            failure.append(error)

    thread = threading.Thread(target=move)
    thread.start()
    time.sleep(0.1)
    stage.stop()
    thread.join(timeout=3)
    assert failure and "feed hold" in str(failure[0])
    deadline = time.monotonic() + 2.0
    while peer.state != "Hold" and time.monotonic() < deadline:  # the byte is in flight
        time.sleep(0.005)
    held = peer.position[0]
    time.sleep(0.05)
    assert peer.state == "Hold" and peer.position[0] == held  # position kept
    assert 0.0 < held < 10.0
    with pytest.raises(StageAlarm):  # Ctrl-X while held in motion: ALARM:3
        stage.reset()
    stage.close()


def test_pty_error_alarm_stall_and_link_loss(grbl_peer):
    peer = grbl_peer()
    peer.error_on = {r"X99": 33}
    peer.alarm_on_move = 1
    peer.stall_on_move = 2
    stage = GrblStage(peer.port, **FAST)
    with pytest.raises(StageError) as error:
        stage.move_to(0.099, 0.0, 0.0, 0.1)
    assert error.value.code == 33
    stage.move_to(0.01, 0.0, 0.0, 0.1)  # move 0 (the rejected line was not a move)
    with pytest.raises(StageAlarm):  # move 1 hits a hard limit half way
        stage.move_to(0.02, 0.0, 0.0, 0.1)
    stage.unlock()
    with pytest.raises(TargetNotReachedError):
        stage.move_to(0.03, 0.0, 0.0, 0.1)
    peer.drop_on_move = peer.moves
    with pytest.raises(LinkLostError):
        stage.move_to(0.0, 0.0, 0.0, 0.1)
    stage.close()


def test_silent_port_is_a_lost_link(grbl_peer):
    peer = grbl_peer()
    peer.drop_link()
    with pytest.raises(LinkLostError):
        GrblStage(peer.port, reply_timeout=0.2, **FAST)


@pytest.mark.hardware
def test_real_grbl_status(hardware_env):
    stage = GrblStage(hardware_env("ELECTROLOCATION_GRBL_PORT"))
    try:
        assert stage.position().shape == (3,)
    finally:
        stage.close()
