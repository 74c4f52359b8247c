"""GRBL (v1.1) motion controllers over a serial link.

The protocol (GRBL 1.1 interface):

* **send–response**: the host sends one G-code or ``$`` line (``\\n`` terminated) and waits for
  ``ok`` or ``error:N`` before sending the next; ``ALARM:N`` may arrive at any time (motion is
  halted, G-code locked until ``$H`` or ``$X``); ``[MSG:…]`` lines are informational.
* **real-time bytes** (no newline, acted on at once): ``?`` status report, ``!`` feed hold
  (decelerates and keeps the position), ``~`` resume, ``0x18`` (Ctrl-X) soft reset (answered by
  the ``Grbl 1.1x ['$' for help]`` banner; during motion it raises ``ALARM:3``).
* **status report**: ``<State|MPos:x,y,z,a|FS:f,s|WCO:…>`` (``WPos`` instead of ``MPos`` with
  ``$10=0``; ``WCO`` every few reports), positions in mm and, on rotary axes, degrees.

Units: metres, radians and m/s at the API; millimetres, degrees and (inverse-time) feeds in
G-code. Moves are sent as ``G90 G21 G93 G1 X… Y… A… F…``: absolute, mm, **inverse-time feed**
(``F`` = 1/minutes for the move) so that the XY path runs at the requested feed while the yaw
turns in the same time (with ``G94`` a rotary axis' degrees would count as millimetres of path).
The yaw rides on a rotary axis, ``A`` by default (grblHAL and 4-axis GRBL builds); name another
letter with ``yaw_axis`` (``"Z"`` drives the yaw stepper from the Z channel of a stock 3-axis
GRBL, the rig's unused Z, §5.1.2). ``axes`` gives the order of the axes in status reports.

After a move is accepted (``ok`` means *queued*), the stage polls ``?`` until ``Idle`` and
compares the reported position with the target.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._validation import check_nonnegative, check_positive
from ...errors import (
    ParameterError,
    ProtocolError,
    StageAlarm,
    StageError,
    TargetNotReachedError,
)
from .._serial import LineLink, open_port
from .base import StageState, check_move

__all__ = ["ALARMS", "ERRORS", "GrblStage", "StatusReport", "parse_status"]

logger = logging.getLogger(__name__)

_LINK_CHECK = ("the USB/serial cable and power of the motion controller; the port name "
               "(ls /dev/serial/by-id)")

#: GRBL 1.1 alarm codes.
ALARMS = {
    1: "hard limit triggered (position likely lost; re-home)",
    2: "soft limit: the motion target exceeds the machine travel (position kept)",
    3: "reset while in motion (position likely lost; re-home)",
    4: "probe fail: probe not in the expected initial state",
    5: "probe fail: probe did not contact within the travel",
    6: "homing fail: the homing cycle was reset",
    7: "homing fail: the safety door opened during homing",
    8: "homing fail: pull-off did not clear the limit switch",
    9: "homing fail: no limit switch found within the search distance",
}

#: GRBL 1.1 error codes (the ones a host sending plain G1 moves can meet, and a few more).
ERRORS = {
    1: "G-code words consist of a letter and a value; letter not found",
    2: "bad number format",
    3: "'$' command not recognised",
    4: "negative value for a positive parameter",
    5: "homing is not enabled ($22)",
    8: "'$' command only valid when idle",
    9: "G-code locked out during alarm or jog state",
    10: "soft limits need homing enabled",
    11: "line too long",
    15: "jog target exceeds machine travel",
    20: "unsupported or invalid G-code command",
    21: "more than one command of a modal group in the block",
    22: "feed rate not set",
    24: "two commands in the block need axis words",
    25: "a G-code word is repeated in the block",
    26: "no axis words where a motion command needs them",
    33: "invalid motion target",
}

_STATES = {"Idle", "Run", "Hold", "Jog", "Alarm", "Door", "Check", "Home", "Sleep", "Tool"}


@dataclass(frozen=True)
class StatusReport:
    """A parsed ``<…>`` status report.

    Attributes
    ----------
    state : str
        Machine state word (``Idle``, ``Run``, ``Hold`` …); the sub-state (``Hold:0``) is in
        ``substate``.
    substate : str
    machine : ndarray or None
        ``MPos`` (mm / degrees per axis) if reported.
    work : ndarray or None
        ``WPos`` if reported.
    offset : ndarray or None
        ``WCO`` if reported.
    raw : str
    """

    state: str
    substate: str
    machine: np.ndarray | None
    work: np.ndarray | None
    offset: np.ndarray | None
    raw: str


def _numbers(text: str, count: int, field: str, raw: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ProtocolError(f"bad {field} in status report {raw!r}", device="stage") from None
    if values.size < count or not np.all(np.isfinite(values)):
        raise ProtocolError(
            f"{field} in status report {raw!r} has {values.size} axes, expected {count}",
            device="stage", check="the 'axes' setting (order of axes in the status report)",
        )
    return values[:count]


def parse_status(line: str, axes: int) -> StatusReport:
    """Parse a GRBL 1.1 status report line (with its chevrons).

    Raises
    ------
    ProtocolError
        Not a GRBL 1.1 status report, or fewer position values than ``axes``.
    """
    if not (line.startswith("<") and line.endswith(">")):
        raise ProtocolError(f"not a status report: {line!r}", device="stage")
    fields = line[1:-1].split("|")
    state, _, substate = fields[0].partition(":")
    if state not in _STATES:
        raise ProtocolError(
            f"unknown machine state {state!r} in {line!r}", device="stage",
            check="GRBL 1.1 or later is required (0.9 reports use commas, not '|')",
        )
    values: dict[str, np.ndarray] = {}
    for item in fields[1:]:
        key, sep, text = item.partition(":")
        if sep and key in ("MPos", "WPos", "WCO"):
            values[key] = _numbers(text, axes, key, line)
    if "MPos" not in values and "WPos" not in values:
        raise ProtocolError(f"status report without a position: {line!r}", device="stage")
    return StatusReport(state, substate, values.get("MPos"), values.get("WPos"),
                        values.get("WCO"), line)


class GrblStage:
    """A GRBL-controlled X-Y-yaw gantry.

    Parameters
    ----------
    port : str or serial-like
        Any pyserial URL or device path (``/dev/ttyACM0``, ``COM4``, ``socket://…``), or an
        open serial-like object.
    baudrate : int, default 115200
    yaw_axis : str, default "A"
        The axis letter carrying the yaw (degrees in G-code).
    axes : str, default "XYZA"
        Axis letters in the order of the status report's positions.
    reply_timeout : float, default 2
        Seconds to wait for ``ok``/``error`` after a line.
    home_timeout : float, default 120
        Seconds the homing cycle may take.
    poll_interval : float, default 0.05
        Seconds between ``?`` polls while moving (GRBL suggests ≤ 5–10 Hz for GUIs; a
        move-and-wait host may poll faster).
    position_tolerance : float, default 1e-4
        Largest distance (m) between the target and the idle position.
    yaw_tolerance : float, default 1e-3
        Largest yaw difference, rad.
    max_yaw_rate : float, default π/2
        Fastest yaw rate (rad/s) used to time pure rotations and cap rotation-heavy moves.
    startup_delay : float, default 2
        Seconds to wait after waking the controller (opening the port resets most Arduinos).
    move_timeout_factor, move_timeout_margin : float, default 3, 2
        A move must be idle within ``factor × planned duration + margin`` seconds.
    start_grace : float, default 0.2
        Seconds after ``ok`` during which an ``Idle`` report away from the target is taken to
        predate the motion (GRBL starts the cycle just after planning) and polled again.

    Notes
    -----
    Every exchange holds a lock, so calls from several threads are serialised; :meth:`stop`
    (feed hold) only writes one real-time byte under a separate write lock and may be called
    while another thread waits inside :meth:`move_to`, which then raises :class:`StageError`.
    """

    def __init__(self, port: Any, baudrate: int = 115200, *, yaw_axis: str = "A",
                 axes: str = "XYZA", reply_timeout: float = 2.0, home_timeout: float = 120.0,
                 poll_interval: float = 0.05, position_tolerance: float = 1e-4,
                 yaw_tolerance: float = 1e-3, max_yaw_rate: float = math.pi / 2,
                 startup_delay: float = 2.0, move_timeout_factor: float = 3.0,
                 move_timeout_margin: float = 2.0, start_grace: float = 0.2) -> None:
        axes = axes.upper()
        yaw_axis = yaw_axis.upper()
        if len(set(axes)) != len(axes) or not {"X", "Y"} <= set(axes):
            raise ParameterError("axes", axes, "must list distinct axis letters including X, Y")
        if yaw_axis not in axes or yaw_axis in "XY":
            raise ParameterError("yaw_axis", yaw_axis, f"must be one of {axes} other than X, Y")
        self.port_name = port if isinstance(port, str) else type(port).__name__
        self.yaw_axis = yaw_axis
        self.axes = axes
        self._index = (axes.index("X"), axes.index("Y"), axes.index(yaw_axis))
        self.reply_timeout = check_positive("reply_timeout", reply_timeout)
        self.home_timeout = check_positive("home_timeout", home_timeout)
        self.poll_interval = check_positive("poll_interval", poll_interval)
        self.position_tolerance = check_positive("position_tolerance", position_tolerance)
        self.yaw_tolerance = check_positive("yaw_tolerance", yaw_tolerance)
        self.max_yaw_rate = check_positive("max_yaw_rate", max_yaw_rate)
        self.move_timeout_factor = check_positive("move_timeout_factor", move_timeout_factor)
        self.move_timeout_margin = check_positive("move_timeout_margin", move_timeout_margin)
        self.start_grace = check_nonnegative("start_grace", start_grace)
        self._link = LineLink(open_port(port, baudrate, device="stage", check=_LINK_CHECK),
                              "stage", _LINK_CHECK)
        self._lock = threading.RLock()
        self._write_lock = threading.Lock()
        self._offset = np.zeros(len(axes))
        self._last: np.ndarray | None = None
        self._held = threading.Event()
        self.last_status: StatusReport | None = None
        try:
            self._wake(startup_delay)
        except BaseException:
            self._link.close()
            raise

    # --- low level ------------------------------------------------------------------------

    def _write(self, data: bytes) -> None:
        with self._write_lock:
            self._link.write(data)

    def _wake(self, delay: float) -> None:
        logger.info("stage: waking GRBL on %s", self.port_name)
        self._write(b"\r\n\r\n")
        time.sleep(delay)
        # drain the answers to the wake-up (two oks, or a banner after a reset) until the line
        # is quiet, so that no stale 'ok' can later pass for the answer to a move
        deadline = time.monotonic() + self.reply_timeout
        while time.monotonic() < deadline:
            line = self._link.readline(0.1)
            if line is None:
                break
            logger.info("stage: on wake-up: %r", line)
        self.status()

    def _alarm(self, line: str) -> StageAlarm:
        code = _code(line)
        text = ALARMS.get(code, "unknown alarm") if code is not None else line
        return StageAlarm(f"GRBL alarm {code}: {text}", code=code,
                          check="the limit switches and the carriage's path; clear with $H "
                          "(home) or $X (unlock) once it is safe")

    def _handle_push(self, line: str) -> None:
        """Lines that may arrive at any time."""
        if line.startswith("ALARM:"):
            raise self._alarm(line)
        if line.startswith("Grbl "):
            raise StageError(f"the controller reset unexpectedly ({line!r})",
                             check="the controller's power supply and USB cable (brown-out)")
        if line.startswith("<"):
            self._remember(parse_status(line, len(self.axes)))
            return
        if line.startswith("[") or line == "":
            logger.info("stage: message %s", line)
            return
        raise ProtocolError(f"unexpected reply {line!r}", device="stage",
                            check="that the port is a GRBL 1.1 controller")

    def command(self, line: str, timeout: float | None = None) -> None:
        """Send one line and wait for ``ok``; ``error:N`` raises :class:`StageError`."""
        with self._lock:
            logger.info("stage: send %s", line)
            self._write(line.encode("ascii") + b"\n")
            deadline = time.monotonic() + (timeout or self.reply_timeout)
            while True:
                remaining = deadline - time.monotonic()
                reply = self._link.readline(max(remaining, 0.0))
                if reply is None:
                    raise self._link._lost(f"no reply to {line!r} within "
                                           f"{timeout or self.reply_timeout:g} s")
                if reply == "ok":
                    return
                if reply.startswith("error:"):
                    code = _code(reply)
                    raise StageError(
                        f"GRBL rejected {line!r}: error {code} "
                        f"({ERRORS.get(code, 'see the GRBL error codes')})" if code is not None
                        else f"GRBL rejected {line!r}: {reply}", code=code,
                        check="the G-code and the controller state (alarm? home first)",
                    )
                self._handle_push(reply)

    def _remember(self, report: StatusReport) -> None:
        if report.offset is not None:
            self._offset = report.offset
        work = report.work if report.work is not None else report.machine - self._offset
        ix, iy, iyaw = self._index
        self._last = np.array([work[ix] / 1000.0, work[iy] / 1000.0, math.radians(work[iyaw])])
        self.last_status = report

    def status(self) -> StatusReport:
        """Send ``?`` and return the parsed report."""
        with self._lock:
            self._write(b"?")
            deadline = time.monotonic() + self.reply_timeout
            while True:
                reply = self._link.readline(max(deadline - time.monotonic(), 0.0))
                if reply is None:
                    raise self._link._lost(f"no status report within {self.reply_timeout:g} s")
                if reply.startswith("<"):
                    report = parse_status(reply, len(self.axes))
                    self._remember(report)
                    return report
                if reply == "ok":  # a late ok of an earlier line: harmless
                    continue
                self._handle_push(reply)

    # --- the Stage protocol ---------------------------------------------------------------

    def position(self) -> np.ndarray:
        self.status()
        assert self._last is not None
        return self._last.copy()

    @property
    def last_position(self) -> np.ndarray | None:
        """The position of the latest status report (no I/O), or None."""
        return None if self._last is None else self._last.copy()

    def state(self) -> str:
        return self.status().state

    def home(self) -> None:
        """``$H``: run the homing cycle (needs ``$22=1``); returns idle at home."""
        self._held.clear()
        self.command("$H", timeout=self.home_timeout)
        self._wait_idle(time.monotonic() + self.reply_timeout + self.poll_interval)

    def unlock(self) -> None:
        """``$X``: clear an alarm lock without homing (only once the cause is understood)."""
        self.command("$X")

    def planned_duration(self, target: np.ndarray, feed: float) -> float:
        """Duration of the move at ``feed``: XY path / feed, at least yaw / max_yaw_rate, s."""
        current = self._last if self._last is not None else self.position()
        path = float(np.hypot(*(target[:2] - current[:2])))
        turn = abs(float(target[2] - current[2]))
        return max(path / feed, turn / self.max_yaw_rate, 1e-3)

    def move_line(self, target: np.ndarray, duration: float) -> str:
        """The G-code block of a move to ``target`` (m, m, rad) lasting ``duration`` s."""
        x, y, yaw = target
        return (f"G90 G21 G93 G1 X{1000.0 * x:.3f} Y{1000.0 * y:.3f} "
                f"{self.yaw_axis}{math.degrees(yaw):.3f} F{60.0 / duration:.4f}")

    def move_to(self, x: float, y: float, yaw: float, feed: float) -> None:
        target, feed = check_move(x, y, yaw, feed)
        with self._lock:
            self._held.clear()
            duration = self.planned_duration(target, feed)
            self.command(self.move_line(target, duration))
            accepted = time.monotonic()
            deadline = accepted + self.move_timeout_factor * duration + self.move_timeout_margin
            while True:
                report = self._wait_idle(deadline)
                assert self._last is not None
                error = float(np.hypot(*(self._last[:2] - target[:2])))
                turn = abs(float(self._last[2] - target[2]))
                reached = error <= self.position_tolerance and turn <= self.yaw_tolerance
                # GRBL answers 'ok' once the block is planned; the cycle starts a moment later,
                # so an Idle report right after it may predate the motion: look again briefly
                if reached or time.monotonic() - accepted > self.start_grace:
                    break
                time.sleep(self.poll_interval)
            if not reached:
                raise TargetNotReachedError(
                    f"the stage is idle at {self._last.tolist()} (m, m, rad), "
                    f"{1000 * error:.3f} mm and {math.degrees(turn):.3f}° from the target "
                    f"{target.tolist()} ({report.raw})", device="stage",
                    check="steps lost (motor current, belts, couplings), obstructions, the "
                    "steps/mm settings ($100–$103)",
                )

    def _wait_idle(self, deadline: float) -> StatusReport:
        while True:
            report = self.status()
            if report.state == StageState.IDLE:
                return report
            if report.state == StageState.ALARM:
                raise StageAlarm("the controller is in alarm state", code=None,
                                 check="the limit switches; clear with $H or $X once safe")
            if report.state in (StageState.HOLD, "Door") or self._held.is_set():
                raise StageError(f"motion halted by feed hold ({report.raw})",
                                 check="why the hold was requested; resume with ~ once safe")
            if time.monotonic() >= deadline:
                raise TargetNotReachedError(
                    f"the stage was still '{report.state}' at the deadline ({report.raw})",
                    device="stage", check="the feed and acceleration settings ($110–$123) "
                    "and obstructions",
                )
            time.sleep(self.poll_interval)

    def stop(self) -> None:
        """Feed hold (``!``): decelerate to a stop keeping the position; thread-safe."""
        logger.warning("stage: feed hold")
        self._held.set()
        self._write(b"!")

    def resume(self) -> None:
        """Cycle start (``~``): resume after a feed hold."""
        logger.info("stage: resume")
        self._held.clear()
        self._write(b"~")

    def reset(self, timeout: float | None = None) -> None:
        """Soft reset (Ctrl-X); waits for the banner. During motion GRBL raises ALARM:3."""
        with self._lock:
            logger.warning("stage: soft reset")
            self._write(b"\x18")
            deadline = time.monotonic() + (timeout or self.reply_timeout)
            alarm = None
            while True:
                line = self._link.readline(max(deadline - time.monotonic(), 0.0))
                if line is None:
                    raise self._link._lost("no banner after a soft reset")
                if line.startswith("Grbl "):
                    break
                if line.startswith("ALARM:"):
                    alarm = self._alarm(line)
            self._held.clear()
            if alarm is not None:
                raise alarm

    def describe(self) -> dict:
        return {"driver": "grbl", "port": self.port_name, "yaw_axis": self.yaw_axis,
                "axes": self.axes}

    def close(self) -> None:
        logger.info("stage: closing %s", self.port_name)
        self._link.close()


def _code(line: str) -> int | None:
    try:
        return int(line.split(":", 1)[1])
    except (IndexError, ValueError):
        return None
