"""The tank rig (Chapter 5): signal chain, devices, and the operation sequence.

* :mod:`.signal` — low-pass, IEEE 1057 sine fits, RMS, nominal calibration, image, quality;
* :mod:`.daq` — :class:`NidaqDaq` (nidaqmx-python) and :class:`SimulatedDaq`;
* :mod:`.stage` — :class:`GrblStage` (pyserial), :class:`LinuxCncStage`, :class:`SimulatedStage`;
* :mod:`.relay` — the motor relay's one-line protocol, :class:`SerialRelay`,
  :class:`SimulatedRelay`;
* :mod:`.rig` — the operation sequence with watchdogs and safe stops; :mod:`.runlog` — the
  append-only run log; :mod:`.config` — ``RIG.toml``; :mod:`.session` — set-up, runs,
  calibration and checks behind ``electrolocation rig``.

Hardware drivers (pyserial, nidaqmx) are the optional extra ``electrolocation[hardware]`` and
are imported only when a real adapter is built.
"""

from .clock import Clock, RealClock, SimulatedClock
from .config import RigConfig, load_rig_config
from .daq import AcquisitionSettings, NidaqDaq, SimulatedDaq, WaveformModel
from .faults import Fault, parse_fault
from .relay import NoRelay, SerialRelay, SimulatedRelay
from .rig import Devices, Frame, RigFault, RigResult, RigSettings, Workspace, run_rig
from .runlog import RunLog, read_log
from .signal import Calibration, SignalChain, fit_sine, lowpass
from .stage import GrblStage, LinuxCncStage, SimulatedStage

__all__ = [
    "AcquisitionSettings",
    "Calibration",
    "Clock",
    "Devices",
    "Fault",
    "Frame",
    "GrblStage",
    "LinuxCncStage",
    "NidaqDaq",
    "NoRelay",
    "RealClock",
    "RigConfig",
    "RigFault",
    "RigResult",
    "RigSettings",
    "RunLog",
    "SerialRelay",
    "SignalChain",
    "SimulatedClock",
    "SimulatedDaq",
    "SimulatedRelay",
    "SimulatedStage",
    "WaveformModel",
    "Workspace",
    "fit_sine",
    "load_rig_config",
    "lowpass",
    "parse_fault",
    "read_log",
    "run_rig",
]
