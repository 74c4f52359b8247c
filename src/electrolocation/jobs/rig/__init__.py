"""Set up a rig from its configuration and run, calibrate or check it (the CLI's back end).

A rig run writes a results folder, in this order (a crash leaves what was done readable):

1. ``rig.toml`` and ``scenario.toml`` — the resolved configuration and scenario;
2. ``calibration.json`` — the nominal readings used (copied, or recorded in the simulated
   world's obstacle-free water);
3. ``log.jsonl`` — the append-only run log (:mod:`.runlog`), one record per iteration;
4. ``state.json`` — how the run ended (``completed``, ``fault`` or ``interrupted``), what the rig
   did about it, the last reported pose; rewritten atomically;
5. on completion: ``trajectories.nc``, ``summary.json`` (the format of ``electrolocation run``
   plus ``timing`` and ``rig``), and figures;
6. ``manifest.json`` — last, also after a fault or a signal (``meta.status``).

The folder must be new or empty (``--overwrite`` replaces an earlier rig run's files): the log
is created fresh and never continues another run's. Every file but the log is written
atomically through :class:`~electrolocation.results.folder.ResultsFolder`.

Modules: :mod:`.rigsetup` (:func:`set_up`: scenario, settings, devices and signal chain from a
configuration), :mod:`.calibrate` (record, save and load nominal calibrations), :mod:`.run`
(:func:`run_session`: the results folder) and :mod:`.check` (:func:`check_rig`).
"""

from .calibrate import _calibration_for as _calibration_for  # re-exported for the tests
from .calibrate import load_calibration, record_calibration, save_calibration
from .check import check_rig
from .rigsetup import STREAMS, RigSetup, resolve_scenario, set_up
from .run import SessionResult, run_session, timing_table

__all__ = [
    "STREAMS",
    "RigSetup",
    "SessionResult",
    "check_rig",
    "load_calibration",
    "record_calibration",
    "resolve_scenario",
    "run_session",
    "save_calibration",
    "set_up",
    "timing_table",
]
