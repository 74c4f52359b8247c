"""Nominal calibrations of a rig: record them (motors off), save and load them as JSON.

A run without a calibration file on a simulated DAQ records one in the simulated world's
obstacle-free water, as an operator would in the empty tank.
"""

from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from ... import __version__
from ...errors import CalibrationError
from ...hardware.clock import SimulatedClock
from ...hardware.signal import Calibration
from ...hardware.watchdog import Watchdog
from ...results.folder import atomic_write_text
from .rigsetup import RigSetup, set_up

__all__ = ["load_calibration", "record_calibration", "save_calibration"]


def save_calibration(path: Path, calibration: Calibration) -> Path:
    """Write a calibration as JSON (atomically).

    Parameters
    ----------
    path : Path
        The file to write (replaced if it exists).
    calibration : Calibration
        The calibration.

    Returns
    -------
    Path
        ``path``.
    """
    _write_atomic(Path(path), json.dumps(calibration.to_dict(), indent=2))
    return Path(path)


def load_calibration(path: Path) -> Calibration:
    """Read a calibration written by :func:`save_calibration`.

    Parameters
    ----------
    path : Path
        The JSON file.

    Returns
    -------
    Calibration
        The calibration.

    Raises
    ------
    CalibrationError
        If the file is missing, not JSON, or not a calibration.
    """
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"no calibration file {str(path)!r}",
                               check="record one with 'electrolocation rig calibrate'")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise CalibrationError(f"{path} is not JSON: {error}",
                               check="re-record it with 'electrolocation rig calibrate'") from None
    return Calibration.from_dict(data, str(path))


def record_calibration(setup: RigSetup, readings: int) -> Calibration:
    """Motors off, then average ``readings`` acquisitions into a nominal calibration.

    Parameters
    ----------
    setup : RigSetup
        The rig (its devices under a fresh watchdog for the calibration).
    readings : int
        Number of acquisitions to average (≥ 1).

    Returns
    -------
    Calibration
        Mean and spread of the receptor RMS values, with the chain's settings, the device and
        the time as metadata.
    """
    watchdog = Watchdog(setup.devices.clock)
    daq = setup.devices.daq
    try:
        watchdog.call("relay", "motors off", setup.devices.relay.motors_off,
                      timeout=setup.settings.relay_timeout)
        timeout = daq.settings.duration + setup.settings.acquire_margin + daq.settings.timeout
        rms = []
        for _ in range(readings):
            samples = watchdog.call("daq", "acquire", daq.acquire, timeout=timeout)
            rms.append(setup.chain.measure(samples).rms)
    finally:
        watchdog.close()
    metadata = {
        **setup.chain.metadata(), "channels": daq.settings.channels,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "device": daq.describe(), "seed": setup.seed if setup.config.daq.driver == "simulated"
        else None, "electrolocation_version": __version__,
    }
    return Calibration.from_readings(np.array(rms), metadata)


def _calibration_for(setup: RigSetup, file: Path | None) -> tuple[Calibration, str]:
    if file is not None:
        calibration = load_calibration(file)
        source = str(file)
    elif setup.config.daq.driver == "simulated":
        # record it in the simulated world's obstacle-free water, like an operator would
        free = set_up(setup.config.model_copy(update={"stage": setup.config.stage.model_copy(
            update={"driver": "simulated"}), "relay": setup.config.relay.model_copy(
            update={"driver": "simulated"})}), clock=SimulatedClock(),
            stream="calibration noise", world=False)
        try:
            calibration = record_calibration(free, setup.config.calibration.readings)
        finally:
            free.close()
        source = "recorded in obstacle-free simulated water"
    else:
        raise CalibrationError(
            "no nominal calibration for the real DAQ",
            check="take the obstacles out, run 'electrolocation rig calibrate --config RIG.toml "
            "--out calibration.json', and set [calibration] file",
        )
    calibration.check_matches({**setup.chain.metadata(),
                               "channels": setup.devices.daq.settings.channels}, source)
    return calibration, source


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` atomically (the results folder's writer: temporary name, fsync, rename)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text)
