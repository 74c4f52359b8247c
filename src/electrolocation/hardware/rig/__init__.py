"""The operation sequence of §5.4, with the estimator and controller of the simulation.

One iteration, for sample ``k`` of a trial (phase names as in the timing table):

1. ``stop`` — switch the motors off (the steppers' interference swamps the receptors);
2. ``acquire`` — one reading from the DAQ;
3. ``process`` — signal chain → image Φ → ``assembly.estimator`` → ``assembly.controller`` →
   ``assembly.vehicle.limit`` (the very objects :class:`~electrolocation.navigate.ClosedLoop`
   uses), then the next pose ``assembly.vehicle.step(pose, u, control_period)``;
4. ``start`` — switch the motors on;
5. ``move`` — one control step of the gantry, then read back where it is.

Safety: a target outside the workspace is refused before the motors are switched on; every
device call runs under a :class:`~.watchdog.Watchdog` deadline; the stage's reply is checked
against the target. On any fault — a :class:`~electrolocation.errors.HardwareError` from a
device or the watchdog, or ``KeyboardInterrupt`` — the rig sends the feed hold, cuts the
motors, logs a ``fault`` record and raises :class:`RigFault`, which says what happened, what
the rig did, and what to check. A collision (the configured world's clearance ≤ 0 at the
reported pose) ends that trial like in the simulation, with the motors off.

Frames: the scenario's world frame (x along the tunnel, heading θ) maps to stage coordinates
through :class:`Frame`; workspace limits are in stage coordinates.

Modules: :mod:`.settings` (:class:`Frame`, :class:`Workspace`, :class:`RigSettings`,
:class:`Devices`), :mod:`.outcome` (:class:`RigResult`, :class:`RigFault`, :class:`SafeState`,
:class:`SignalQualityError`) and :mod:`.sequence` (:func:`run_rig`, the loop itself).
"""

from .outcome import RigFault, RigResult, SafeState, SignalQualityError
from .sequence import PHASES, run_rig
from .settings import Devices, Frame, RigSettings, Workspace

__all__ = [
    "PHASES",
    "Devices",
    "Frame",
    "RigFault",
    "RigResult",
    "RigSettings",
    "SafeState",
    "SignalQualityError",
    "Workspace",
    "run_rig",
]
