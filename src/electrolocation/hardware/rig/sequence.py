"""The operation sequence of §5.4: :func:`run_rig` and the per-trial loop behind it.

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

from ...assembly import Assembly
from ...errors import HardwareError, TargetNotReachedError
from ...navigate.engine import Trajectories
from ..relay import NoRelay
from ..runlog import RunLog
from ..signal import Calibration, Reading, SignalChain
from ..watchdog import Watchdog
from .outcome import RigFault, RigResult, SafeState, SignalQualityError
from .settings import Devices, RigSettings

__all__ = ["PHASES", "run_rig"]

#: Phases of one iteration, in order.
PHASES = ("stop", "acquire", "process", "start", "move")


@dataclass
class _Trial:
    poses: list = field(default_factory=list)
    estimates: list = field(default_factory=list)
    commands: list = field(default_factory=list)
    clearance: list = field(default_factory=list)
    images: list = field(default_factory=list)
    collided: bool = False


class _Runner:
    def __init__(self, assembly: Assembly, devices: Devices, chain: SignalChain,
                 calibration: Calibration, settings: RigSettings, log: RunLog,
                 watchdog: Watchdog) -> None:
        self.assembly = assembly
        self.devices = devices
        self.chain = chain
        self.calibration = calibration
        self.settings = settings
        self.log = log
        self.watchdog = watchdog
        self.clock = devices.clock
        self.speed = assembly.vehicle.speed
        self.timing: dict[str, list[float]] = {name: [] for name in (*PHASES, "iteration")}
        self.trials: list[_Trial] = []
        self.iterations = 0
        self.example: dict = {}
        self.per_iteration: list[dict] = []
        self.where = "start"
        self.stage_yaw: float | None = None

    # --- device calls ---------------------------------------------------------------------

    def _relay(self, on: bool) -> None:
        relay = self.devices.relay
        action = "motors on" if on else "motors off"
        self.watchdog.call("relay", action, relay.motors_on if on else relay.motors_off,
                           timeout=self.settings.relay_timeout,
                           check="the relay board and its link")

    def _acquire(self) -> np.ndarray:
        daq = self.devices.daq
        timeout = daq.settings.duration + self.settings.acquire_margin + daq.settings.timeout
        return self.watchdog.call("daq", "acquire", daq.acquire, timeout=timeout,
                                  check="the DAQ board, its cable and driver (NI MAX)")

    def _move(self, target_stage: np.ndarray, feed: float, what: str) -> np.ndarray:
        """Move and read back; returns the reported stage position."""
        s = self.settings
        stage = self.devices.stage
        current = self._stage_position(peek=True)
        path = float(np.hypot(*(target_stage[:2] - current[:2]))) if current is not None else 0.0
        planned = path / feed + abs(target_stage[2] - (current[2] if current is not None
                                                       else target_stage[2])) / (math.pi / 2)
        timeout = s.move_factor * planned + s.move_margin
        self.watchdog.call("stage", what, stage.move_to, *target_stage, feed, timeout=timeout,
                           check="the gantry, its controller and the serial link")
        reported = self._stage_position()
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

    def _stage_position(self, peek: bool = False) -> np.ndarray | None:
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

    # --- the sequence ---------------------------------------------------------------------

    def run(self, initial_poses: np.ndarray) -> None:
        s = self.settings
        self.where = "start"
        if s.home_on_start:
            self._relay(True)
            self.watchdog.call("stage", "home", self.devices.stage.home,
                               timeout=s.home_timeout, check="the limit switches and homing")
        for index, start in enumerate(initial_poses):
            self._trial(index, np.asarray(start, dtype=float))

    def _clearance(self, pose: np.ndarray) -> float:
        model, sensor = self.assembly.model, self.assembly.sensor
        return float(np.asarray(model.clearance(pose[None], sensor.radius))[0])

    def _trial(self, index: int, start: np.ndarray) -> None:
        s, a = self.settings, self.assembly
        trial = _Trial()
        self.trials.append(trial)
        self.where = f"trial {index}, move to the start pose"
        target = s.frame.to_stage(start, self.stage_yaw)
        s.workspace.check(target, "move to the start pose")
        self.log.write("trial", t=self.clock.now(), trial=index, initial_pose=start)
        self._relay(True)
        reported = self._move(target, s.travel_feed, "move to the start pose")
        pose = s.frame.to_world(reported)
        commanded = start
        integral = 0.0
        dt = s.control_period
        for k in range(s.steps + 1):
            self.where = f"trial {index}, iteration {k}"
            gap = self._clearance(pose)
            if gap <= 0.0:
                trial.collided = True
                self._relay(False)
                self.log.write("collision", t=self.clock.now(), trial=index, k=k, pose=pose,
                               clearance=gap)
                break
            timing: dict[str, float] = {}
            t_begin = self.clock.now()
            self.where = f"trial {index}, iteration {k}, stop motors"
            self._relay(False)
            timing["stop"] = self.clock.now() - t_begin
            self.where = f"trial {index}, iteration {k}, acquire"
            t0 = self.clock.now()
            samples = self._acquire()
            timing["acquire"] = self.clock.now() - t0
            self.where = f"trial {index}, iteration {k}, process"
            wall = time.perf_counter()
            reading = self.chain.process(samples, self.calibration)
            estimate = a.estimator(reading.image[None, :])[0]
            command = float(a.vehicle.limit(a.controller.command(estimate[None, :],
                                                                 np.array([integral])))[0])
            integral += float(estimate[0]) * dt
            last = k == s.steps
            target_world = None if last else a.vehicle.step(pose, np.asarray(command), dt)
            elapsed = time.perf_counter() - wall
            self.clock.account(elapsed)
            timing["process"] = elapsed
            if not self.example:
                self.example = {"samples": samples, "sample_rate": self.chain.sample_rate,
                                "reading": reading, "time_offsets": self.chain.time_offsets}
            trial.poses.append(pose)
            trial.estimates.append(estimate)
            trial.commands.append(command)
            trial.clearance.append(gap)
            trial.images.append(reading.image)
            if s.on_flag == "fault" and reading.quality.any:
                raise SignalQualityError(
                    f"quality flags raised: {reading.quality.as_dict()}", device="daq",
                    check="electrodes and cables of the flagged channels; the motors must be "
                    "off while reading",
                )
            reached = None
            if not last:
                target_stage = s.frame.to_stage(target_world, self.stage_yaw)
                self.where = f"trial {index}, iteration {k}, workspace check"
                s.workspace.check(target_stage)
                self.where = f"trial {index}, iteration {k}, start motors"
                t0 = self.clock.now()
                self._relay(True)
                timing["start"] = self.clock.now() - t0
                self.where = f"trial {index}, iteration {k}, move"
                t0 = self.clock.now()
                reached = s.frame.to_world(self._move(target_stage, self.speed, "move"))
                timing["move"] = self.clock.now() - t0
            timing["iteration"] = self.clock.now() - t_begin
            for name, value in timing.items():
                self.timing[name].append(value)
            self.per_iteration.append(timing)
            self._log_iteration(index, k, commanded, pose, reading, estimate, command,
                                target_world, reached, gap, timing)
            self.iterations += 1
            if reached is not None:
                pose, commanded = reached, target_world
        self.where = f"trial {index}, end"
        self._relay(False)
        self.log.write("trial-end", t=self.clock.now(), trial=index, collided=trial.collided,
                       samples=len(trial.poses))

    def _log_iteration(self, trial: int, k: int, commanded, pose, reading: Reading, estimate,
                       command, target, reached, gap, timing) -> None:
        self.log.write(
            "iteration", t=self.clock.now(), trial=trial, k=k,
            time=k * self.settings.control_period,
            pose_commanded=commanded, pose=pose, amplitudes=reading.rms, image=reading.image,
            estimate=estimate, command=command, target=target, reached=reached, clearance=gap,
            timing=timing, flags=reading.quality.as_dict(),
            residual=reading.fit.residual_rms, frequency=reading.fit.frequency,
        )

    # --- results --------------------------------------------------------------------------

    def result(self) -> RigResult:
        m = self.assembly.sensor.receptors
        samples = self.settings.steps + 1
        n = max(1, len(self.trials))
        poses = np.full((samples, n, 3), np.nan)
        estimates = np.full((samples, n, 2), np.nan)
        commands = np.full((samples, n), np.nan)
        clearance = np.full((samples, n), np.nan)
        images = np.full((samples, n, m), np.nan)
        collided = np.zeros(n, dtype=bool)
        for i, trial in enumerate(self.trials):
            count = len(trial.poses)
            if count:
                poses[:count, i] = trial.poses
                estimates[:count, i] = trial.estimates
                commands[:count, i] = trial.commands
                clearance[:count, i] = trial.clearance
                images[:count, i] = trial.images
            collided[i] = trial.collided
        trajectories = Trajectories(
            time=self.settings.control_period * np.arange(samples), poses=poses,
            states=self.assembly.reference.states(poses), estimates=estimates,
            commands=commands, clearance=clearance, images=images, collided=collided,
        )
        return RigResult(trajectories=trajectories, timing=self.timing,
                         iterations=self.iterations, example=self.example,
                         per_iteration=self.per_iteration)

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


def run_rig(assembly: Assembly, devices: Devices, chain: SignalChain, calibration: Calibration,
            settings: RigSettings, log: RunLog, initial_poses: Sequence[Any]) -> RigResult:
    """Run the operation sequence for each initial pose (one trial each).

    Parameters
    ----------
    assembly : Assembly
        The scenario's navigation objects (estimator, controller, vehicle, reference, model).
    devices : Devices
    chain : SignalChain
    calibration : Calibration
        Nominal readings for ``Φ = V_pert − V_nom``.
    settings : RigSettings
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
    runner = _Runner(assembly, devices, chain, calibration, settings, log, watchdog)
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
                  traceback=None if isinstance(error, (HardwareError, KeyboardInterrupt))
                  else "".join(traceback.format_exception(error)))
        raise fault from error
    finally:
        watchdog.close()
    return runner.result()
