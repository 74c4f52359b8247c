r"""GRBL (v1.1) motion controllers over a serial link.

The protocol (GRBL 1.1 interface):

* **send–response**: the host sends one G-code or ``$`` line (``\n`` terminated) and waits for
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
The axes are read from the first status report (``axes = "auto"``): GRBL reports its axes in
the fixed order X Y Z A B C, so three positions are ``XYZ`` (a stock GRBL 1.1 board) and four
``XYZA``. The yaw (``yaw_axis = "auto"``) rides on ``A`` where there is one (4-axis GRBL builds,
grblHAL) and on ``Z`` on a 3-axis board (the Z channel drives the yaw stepper, the rig's unused
Z, §5.1.2); name the letters to override either. When a named setting and the board disagree,
the error says what to set.

Status reports are read defensively: serial lines beside stepper drivers garble bytes. A reply
to ``?`` that does not parse (or a line whose end was lost) is logged with its raw bytes and
``?`` is sent again; the stage faults only after ``max_unreadable`` unreadable replies in a row
(:class:`~electrolocation.errors.ProtocolError`, naming the last one) or when no readable report
arrives within ``reply_timeout`` (:class:`~electrolocation.errors.ProtocolError` if replies came
but none parsed, :class:`~electrolocation.errors.LinkLostError` if nothing came at all). A
garbled report that still parses (a digit turned into another) cannot be detected, since GRBL
sends no checksum; a move is declared short of its target only after two consecutive idle
reports agree.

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

from ..._validation import check_int_at_least, check_nonnegative, check_positive
from ...errors import (
    ParameterError,
    ProtocolError,
    StageAlarm,
    StageError,
    TargetNotReachedError,
)
from .._serial import LineLink, decode_line, open_port
from .base import StageState, check_move

__all__ = ["ALARMS", "AXIS_ORDER", "ERRORS", "GrblStage", "StatusReport", "parse_status"]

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

#: The order in which GRBL (X Y Z A B C) and grblHAL (… U V W) report their axes.
AXIS_ORDER = "XYZABCUVW"

_GARBLE_CHECK = ("the serial cable (shielded, short, routed away from the stepper drivers and "
                 "motor leads), its ground, and the baud rate")


@dataclass(frozen=True)
class StatusReport:
    """A parsed ``<…>`` status report.

    Parameters
    ----------
    state : str
        Machine state word (``Idle``, ``Run``, ``Hold`` …); the sub-state (``Hold:0``) is in
        ``substate``.
    substate : str
        The sub-state after the colon (``"0"`` of ``Hold:0``), ``""`` if none.
    machine : ndarray or None
        ``MPos`` (mm / degrees per axis) if reported.
    work : ndarray or None
        ``WPos`` (mm / degrees per axis) if reported.
    offset : ndarray or None
        ``WCO``, the work coordinate offset (mm / degrees per axis), if reported.
    raw : str
        The report line as received, chevrons included.
    """

    state: str
    substate: str
    machine: np.ndarray | None
    work: np.ndarray | None
    offset: np.ndarray | None
    raw: str


def _numbers(text: str, count: int | None, field: str, raw: str) -> np.ndarray:
    try:
        values = np.array([float(v) for v in text.split(",")])
    except ValueError:
        raise ProtocolError(f"bad {field} in status report {raw!r}", device="stage") from None
    if not np.all(np.isfinite(values)):
        raise ProtocolError(f"bad {field} in status report {raw!r}", device="stage")
    if count is not None and values.size < count:
        raise ProtocolError(
            f"{field} in status report {raw!r} has {values.size} axes, expected {count}",
            device="stage", check="the 'axes' setting (order of axes in the status report)",
        )
    return values if count is None else values[:count]


def parse_status(line: str, axes: int | None = None) -> StatusReport:
    """Parse a GRBL 1.1 status report line (with its chevrons).

    Parameters
    ----------
    line : str
        The report, e.g. ``"<Idle|MPos:0.000,0.000,0.000|FS:0,0>"``.
    axes : int, optional
        Number of position values to keep (more are ignored; fewer raise). By default all,
        and ``MPos``/``WPos`` and ``WCO`` must then have as many values as each other.

    Returns
    -------
    StatusReport
        The parsed report.

    Raises
    ------
    ProtocolError
        Not a GRBL 1.1 status report, a position that does not parse, or fewer position values
        than ``axes``.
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
    if len({array.size for array in values.values()}) > 1:
        sizes = ", ".join(f"{key} {array.size}" for key, array in values.items())
        raise ProtocolError(f"axis counts differ in status report {line!r} ({sizes})",
                            device="stage")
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
        Serial baud rate (GRBL 1.1: 115200).
    yaw_axis : str, default "auto"
        The axis letter carrying the yaw (degrees in G-code); ``"auto"``: ``A`` where the board
        has one, else ``Z``.
    axes : str, default "auto"
        Axis letters in the order of the status report's positions; ``"auto"``: read from the
        first status report (3 values ``XYZ``, 4 ``XYZA`` …, GRBL's fixed order).
    reply_timeout : float, default 2
        Seconds to wait for ``ok``/``error`` after a line, and for a readable status report
        after ``?``.
    max_unreadable : int, default 5
        Unreadable status reports in a row (each logged and polled again) after which the
        stage faults with :class:`~electrolocation.errors.ProtocolError`.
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

    Attributes
    ----------
    axes, yaw_axis : str
        The axis letters in use, resolved from the first status report when ``"auto"``.

    Raises
    ------
    ProtocolError
        The configured ``axes`` or ``yaw_axis`` do not match the axes the board reports (the
        message says what to set), or no status report parses at connection.
    LinkLostError
        The port cannot be opened or the controller does not answer.

    Notes
    -----
    Every exchange holds a lock, so calls from several threads are serialised; :meth:`stop`
    (feed hold) only writes one real-time byte under a separate write lock and may be called
    while another thread waits inside :meth:`move_to`, which then raises :class:`StageError`.
    """

    def __init__(self, port: Any, baudrate: int = 115200, *, yaw_axis: str = "auto",
                 axes: str = "auto", reply_timeout: float = 2.0, home_timeout: float = 120.0,
                 poll_interval: float = 0.05, position_tolerance: float = 1e-4,
                 yaw_tolerance: float = 1e-3, max_yaw_rate: float = math.pi / 2,
                 startup_delay: float = 2.0, move_timeout_factor: float = 3.0,
                 move_timeout_margin: float = 2.0, start_grace: float = 0.2,
                 max_unreadable: int = 5) -> None:
        self._axes_setting, self._yaw_setting = _check_axes(axes, yaw_axis)
        self.port_name = port if isinstance(port, str) else type(port).__name__
        # until the first status report: the settings (resolved in _resolve_axes)
        self.axes = "" if self._axes_setting == "auto" else self._axes_setting
        self.yaw_axis = "" if self._yaw_setting == "auto" else self._yaw_setting
        self._index = (0, 1, 2)
        self._resolved = False
        self.max_unreadable = check_int_at_least("max_unreadable", max_unreadable, 1)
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
        self._offset: np.ndarray | None = None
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
        if line.startswith("<"):  # a late report: useful if it parses, harmless if not
            try:
                self._remember(self._parse(line))
            except ProtocolError as error:
                logger.warning("stage: ignoring an unreadable status report %r (%s)",
                               line.encode("utf-8", "replace"), error.message)
            return
        if line.startswith("[") or line == "":
            logger.info("stage: message %s", line)
            return
        raise ProtocolError(f"unexpected reply {line!r}", device="stage",
                            check="that the port is a GRBL 1.1 controller")

    def command(self, line: str, timeout: float | None = None) -> None:
        """Send one line and wait for ``ok``; ``error:N`` raises :class:`StageError`.

        Parameters
        ----------
        line : str
            A G-code or ``$`` line, without its newline.
        timeout : float, optional
            Seconds to wait for the answer (default ``reply_timeout``).
        """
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

    def _resolve_axes(self, count: int, raw: str) -> None:
        """Fix the axis letters from the first readable report (see :func:`_match_axes`)."""
        self.axes, self.yaw_axis = _match_axes(count, self._axes_setting, self._yaw_setting,
                                               raw)
        self._index = (self.axes.index("X"), self.axes.index("Y"),
                       self.axes.index(self.yaw_axis))
        self._resolved = True
        logger.info("stage: axes %s, yaw on %s (from %r)", self.axes, self.yaw_axis, raw)

    def _parse(self, line: str) -> StatusReport:
        """Parse a report; the first fixes the axes, later ones must have as many."""
        report = parse_status(line)
        values = report.machine if report.machine is not None else report.work
        assert values is not None
        if not self._resolved:
            self._resolve_axes(values.size, line)
        elif values.size != len(self.axes):
            raise ProtocolError(f"status report {line!r} has {values.size} axes, expected "
                                f"{len(self.axes)} ({self.axes})", device="stage")
        return report

    def _remember(self, report: StatusReport) -> None:
        if report.offset is not None:
            self._offset = report.offset
        if report.work is not None:
            work = report.work
        else:
            assert report.machine is not None
            work = report.machine - (self._offset if self._offset is not None else 0.0)
        ix, iy, iyaw = self._index
        self._last = np.array([work[ix] / 1000.0, work[iy] / 1000.0, math.radians(work[iyaw])])
        self.last_status = report

    def status(self) -> StatusReport:
        """Send ``?`` and return the parsed report, polling again after unreadable replies.

        Returns
        -------
        StatusReport
            The first readable report.

        Raises
        ------
        ProtocolError
            ``max_unreadable`` unreadable replies in a row, replies but none readable within
            ``reply_timeout``, or (first report) axes that do not match the settings.
        LinkLostError
            No reply at all within ``reply_timeout``.
        StageAlarm, StageError
            ``ALARM:N`` or an unexpected reset banner arrived instead.
        """
        with self._lock:
            self._write(b"?")
            deadline = time.monotonic() + self.reply_timeout
            # a line whose end was lost is given up after this much silence
            unfinished_wait = self.reply_timeout / (self.max_unreadable + 1)
            unreadable: list[tuple[bytes, str]] = []
            while True:
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    raise self._no_report(unreadable)
                raw = self._link.readline_raw(min(remaining, unfinished_wait))
                if raw is None:
                    if self._link.pending and time.monotonic() < deadline:
                        self._unreadable(unreadable, self._link.drop_pending(),
                                         "a line without its end")
                    continue
                reply = decode_line(raw)
                if reply == "ok":  # a late ok of an earlier line: harmless
                    continue
                if reply.startswith("<"):
                    try:
                        report = self._parse(reply)
                    except _AxesMismatch:
                        raise
                    except ProtocolError as error:
                        self._unreadable(unreadable, raw, error.message)
                        continue
                    self._remember(report)
                    return report
                if reply.startswith(("ALARM:", "Grbl ", "[")) or reply == "":
                    self._handle_push(reply)
                    continue
                self._unreadable(unreadable, raw, "not a status report")

    def _unreadable(self, seen: list[tuple[bytes, str]], raw: bytes, reason: str) -> None:
        """Log an unreadable reply; fault after ``max_unreadable`` in a row, else poll again."""
        seen.append((raw, reason))
        logger.warning("stage: unreadable status report %r (%s); %d in a row", raw, reason,
                       len(seen))
        if len(seen) >= self.max_unreadable:
            raise ProtocolError(
                f"{len(seen)} status reports in a row were unreadable, the last {raw!r} "
                f"({reason}): the serial link garbles data", device="stage",
                check=_GARBLE_CHECK)
        self._write(b"?")

    def _no_report(self, seen: list[tuple[bytes, str]]) -> Exception:
        if not seen:
            return self._link._lost(f"no status report within {self.reply_timeout:g} s")
        raw, reason = seen[-1]
        return ProtocolError(
            f"no readable status report within {self.reply_timeout:g} s: {len(seen)} "
            f"unreadable, the last {raw!r} ({reason})", device="stage", check=_GARBLE_CHECK)

    # --- the Stage protocol ---------------------------------------------------------------

    def position(self) -> np.ndarray:
        """Poll the controller and return the work position (m, m, rad).

        Returns
        -------
        ndarray
            ``[x, y, yaw]``.
        """
        self.status()
        assert self._last is not None
        return self._last.copy()

    @property
    def last_position(self) -> np.ndarray | None:
        """The position of the latest status report (no I/O), or None."""
        return None if self._last is None else self._last.copy()

    def state(self) -> str:
        """Poll the controller and return its state word (``Idle``, ``Run``, ``Hold`` …).

        Returns
        -------
        str
            The machine state.
        """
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
        """Duration of the move at ``feed``: XY path / feed, at least yaw / max_yaw_rate, s.

        Parameters
        ----------
        target : ndarray
            ``[x, y, yaw]`` in m, m, rad.
        feed : float
            XY feed, m/s.

        Returns
        -------
        float
            Seconds.
        """
        current = self._last if self._last is not None else self.position()
        path = float(np.hypot(*(target[:2] - current[:2])))
        turn = abs(float(target[2] - current[2]))
        return max(path / feed, turn / self.max_yaw_rate, 1e-3)

    def move_line(self, target: np.ndarray, duration: float) -> str:
        """The G-code block of a move to ``target`` (m, m, rad) lasting ``duration`` s.

        Parameters
        ----------
        target : ndarray
            ``[x, y, yaw]`` in m, m, rad.
        duration : float
            Seconds (sent as an inverse-time feed).

        Returns
        -------
        str
            The G-code line.
        """
        x, y, yaw = target
        return (f"G90 G21 G93 G1 X{1000.0 * x:.3f} Y{1000.0 * y:.3f} "
                f"{self.yaw_axis}{math.degrees(yaw):.3f} F{60.0 / duration:.4f}")

    def move_to(self, x: float, y: float, yaw: float, feed: float) -> None:
        """Move to a pose and return once the controller is idle there.

        Parameters
        ----------
        x, y : float
            Target position, m.
        yaw : float
            Target yaw, rad.
        feed : float
            XY feed, m/s.

        Raises
        ------
        TargetNotReachedError
            Idle away from the target (two consecutive reports agreeing), or still moving at
            the deadline.
        StageError, StageAlarm
            Rejected, halted by a feed hold, or an alarm.
        """
        target, feed = check_move(x, y, yaw, feed)
        with self._lock:
            self._held.clear()
            duration = self.planned_duration(target, feed)
            self.command(self.move_line(target, duration))
            accepted = time.monotonic()
            deadline = accepted + self.move_timeout_factor * duration + self.move_timeout_margin
            misses = 0
            while True:
                report = self._wait_idle(deadline)
                assert self._last is not None
                error = float(np.hypot(*(self._last[:2] - target[:2])))
                turn = abs(float(self._last[2] - target[2]))
                reached = error <= self.position_tolerance and turn <= self.yaw_tolerance
                # GRBL answers 'ok' once the block is planned; the cycle starts a moment later,
                # so an Idle report right after it may predate the motion: look again briefly;
                # after that, a second report must agree (a garbled digit is not a lost step)
                if reached:
                    break
                if time.monotonic() - accepted > self.start_grace:
                    misses += 1
                    if misses >= 2:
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
        """Soft reset (Ctrl-X); waits for the banner. During motion GRBL raises ALARM:3.

        Parameters
        ----------
        timeout : float, optional
            Seconds to wait for the banner (default ``reply_timeout``).
        """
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
        """The adapter's settings for run records.

        Returns
        -------
        dict
            Driver, port and the axis letters in use.
        """
        return {"driver": "grbl", "port": self.port_name, "yaw_axis": self.yaw_axis,
                "axes": self.axes}

    def close(self) -> None:
        """Close the serial port (never raises)."""
        logger.info("stage: closing %s", self.port_name)
        self._link.close()


class _AxesMismatch(ProtocolError):
    """The board's axes and the ``axes``/``yaw_axis`` settings disagree (not a garbled line)."""

    kind = "protocol"


def _check_axes(axes: str, yaw_axis: str) -> tuple[str, str]:
    """Validate the axis settings before connecting; ``"auto"`` stays ``"auto"``."""
    if not isinstance(axes, str):
        raise ParameterError("axes", axes, 'must be "auto" or axis letters such as "XYZ"')
    if not isinstance(yaw_axis, str):
        raise ParameterError("yaw_axis", yaw_axis, 'must be "auto" or one axis letter')
    axes = "auto" if axes.strip().lower() == "auto" else axes.strip().upper()
    yaw = "auto" if yaw_axis.strip().lower() == "auto" else yaw_axis.strip().upper()
    if axes != "auto" and (len(set(axes)) != len(axes) or not {"X", "Y"} <= set(axes)
                           or not set(axes) <= set(AXIS_ORDER) or len(axes) < 3):
        raise ParameterError("axes", axes, 'must be "auto" or distinct axis letters of '
                             f"{AXIS_ORDER} including X, Y and a yaw axis")
    if yaw != "auto":
        letters = axes if axes != "auto" else AXIS_ORDER
        if len(yaw) != 1 or yaw not in letters or yaw in "XY":
            raise ParameterError("yaw_axis", yaw,
                                 f'must be "auto" or one of {letters} other than X, Y')
    return axes, yaw


def _default_yaw(axes: str) -> str:
    return "A" if "A" in axes else "Z" if "Z" in axes else next(a for a in axes if a not in "XY")


def _match_axes(count: int, axes: str, yaw: str, raw: str) -> tuple[str, str]:
    """The axis letters for a board reporting ``count`` positions, given the settings.

    Raises
    ------
    _AxesMismatch
        The settings name other axes than the board has; the message says what to set.
    """
    board = AXIS_ORDER[:count]
    if count < 3 or count > len(AXIS_ORDER):
        raise _AxesMismatch(
            f"the controller reports {count} axes in {raw!r}; the stage needs X, Y and a yaw "
            "axis", device="stage", check="that the port is the gantry's motion controller")
    if axes == "auto":
        axes = board
    elif len(axes) != count:
        fix = f'axes = "{board}"'
        if (_default_yaw(axes) if yaw == "auto" else yaw) not in board:
            fix += f' and yaw_axis = "{_default_yaw(board)}"'
        raise _AxesMismatch(
            f"the controller reports {count} axes ({' '.join(board)}) in {raw!r}, but "
            f'axes = "{axes}" names {len(axes)}: set {fix} (GrblStage arguments, or [stage] '
            'in the rig configuration), or leave them "auto"', device="stage",
            check=f"set {fix}, or leave axes and yaw_axis at \"auto\"")
    if yaw == "auto":
        yaw = _default_yaw(axes)
    elif yaw not in axes:
        fix = f'yaw_axis = "{_default_yaw(axes)}"'
        raise _AxesMismatch(
            f'yaw_axis = "{yaw}" but the controller reports {count} axes ({" ".join(axes)}) '
            f"in {raw!r}: set {fix} (GrblStage argument, or [stage] in the rig "
            'configuration), or leave it "auto"', device="stage",
            check=f"set {fix}, or leave yaw_axis at \"auto\"")
    return axes, yaw


def _code(line: str) -> int | None:
    try:
        return int(line.split(":", 1)[1])
    except (IndexError, ValueError):
        return None
