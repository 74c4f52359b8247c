"""The operation sequence of §5.4: :func:`run_rig`, and :class:`RigWorld`, one trial as a world.

The loop itself is :func:`electrolocation.navigate.drive`, the simulation's; this module keeps
only the devices, the phases and safety.

The phases of one iteration (:data:`PHASES`) and the safety rules are described in
:mod:`electrolocation.hardware.rig`.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import HardwareError, TargetNotReachedError
from ...field.base import FieldModel
from ...navigate import Navigator, Observation, Recording, Reference, drive
from ...sensor import RingSensor
from ...vehicle import Unicycle
from ..relay import NoRelay
from ..runlog import RunLog
from ..signal import Calibration, Reading, SignalChain
from ..watchdog import Watchdog
from .outcome import RigFault, RigResult, SafeState, SignalQualityError
from .settings import Devices, RigSettings

__all__ = ["PHASES", "RigWorld", "run_rig"]

#: Phases of one iteration, in order.
PHASES = ("stop", "acquire", "process", "start", "move")


class _Rig:
    """The devices under the watchdog: relay, DAQ and stage calls with deadlines, moves checked."""

    def __init__(self, devices: Devices, settings: RigSettings, watchdog: Watchdog) -> None:
        self.devices = devices
        self.settings = settings
        self.watchdog = watchdog
        self.stage_yaw: float | None = None

    def relay(self, on: bool) -> None:
        relay = self.devices.relay
        action = "motors on" if on else "motors off"
        self.watchdog.call("relay", action, relay.motors_on if on else relay.motors_off,
                           timeout=self.settings.relay_timeout,
                           check="the relay board and its link")

    def acquire(self) -> np.ndarray:
        daq = self.devices.daq
        timeout = daq.settings.duration + self.settings.acquire_margin + daq.settings.timeout
        return self.watchdog.call("daq", "acquire", daq.acquire, timeout=timeout,
                                  check="the DAQ board, its cable and driver (NI MAX)")

    def move(self, target_stage: np.ndarray, feed: float, what: str) -> np.ndarray:
        """Move and read back; returns the reported stage position."""
        s = self.settings
        stage = self.devices.stage
        current = self.stage_position(peek=True)
        path = float(np.hypot(*(target_stage[:2] - current[:2]))) if current is not None else 0.0
        planned = path / feed + abs(target_stage[2] - (current[2] if current is not None
                                                       else target_stage[2])) / (math.pi / 2)
        timeout = s.move_factor * planned + s.move_margin
        self.watchdog.call("stage", what, stage.move_to, *target_stage, feed, timeout=timeout,
                           check="the gantry, its controller and the serial link")
        reported = self.stage_position()
        error = float(np.hypot(*(reported[:2] - target_stage[:2])))
        turn = abs(float(reported[2] - target_stage[2]))
        if error > s.position_tolerance or turn > s.yaw_tolerance:
            raise TargetNotReachedError(
                f"after the {what} the stage reports {np.round(reported, 6).tolist()}, "
                f"{1000 * error:.3f} mm and {math.degrees(turn):.3f}° from the target "
                f"{np.round(target_stage, 6).tolist()}", device="stage",
                check="lost steps (motor current, belts, couplings), obstructions",
            )
        self.stage_yaw = float(reported[2])
        return reported

    def stage_position(self, peek: bool = False) -> np.ndarray | None:
        stage = self.devices.stage
        if peek:
            last = getattr(stage, "last_position", None)
            if last is not None:
                return np.asarray(last, dtype=float)
        value = self.watchdog.call("stage", "position", stage.position, timeout=5.0,
                                   check="the gantry's controller and the serial link")
        value = np.asarray(value, dtype=float)
        if value.shape != (3,) or not np.all(np.isfinite(value)):
            raise HardwareError(f"the stage reported an invalid position {value!r}",
                                device="stage")
        return value


class RigWorld:
    """One trial on the tank rig as a :class:`~electrolocation.navigate.World` (``N = 1``).

    Each sample is one iteration of the operation sequence (:data:`PHASES`): :meth:`sense`
    stops the motors, acquires and runs the signal chain; :meth:`execute` computes the next
    pose with the vehicle model, checks it against the workspace, starts the motors and moves
    the gantry; :meth:`end_step` logs the iteration. The navigation step in between is the
    :class:`~electrolocation.navigate.Navigator`'s, as in the simulation.

    Parameters
    ----------
    rig : _Rig
        The devices under the watchdog.
    chain : SignalChain
        Samples → image.
    calibration : Calibration
        Nominal readings for ``Φ = V_pert − V_nom``.
    model : FieldModel
        The configured world, for the clearance at the reported pose (collisions).
    sensor : RingSensor
        The sensor (its radius for the clearance).
    vehicle : Unicycle
        Speed and the motion model that gives each move's target.
    log : RunLog
        Receives ``iteration`` and ``collision`` records.
    trial : int
        Trial number (for the log).
    pose : ndarray, shape ``(3,)``
        Reported world pose at the start (m, m, rad).
    progress : _Progress
        The run's shared record of where it is, its timings and its first reading.
    """

    def __init__(self, rig: _Rig, chain: SignalChain, calibration: Calibration,
                 model: FieldModel, sensor: RingSensor, vehicle: Unicycle, log: RunLog,
                 trial: int, pose: np.ndarray, progress: _Progress) -> None:
        self.rig = rig
        self.chain = chain
        self.calibration = calibration
        self.model = model
        self.sensor = sensor
        self.vehicle = vehicle
        self.log = log
        self.trial = trial
        self.progress = progress
        self.clock = rig.devices.clock
        self._pose = np.asarray(pose, dtype=float).reshape(1, 3).copy()
        self._commanded = self._pose[0].copy()
        self._reading: Reading | None = None
        self._target: np.ndarray | None = None
        self._reached: np.ndarray | None = None
        self._timing: dict[str, float] = {}
        self._t_begin = 0.0
        self._wall = 0.0
        self._step = 0

    @property
    def count(self) -> int:
        """One trajectory per trial."""
        return 1

    @property
    def poses(self) -> np.ndarray:
        """The reported world pose, shape ``(1, 3)``."""
        return self._pose

    def _where(self, what: str) -> None:
        self.progress.where = f"trial {self.trial}, iteration {self._step}{what}"

    def clearance(self, index: np.ndarray) -> np.ndarray:
        """Clearance at the reported pose; on a collision the motors go off and it is logged.

        Parameters
        ----------
        index : ndarray of int, shape ``(1,)``
            Always ``[0]``.

        Returns
        -------
        ndarray, shape ``(1,)``
        """
        self._where("")
        gap = float(np.asarray(self.model.clearance(self._pose, self.sensor.radius))[0])
        if gap <= 0.0:
            self.rig.relay(False)
            self.log.write("collision", t=self.clock.now(), trial=self.trial, k=self._step,
                           pose=self._pose[0], clearance=gap)
        self._gap = gap
        return np.array([gap])

    def sense(self, index: np.ndarray) -> Observation:
        """Phases ``stop`` and ``acquire``, then the signal chain (``process`` starts here).

        Parameters
        ----------
        index : ndarray of int, shape ``(1,)``
            Always ``[0]``.

        Returns
        -------
        Observation
            The image; ``valid`` is False when a quality flag was raised (``on_flag =
            "fault"`` raises :class:`SignalQualityError` instead).
        """
        s = self.rig.settings
        self._timing = {}
        self._target = self._reached = None
        self._t_begin = self.clock.now()
        self._where(", stop motors")
        self.rig.relay(False)
        self._timing["stop"] = self.clock.now() - self._t_begin
        self._where(", acquire")
        t0 = self.clock.now()
        samples = self.rig.acquire()
        self._timing["acquire"] = self.clock.now() - t0
        self._where(", process")
        self._wall = time.perf_counter()
        reading = self.chain.process(samples, self.calibration)
        self._reading = reading
        if not self.progress.example:
            self.progress.example.update(
                {"samples": samples, "sample_rate": self.chain.sample_rate,
                 "reading": reading, "time_offsets": self.chain.time_offsets})
        flagged = bool(reading.quality.any)
        if s.on_flag == "fault" and flagged:
            raise SignalQualityError(
                f"quality flags raised: {reading.quality.as_dict()}", device="daq",
                check="electrodes and cables of the flagged channels; the motors must be "
                "off while reading",
            )
        valid = not (flagged and s.on_flag == "hold")
        return Observation(images=reading.image[None, :], valid=np.array([valid]))

    def _end_processing(self) -> None:
        elapsed = time.perf_counter() - self._wall
        self.clock.account(elapsed)
        self._timing["process"] = elapsed

    def execute(self, commands: np.ndarray, dt: float, index: np.ndarray) -> None:
        """Next pose from the vehicle model, workspace check, phases ``start`` and ``move``.

        Parameters
        ----------
        commands : ndarray, shape ``(1,)``
            Limited turn rate, rad/s.
        dt : float
            Control period, s.
        index : ndarray of int, shape ``(1,)``
            Always ``[0]``.
        """
        s = self.rig.settings
        target_world = self.vehicle.step(self._pose[0], np.asarray(float(commands[0])), dt)
        self._end_processing()
        target_stage = s.frame.to_stage(target_world, self.rig.stage_yaw)
        self._where(", workspace check")
        s.workspace.check(target_stage)
        self._where(", start motors")
        t0 = self.clock.now()
        self.rig.relay(True)
        self._timing["start"] = self.clock.now() - t0
        self._where(", move")
        t0 = self.clock.now()
        self._reached = s.frame.to_world(self.rig.move(target_stage, self.vehicle.speed,
                                                       "move"))
        self._timing["move"] = self.clock.now() - t0
        self._target = target_world

    def end_step(self, sample: int, estimates: np.ndarray, commands: np.ndarray,
                 index: np.ndarray) -> None:
        """Log the iteration and its phase timings; the reached pose becomes the current one.

        Parameters
        ----------
        sample : int
            Sample number ``k``.
        estimates : ndarray, shape ``(1, 2)``
            The navigator's estimate.
        commands : ndarray, shape ``(1,)``
            Its command.
        index : ndarray of int, shape ``(1,)``
            Always ``[0]``.
        """
        if self._target is None:  # the last sample: no move
            self._end_processing()
        timing = self._timing
        timing["iteration"] = self.clock.now() - self._t_begin
        self.progress.record_timing(timing)
        reading = self._reading
        self.log.write(
            "iteration", t=self.clock.now(), trial=self.trial, k=sample,
            time=sample * self.rig.settings.control_period,
            pose_commanded=self._commanded, pose=self._pose[0], amplitudes=reading.rms,
            image=reading.image, estimate=estimates[0], command=float(commands[0]),
            target=self._target, reached=self._reached, clearance=self._gap,
            timing=timing, flags=reading.quality.as_dict(),
            residual=reading.fit.residual_rms, frequency=reading.fit.frequency,
        )
        if self._reached is not None:
            self._pose = self._reached.reshape(1, 3).copy()
            self._commanded = self._target
        self._step = sample + 1


@dataclass
class _Progress:
    """What the sequence has done so far: where it is, timings, trials, the first reading."""

    settings: RigSettings
    where: str = "start"
    iterations: int = 0
    example: dict = field(default_factory=dict)
    per_iteration: list = field(default_factory=list)
    trials: list = field(default_factory=list)
    timing: dict = field(default_factory=lambda: {name: [] for name in (*PHASES, "iteration")})

    def record_timing(self, timing: dict[str, float]) -> None:
        for name, value in timing.items():
            self.timing[name].append(value)
        self.per_iteration.append(timing)
        self.iterations += 1

    def result(self, receptors: int, reference: Reference) -> RigResult:
        samples = self.settings.steps + 1
        n = max(1, len(self.trials))
        recording = Recording.allocate(samples, n, receptors)
        for i, trial in enumerate(self.trials):
            for name in ("poses", "estimates", "commands", "clearance", "images",
                         "uncertainty"):
                if getattr(trial, name) is not None:
                    getattr(recording, name)[:, i] = getattr(trial, name)[:, 0]
            recording.collided[i] = trial.collided[0]
        time_base = self.settings.control_period * np.arange(samples)
        trajectories = recording.trajectories(time_base, reference.states(recording.poses))
        return RigResult(trajectories=trajectories, timing=self.timing,
                         iterations=self.iterations, example=self.example,
                         per_iteration=self.per_iteration)


class _Runner:
    def __init__(self, navigator: Navigator, model: FieldModel, sensor: RingSensor,
                 reference: Reference, devices: Devices, chain: SignalChain,
                 calibration: Calibration, settings: RigSettings, log: RunLog,
                 watchdog: Watchdog) -> None:
        self.navigator = navigator
        self.model = model
        self.sensor = sensor
        self.reference = reference
        self.devices = devices
        self.chain = chain
        self.calibration = calibration
        self.settings = settings
        self.log = log
        self.watchdog = watchdog
        self.clock = devices.clock
        self.rig = _Rig(devices, settings, watchdog)
        self.progress = _Progress(settings)

    @property
    def where(self) -> str:
        return self.progress.where

    @property
    def iterations(self) -> int:
        return self.progress.iterations

    def run(self, initial_poses: np.ndarray) -> None:
        s = self.settings
        self.progress.where = "start"
        if s.home_on_start:
            self.rig.relay(True)
            self.watchdog.call("stage", "home", self.devices.stage.home,
                               timeout=s.home_timeout, check="the limit switches and homing")
        for index, start in enumerate(initial_poses):
            self._trial(index, np.asarray(start, dtype=float))

    def _trial(self, index: int, start: np.ndarray) -> None:
        s = self.settings
        recording = Recording.allocate(s.steps + 1, 1, self.sensor.receptors)
        self.progress.trials.append(recording)
        self.progress.where = f"trial {index}, move to the start pose"
        target = s.frame.to_stage(start, self.rig.stage_yaw)
        s.workspace.check(target, "move to the start pose")
        self.log.write("trial", t=self.clock.now(), trial=index, initial_pose=start)
        self.rig.relay(True)
        reported = self.rig.move(target, s.travel_feed, "move to the start pose")
        world = RigWorld(self.rig, self.chain, self.calibration, self.model, self.sensor,
                         self.navigator.vehicle, self.log, index, s.frame.to_world(reported),
                         self.progress)
        drive(self.navigator, world, steps=s.steps, dt=s.control_period,
              recording=recording)
        self.progress.where = f"trial {index}, end"
        self.rig.relay(False)
        self.log.write("trial-end", t=self.clock.now(), trial=index,
                       collided=bool(recording.collided[0]),
                       samples=int(np.isfinite(recording.estimates[:, 0, 0]).sum()))

    def result(self) -> RigResult:
        return self.progress.result(self.sensor.receptors, self.reference)

    def make_safe(self) -> SafeState:
        """Feed hold, then motors off; each attempted even if the other fails."""
        notes: list[str] = []
        stage_state = "unknown"
        try:
            self.watchdog.call_detached("stage", "feed hold", self.devices.stage.stop,
                                        timeout=self.settings.stop_timeout)
            stage_state = "halted"
        except (HardwareError, OSError) as error:
            notes.append(f"feed hold failed: {error}")
        motors = "unknown"
        try:
            self.watchdog.call_detached("relay", "motors off", self.devices.relay.motors_off,
                                        timeout=self.settings.stop_timeout)
            motors = "off"
        except (HardwareError, OSError) as error:
            notes.append(f"motors-off failed: {error}")
            if getattr(error, "kind", "") == "link-lost":
                motors = "off (fail-safe)"
        if motors == "off" and isinstance(self.devices.relay, NoRelay):
            motors = "unknown"
            notes.append("the rig has no relay: the motors stay powered")
        return SafeState(motors=motors, stage=stage_state, notes=tuple(notes))


@contextlib.contextmanager
def _sigint_ignored():
    """Ignore a second Ctrl-C while the hardware is being made safe (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def run_rig(navigator: Navigator, model: FieldModel, sensor: RingSensor, reference: Reference,
            devices: Devices, chain: SignalChain, calibration: Calibration,
            settings: RigSettings, log: RunLog, initial_poses: Sequence[Any]) -> RigResult:
    """Run the operation sequence for each initial pose (one trial each).

    Parameters
    ----------
    navigator : Navigator
        The scenario's navigation step (estimator, controller, turn-rate limit), the same
        object the simulation drives.
    model : FieldModel
        The configured world, for clearances (collisions) at the reported poses.
    sensor : RingSensor
        The sensor.
    reference : Reference
        The desired steady state (actual relative states in the result).
    devices : Devices
        DAQ, stage, relay and clock.
    chain : SignalChain
        Samples → images.
    calibration : Calibration
        Nominal readings for ``Φ = V_pert − V_nom``.
    settings : RigSettings
        How the rig runs.
    log : RunLog
        Receives ``trial``, ``iteration``, ``collision``, ``trial-end`` and ``fault`` records.
    initial_poses : sequence of (x, y, θ)
        World-frame start poses (m, m, rad).

    Returns
    -------
    RigResult

    Raises
    ------
    RigFault
        After any device fault or Ctrl-C, with the hardware made safe and the fault logged.
    """
    watchdog = Watchdog(devices.clock)
    runner = _Runner(navigator, model, sensor, reference, devices, chain, calibration,
                     settings, log, watchdog)
    try:
        runner.run(np.asarray(initial_poses, dtype=float).reshape(-1, 3))
    except (Exception, KeyboardInterrupt) as error:
        # safety first, whatever went wrong (a bug included): hold the stage, cut the motors
        with _sigint_ignored():
            safe = runner.make_safe()
        result = runner.result()
        fault = RigFault(error, safe, runner.where, result)
        log.write("fault", t=devices.clock.now(), fault=fault.kind, where=runner.where,
                  message=str(fault), check=fault.check,
                  motors=safe.motors, stage=safe.stage, notes=list(safe.notes),
                  iterations=runner.iterations,
                  traceback=None if isinstance(fault.cause, (HardwareError, KeyboardInterrupt))
                  else "".join(traceback.format_exception(error)))
        raise fault from error
    finally:
        watchdog.close()
    return runner.result()
