"""DAQ adapters: NidaqDaq against strict fakes of the installed nidaqmx classes; SimulatedDaq."""

from __future__ import annotations

import sys
from unittest.mock import create_autospec

import numpy as np
import pytest

from electrolocation.errors import DaqError, DaqTimeoutError, DriverMissingError
from electrolocation.field import Tunnel
from electrolocation.hardware.clock import SimulatedClock
from electrolocation.hardware.daq import (
    AcquisitionSettings,
    NidaqDaq,
    SimulatedDaq,
    WaveformModel,
    expand_channels,
)
from electrolocation.hardware.signal import SignalChain
from electrolocation.sensor import RingSensor


def test_nidaq_configures_a_finite_multichannel_task(fake_nidaqmx):
    from nidaqmx.constants import AcquisitionType, TerminalConfiguration

    task, reader = fake_nidaqmx

    def fill(data, number_of_samples_per_channel, timeout):
        data[:] = np.arange(data.size).reshape(data.shape) * 1e-6
        return number_of_samples_per_channel

    reader.read_many_sample.side_effect = fill
    daq = NidaqDaq("Dev1/ai0:15", AcquisitionSettings(input_range=5.0))
    task.ai_channels.add_ai_voltage_chan.assert_called_once_with(
        "Dev1/ai0:15", terminal_config=TerminalConfiguration.RSE, min_val=-5.0, max_val=5.0)
    task.timing.cfg_samp_clk_timing.assert_called_once_with(
        15625.0, sample_mode=AcquisitionType.FINITE, samps_per_chan=781)
    assert task.timing.ai_conv_rate == 250_000.0
    data = daq.acquire()
    assert data.shape == (16, 781) and data[1, 0] == pytest.approx(781e-6)
    task.start.assert_called_once_with()
    task.stop.assert_called_once_with()
    np.testing.assert_allclose(daq.time_offsets, np.arange(16) * 4e-6)
    daq.close()
    task.close.assert_called_once_with()


def test_nidaq_timeout_and_errors_are_mapped(fake_nidaqmx):
    import nidaqmx

    task, reader = fake_nidaqmx
    daq = NidaqDaq("Dev1/ai0:3")
    reader.read_many_sample.side_effect = nidaqmx.errors.DaqReadError(
        "Some or all of the samples requested have not yet been acquired.", -200284, 0)
    with pytest.raises(DaqTimeoutError, match="no complete reading"):
        daq.acquire()
    assert task.stop.call_count == 1  # stopped even so
    reader.read_many_sample.side_effect = nidaqmx.errors.DaqError("device removed", -88705)
    with pytest.raises(DaqError, match="device removed"):
        daq.acquire()


def test_missing_driver_names_what_to_install(monkeypatch):
    nidaqmx = pytest.importorskip("nidaqmx")
    monkeypatch.setattr(nidaqmx, "Task", create_autospec(
        nidaqmx.Task, side_effect=nidaqmx.errors.DaqNotFoundError("no NI-DAQmx", -1)))
    with pytest.raises(DriverMissingError, match="NI-DAQmx driver") as info:
        NidaqDaq()
    assert "National Instruments" in info.value.check
    monkeypatch.setitem(sys.modules, "nidaqmx", None)
    with pytest.raises(DriverMissingError) as info:
        NidaqDaq()
    assert "pip install" in info.value.check


def test_channel_lists():
    assert expand_channels("Dev1/ai0:3") == [f"Dev1/ai{i}" for i in range(4)]
    assert expand_channels("Dev1/ai0, Dev2/ai7:6") == ["Dev1/ai0", "Dev2/ai7", "Dev2/ai6"]


def _simulated(seed: int, model="tunnel", **waveform):
    model = Tunnel(0.15) if model == "tunnel" else model
    clock = SimulatedClock()
    sensor = RingSensor()
    motors = {"on": False}
    daq = SimulatedDaq(sensor, model, lambda: np.array([0.0, 0.04, 0.1]), clock,
                       hardware_rng=np.random.default_rng(seed),
                       noise_rng=np.random.default_rng(seed + 1),
                       waveform=WaveformModel(**waveform), motors_on=lambda: motors["on"])
    return daq, clock, motors


def test_simulated_daq_is_seeded_quantised_and_timed():
    a, clock, _ = _simulated(7)
    b, _, _ = _simulated(7)
    x = a.acquire()
    np.testing.assert_array_equal(x, b.acquire())
    assert clock.now() == pytest.approx(0.005 + 781 / 15625)
    steps = np.unique(np.round(np.diff(np.unique(x[0])) / a.settings.lsb, 6))
    assert steps[0] == pytest.approx(1.0)  # 16-bit steps of 10 V / 65536


def test_simulated_readings_give_the_model_image():
    daq, _, _ = _simulated(3, hum=0.0, drift_rate=0.0)
    free, _, _ = _simulated(3, model=None, hum=0.0, drift_rate=0.0)
    chain = SignalChain(15625.0, 781, time_offsets=daq.time_offsets)
    readings = 30  # the noise dithers the 153 µV steps; averaging leaves ~1 µV
    image = (np.mean([chain.measure(daq.acquire()).rms for _ in range(readings)], axis=0)
             - np.mean([chain.measure(free.acquire()).rms for _ in range(readings)], axis=0))
    expected = daq.gains * Tunnel(0.15).image(RingSensor(), [0.0, 0.04, 0.1])
    np.testing.assert_allclose(image, expected, atol=3e-6)


def test_stepper_interference_only_while_motors_run():
    daq, _, motors = _simulated(5)
    chain = SignalChain(15625.0, 781, time_offsets=daq.time_offsets)
    assert not chain.measure(daq.acquire()).quality.any
    motors["on"] = True
    noisy = chain.measure(daq.acquire())
    assert noisy.quality.residual.all()


@pytest.mark.hardware
def test_real_daq_reading(hardware_env):
    daq = NidaqDaq(hardware_env("ELECTROLOCATION_DAQ_CHANNELS"))
    try:
        data = daq.acquire()
        assert data.shape == (daq.settings.channels, daq.settings.samples)
    finally:
        daq.close()
