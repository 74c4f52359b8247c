"""Check a rig without moving anything (``electrolocation rig check``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ...errors import CalibrationError, HardwareError
from ...hardware.config import RigConfig
from ...hardware.watchdog import Watchdog
from .calibrate import load_calibration
from .rigsetup import set_up

__all__ = ["check_rig"]


def check_rig(config: RigConfig) -> list[dict]:
    """Talk to every device without moving anything; one row per device/check.

    Each row: ``{"device", "ok", "detail"}``. Never raises for device faults (they become
    failed rows); configuration and missing-driver errors do raise.

    Parameters
    ----------
    config : RigConfig
        The rig configuration.

    Returns
    -------
    list of dict
        One row per device or check.
    """
    rows: list[dict] = []
    setup = set_up(config, stream="check noise")
    watchdog = Watchdog(setup.devices.clock)
    try:
        d = setup.devices

        def attempt(device: str, action: str, fn, describe) -> Any:
            try:
                value = watchdog.call(device, action, fn, timeout=5.0)
            except (HardwareError, OSError) as error:
                rows.append({"device": device, "ok": False, "detail": f"{action}: {error}"})
                return None
            rows.append({"device": device, "ok": True, "detail": describe(value)})
            return value

        attempt("relay", "state", d.relay.state,
                lambda v: f"motors {'on' if v else 'off' if v is not None else 'unknown'} "
                f"({d.relay.describe()['driver']})")
        attempt("stage", "position", d.stage.position,
                lambda v: f"at x={v[0]:.4f} m, y={v[1]:.4f} m, yaw={np.degrees(v[2]):.2f}° "
                f"({d.stage.describe()['driver']})")
        samples = attempt("daq", "acquire", d.daq.acquire,
                          lambda v: f"{v.shape[0]} channels × {v.shape[1]} samples")
        if samples is not None:
            reading = setup.chain.measure(samples)
            flags = reading.quality.as_dict()
            rms = reading.rms
            rows.append({"device": "signal", "ok": not reading.quality.any,
                         "detail": f"RMS {1e3 * rms.min():.2f}–{1e3 * rms.max():.2f} mV, "
                         f"flags {flags}"})
        file = config.calibration.file
        if file:
            try:
                cal = load_calibration(Path(file))
                cal.check_matches({**setup.chain.metadata(),
                                   "channels": d.daq.settings.channels}, file)
                rows.append({"device": "calibration", "ok": True,
                             "detail": f"{file}: {cal.readings} readings, "
                             f"{cal.metadata.get('created', '?')}"})
            except CalibrationError as error:
                rows.append({"device": "calibration", "ok": False, "detail": str(error)})
    finally:
        watchdog.close()
        setup.close()
    return rows
