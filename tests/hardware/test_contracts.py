"""Every stage and DAQ implementation against the shared device contracts."""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.field import Tunnel
from electrolocation.hardware.clock import SimulatedClock
from electrolocation.hardware.daq import AcquisitionSettings, NidaqDaq, SimulatedDaq
from electrolocation.hardware.stage import GrblStage, LinuxCncStage, SimulatedStage
from electrolocation.sensor import RingSensor
from electrolocation.testing import check_daq, check_stage


def test_simulated_stage_meets_the_stage_contract():
    check_stage(SimulatedStage(SimulatedClock(), start=(0.2, 0.3, 0.0)))


def test_grbl_stage_meets_the_stage_contract(grbl_peer):
    peer = grbl_peer()
    stage = GrblStage(peer.port, poll_interval=0.001, startup_delay=0.0)
    check_stage(stage)


def test_linuxcnc_stage_meets_the_stage_contract(fake_linuxcnc):
    module, state = fake_linuxcnc
    check_stage(LinuxCncStage(module=module, poll_interval=0.001))
    assert state["mdi"][-1] == "abort"  # the feed hold reached the controller


def test_simulated_daq_meets_the_daq_contract():
    sensor = RingSensor()
    clock = SimulatedClock()
    daq = SimulatedDaq(sensor, Tunnel(half_width=0.15), lambda: np.array([0.0, 0.02, 0.1]),
                       clock, hardware_rng=np.random.default_rng(1),
                       noise_rng=np.random.default_rng(2))
    check_daq(daq)


def test_nidaq_meets_the_daq_contract_through_strict_fakes(fake_nidaqmx):
    task, reader = fake_nidaqmx
    rng = np.random.default_rng(3)

    def fill(data, number_of_samples_per_channel, timeout):
        data[:] = rng.uniform(-1.0, 1.0, data.shape)
        return number_of_samples_per_channel

    reader.read_many_sample.side_effect = fill
    check_daq(NidaqDaq("Dev1/ai0:15", AcquisitionSettings()))
    assert task.close.call_count >= 1


def test_the_stage_checker_catches_a_stage_that_ignores_its_target():
    class Lazy(SimulatedStage):
        def move_to(self, x, y, yaw, feed):   # accepts the move, goes nowhere
            return None

    with pytest.raises(AssertionError, match="after move_to"):
        check_stage(Lazy(SimulatedClock()))


def test_the_daq_checker_catches_a_reading_of_the_wrong_shape():
    class Short(SimulatedDaq):
        def acquire(self):
            return super().acquire()[:, :10]

    daq = Short(RingSensor(), None, lambda: np.zeros(3), SimulatedClock(),
                hardware_rng=np.random.default_rng(1), noise_rng=np.random.default_rng(2))
    with pytest.raises(AssertionError, match="shape"):
        check_daq(daq)
