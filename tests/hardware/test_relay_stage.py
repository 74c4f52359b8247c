"""Motor relay (pseudo-terminal peer of the documented protocol), simulated stage, LinuxCNC."""

from __future__ import annotations

import sys

import numpy as np
import pytest

from electrolocation.errors import (
    DriverMissingError,
    LinkLostError,
    RelayError,
    StageAlarm,
    StageError,
)
from electrolocation.hardware.clock import SimulatedClock
from electrolocation.hardware.faults import Fault, parse_fault
from electrolocation.hardware.relay import SerialRelay, SimulatedRelay
from electrolocation.hardware.stage import LinuxCncStage, SimulatedStage, trapezoid_time


def test_relay_protocol_on_a_pty(relay_peer):
    relay = SerialRelay(relay_peer.port, timeout=0.5)
    assert relay_peer.commands[0] == "PING"
    relay.motors_on()
    assert relay_peer.powered and relay.state() is True
    relay.motors_off()
    assert not relay_peer.powered and relay.state() is False
    relay_peer.refuse = True
    with pytest.raises(RelayError, match="coil"):
        relay.motors_on()
    relay_peer.refuse = False
    relay_peer.silent = True
    with pytest.raises(LinkLostError, match="acknowledge"):
        relay.motors_off()
    relay.close()


def test_relay_link_loss_fails_safe(relay_peer):
    relay = SerialRelay(relay_peer.port, timeout=0.3)
    relay.motors_on()
    relay_peer.drop_link()
    with pytest.raises(LinkLostError):
        relay.motors_off()
    assert relay_peer.powered is False  # the firmware's fail-safe, not the host
    relay.close()


def test_missing_pyserial_names_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "serial", None)
    with pytest.raises(DriverMissingError) as info:
        SerialRelay("/dev/ttyUSB9")
    assert "pyserial" in str(info.value) and "pip install" in info.value.check


def test_simulated_relay_faults():
    clock = SimulatedClock()
    relay = SimulatedRelay(clock, latency=0.02, faults=[Fault("relay", "link-lost", 1)])
    relay.motors_on()
    assert relay.powered and clock.now() == pytest.approx(0.02)
    with pytest.raises(LinkLostError):
        relay.motors_off()
    assert relay.powered is False
    assert parse_fault("relay:nak@4") == Fault("relay", "nak", 4)
    with pytest.raises(ValueError, match="did you mean 'stage'"):
        parse_fault("stag:alarm@1")


def test_trapezoid_and_simulated_stage_limits():
    assert trapezoid_time(0.0125, 0.05, 1.0) == pytest.approx(0.25 + 0.05)
    assert trapezoid_time(0.0075, 0.15, 1.0) == pytest.approx(2 * np.sqrt(0.0075))
    clock = SimulatedClock()
    stage = SimulatedStage(clock, travel=((0.0, 1.0), (0.0, 1.0)), latency=0.0)
    stage.move_to(0.0125, 0.0, 0.0, 0.05)
    assert clock.now() == pytest.approx(0.3)
    np.testing.assert_allclose(stage.position(), [0.0125, 0.0, 0.0])
    stage.move_to(0.1, 0.1, 0.0, 5.0)  # feed clamped to max_speed 0.2 m/s
    assert clock.now() - 0.3 == pytest.approx(trapezoid_time(np.hypot(0.0875, 0.1), 0.2, 1.0))
    with pytest.raises(StageAlarm, match="soft limit"):
        stage.move_to(1.5, 0.0, 0.0, 0.05)
    with pytest.raises(StageError, match="alarm state"):
        stage.move_to(0.2, 0.0, 0.0, 0.05)
    assert stage.position()[0] == pytest.approx(0.1)  # position kept, as GRBL does


def test_linuxcnc_stage_with_a_fake_module(fake_linuxcnc):
    module, state = fake_linuxcnc
    stage = LinuxCncStage(module=module, poll_interval=0.001)
    stage.move_to(0.02, 0.01, np.pi / 2, 0.05)
    assert state["mdi"][-1].startswith("G90 G21 G93 G1 X20.0000 Y10.0000 A90.0000 F")
    np.testing.assert_allclose(stage.position(), [0.02, 0.01, np.pi / 2])
    stage.stop()
    assert state["mdi"][-1] == "abort"


def test_linuxcnc_missing_is_a_clean_error():
    try:
        import linuxcnc  # noqa: F401
    except ImportError:
        with pytest.raises(DriverMissingError, match="comes with LinuxCNC"):
            LinuxCncStage()
    else:  # pragma: no cover - only on a LinuxCNC machine
        pytest.skip("linuxcnc is importable: the real adapter is tested with --hardware")


@pytest.mark.hardware
def test_real_linuxcnc_position():
    pytest.importorskip("linuxcnc")
    assert LinuxCncStage().position().shape == (3,)


@pytest.mark.hardware
def test_real_relay_state(hardware_env):
    relay = SerialRelay(hardware_env("ELECTROLOCATION_RELAY_PORT"))
    try:
        assert relay.state() in (True, False)
    finally:
        relay.close()
