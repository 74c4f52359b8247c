"""One definition of the receptor noise for the simulation and the simulated DAQ.

The scenario's ``[sensor.noise]`` and the rig's ``[simulation]`` declare the shared terms from
one table with two presets; the image-noise model is checked against what the simulated DAQ
and the rig's signal chain actually produce from the same parameters.
"""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.errors import ConfigError, UnknownNameError
from electrolocation.field.analytic import Tunnel
from electrolocation.hardware.clock import SimulatedClock
from electrolocation.hardware.config import DaqSection, RigConfig, SignalSection, SimulationSection
from electrolocation.hardware.daq import AcquisitionSettings, SimulatedDaq, WaveformModel
from electrolocation.hardware.signal import SignalChain
from electrolocation.noise import SensorNoise, image_noise
from electrolocation.scenario import (
    READING_SAMPLES,
    RECEPTOR_NOISE_PRESETS,
    RECEPTOR_NOISE_TERMS,
    SensorNoiseSection,
    load_scenario,
    receptor_noise_field,
)
from electrolocation.sensor import RingSensor


@pytest.mark.parametrize("term", sorted(RECEPTOR_NOISE_TERMS))
def test_both_sections_declare_the_shared_terms_from_the_one_table(term):
    simulation, rig = SensorNoiseSection.model_fields[term], SimulationSection.model_fields[term]
    assert simulation.description == rig.description == RECEPTOR_NOISE_TERMS[term]
    assert simulation.metadata == rig.metadata  # the same constraint (≥ 0)
    assert simulation.default == RECEPTOR_NOISE_PRESETS["simulation"][term]
    assert rig.default == RECEPTOR_NOISE_PRESETS["rig"][term]
    # the objects built without arguments take the sections' defaults
    assert getattr(SensorNoise(), term) == simulation.default
    assert getattr(WaveformModel(), term) == rig.default


def test_presets_simulation_off_rig_realistic():
    assert not SensorNoise().enabled
    assert all(value == 0.0 for value in RECEPTOR_NOISE_PRESETS["simulation"].values())
    # the simulated DAQ keeps a board's input noise and 1 % receptor resistors
    assert RigConfig().simulation.noise == 1e-4
    assert RigConfig().simulation.gain_tolerance == 0.01
    assert SensorNoise().samples == DaqSection().samples == READING_SAMPLES


def test_the_shared_terms_are_validated_alike():
    with pytest.raises(ConfigError):
        load_scenario("tunnel", ["sensor.noise.noise=-1e-3"])
    with pytest.raises(ValueError):
        SimulationSection(noise=-1e-3)
    with pytest.raises(UnknownNameError):
        receptor_noise_field("hum", "rig")
    with pytest.raises(UnknownNameError):
        receptor_noise_field("noise", "tank")


def _daq(model, waveform: WaveformModel, pose=(0.0, 0.0, 0.0)):
    sensor = RingSensor()
    settings = AcquisitionSettings(channels=sensor.receptors)
    daq = SimulatedDaq(sensor, model, lambda: np.asarray(pose), SimulatedClock(),
                       hardware_rng=np.random.default_rng(5),
                       noise_rng=np.random.default_rng(6), settings=settings,
                       waveform=waveform)
    signal = SignalSection()
    chain = SignalChain(sample_rate=settings.sample_rate, samples=settings.samples,
                        drive_frequency=signal.drive_frequency, cutoff=signal.cutoff,
                        settle=signal.settle, fit=signal.fit,
                        time_offsets=settings.time_offsets, compensate=signal.compensate)
    return sensor, daq, chain


def test_the_chain_turns_noise_per_sample_into_the_image_noise_of_the_model():
    # white noise (and the DAQ-only DC offsets, which the fit removes) through the rig's chain:
    # the spread of the fitted RMS is what SensorNoise applies to an image
    waveform = WaveformModel(noise=1e-3, gain_tolerance=0.0, hum=0.0, emi=0.0, drift_rate=0.0)
    _, daq, chain = _daq(None, waveform)
    rms = np.array([chain.measure(daq.acquire()).rms for _ in range(300)])
    measured = np.std(rms, axis=0, ddof=1)  # per receptor
    expected = SensorNoise(noise=1e-3).image_noise
    assert expected == pytest.approx(1e-3 / np.sqrt(781))
    # 2 % above σ/√N: the chain fits 741 of the 781 samples (the filter's transient dropped)
    assert np.mean(measured) == pytest.approx(expected, rel=0.05)
    assert np.mean(measured) == pytest.approx(image_noise(1e-3, chain.kept), rel=0.03)


def test_the_gains_reach_the_image_as_the_model_applies_them():
    # image = RMS in the tunnel − V_nom in free water, both through the same gains: g_k Φ_k
    waveform = WaveformModel(noise=1e-4, gain_tolerance=0.05, hum=0.0, emi=0.0)
    pose = (0.0, 0.06, 0.2)
    tunnel = Tunnel(half_width=0.15)
    sensor, daq, chain = _daq(tunnel, waveform, pose)
    _, free, _ = _daq(None, waveform)
    np.testing.assert_array_equal(daq.gains, free.gains)  # the same hardware seed
    readings = 40
    inside = np.mean([chain.measure(daq.acquire()).rms for _ in range(readings)], axis=0)
    nominal = np.mean([chain.measure(free.acquire()).rms for _ in range(readings)], axis=0)
    image = tunnel.image(sensor, np.asarray(pose))
    measured = inside - nominal
    assert np.max(np.abs(measured - daq.gains * image)) < 0.02 * np.max(np.abs(image))
    assert np.max(np.abs(measured - image)) > 0.02 * np.max(np.abs(image))  # gains visible
