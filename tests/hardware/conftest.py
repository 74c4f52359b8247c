"""Hardware test helpers: opt-in real-hardware tests, protocol peers, transcript replay.

* ``--hardware``: run the tests marked ``hardware`` (they need the real devices named by the
  environment variables ``ELECTROLOCATION_GRBL_PORT``, ``ELECTROLOCATION_RELAY_PORT`` and
  ``ELECTROLOCATION_DAQ_CHANNELS``); without it they are skipped. The option is defined in
  ``tests/conftest.py``, so ``pytest --hardware`` works from the repository root.
* :class:`GrblPeer` / :class:`RelayPeer`: a thread on the master side of a pseudo-terminal that
  implements the documented GRBL 1.1 subset / the relay protocol; the adapters open the slave
  side by its device path, through pyserial, exactly as they would open a USB serial port.
* :class:`ReplaySerial`: replays a recorded transcript (``data/*.txt``) and fails on any byte
  the host sends that the transcript does not expect.
"""

from __future__ import annotations

import codecs
import math
import os
import re
import select
import threading
import time
import types
from pathlib import Path
from unittest.mock import create_autospec

import pytest

DATA = Path(__file__).parent / "data"


class _PtyPeer:
    """A device on the master side of a pty; ``port`` is the slave's path."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        self.port = os.ttyname(self.slave)
        self.received: list[bytes] = []
        self._stop = threading.Event()
        self._closed = False
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._loop, daemon=True)
        self._thread.start()

    def send(self, text: str) -> None:
        with self._lock:
            if not self._closed:
                try:
                    os.write(self.master, text.encode() + b"\r\n")
                except OSError:
                    pass

    def _loop(self) -> None:
        buffer = b""
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self.master], [], [], 0.01)
            except (OSError, ValueError):
                return
            self.tick()
            if not ready:
                continue
            try:
                data = os.read(self.master, 1024)
            except OSError:
                return
            if not data:
                return
            self.received.append(data)
            buffer = self.feed(buffer + data)

    def feed(self, buffer: bytes) -> bytes:  # pragma: no cover - overridden
        return b""

    def tick(self) -> None:
        pass

    def drop_link(self) -> None:
        """Close the master side: the host sees the link die."""
        with self._lock:
            if not self._closed:
                self._closed = True
                os.close(self.master)
        self._stop.set()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1)
        with self._lock:
            if not self._closed:
                self._closed = True
                os.close(self.master)
        try:
            os.close(self.slave)
        except OSError:
            pass


class GrblPeer(_PtyPeer):
    """GRBL 1.1, 4 axes (X Y Z A) or ``axes="XYZ"`` (a stock 3-axis board): ok/error, status
    reports, alarms, ``!``, ``~``, Ctrl-X.

    Motion is simulated in real time at ``speed_up`` × the programmed rate (inverse-time G93
    or G94 feeds). Fault knobs: ``error_on`` (regex → error code), ``alarm_on_move`` (index of
    the move that hits a hard limit half way), ``stall_on_move`` (index of the move that stops
    short), ``drop_on_move`` (index of the move during which the link dies).
    """

    def __init__(self, *, speed_up: float = 50.0, homing: bool = False,
                 axes: str = "XYZA") -> None:
        self.axes = axes
        self.position = [0.0] * len(axes)  # mm, mm, mm, deg
        self.state = "Alarm" if homing else "Idle"
        self.speed_up = speed_up
        self.error_on: dict[str, int] = {}
        self.alarm_on_move: int | None = None
        self.stall_on_move: int | None = None
        self.drop_on_move: int | None = None
        self.moves = 0
        self.lines: list[str] = []
        self._motion: tuple | None = None
        self._hold = False
        super().__init__()

    # motion
    def tick(self) -> None:
        if self._motion is None or self._hold:
            return
        start, target, t0, duration, fault = self._motion
        fraction = min(1.0, (time.monotonic() - t0) / duration) if duration > 0 else 1.0
        if fault == "alarm" and fraction >= 0.5:
            self._set(start, target, 0.5)
            self._motion, self.state = None, "Alarm"
            self.send("ALARM:1")
            return
        if fault == "stall" and fraction >= 0.6:
            self._set(start, target, 0.6)
            self._motion, self.state = None, "Idle"
            return
        if fault == "drop" and fraction >= 0.3:
            self._motion = None
            self.drop_link()
            return
        self._set(start, target, fraction)
        if fraction >= 1.0:
            self._motion, self.state = None, "Idle"

    def _set(self, start, target, fraction) -> None:
        self.position = [a + fraction * (b - a) for a, b in zip(start, target, strict=True)]

    def report(self) -> str:
        state = "Hold:0" if self.state == "Hold" else self.state
        pos = ",".join(f"{v:.3f}" for v in self.position)
        offset = ",".join(["0.000"] * len(self.axes))
        return f"<{state}|MPos:{pos}|FS:0,0|WCO:{offset}>"

    def feed(self, buffer: bytes) -> bytes:
        out = bytearray()
        for byte in buffer:
            char = bytes([byte])
            if char == b"?":
                self.send(self.report())
            elif char == b"!":
                if self.state == "Run":
                    self._hold, self.state = True, "Hold"
            elif char == b"~":
                if self.state == "Hold":
                    self._hold, self.state = False, "Run"
                    _, target, _, duration, fault = self._motion
                    self._motion = (self.position[:], target, time.monotonic(), duration, fault)
            elif char == b"\x18":
                if self.state in ("Run", "Hold"):
                    self._motion, self._hold = None, False
                    self.send("ALARM:3")
                    self.state = "Alarm"
                self.send("")
                self.send("Grbl 1.1h ['$' for help]")
            else:
                out += char
        text = bytes(out)
        while b"\n" in text:
            line, _, text = text.partition(b"\n")
            self.line(line.decode().strip())
        return text

    def line(self, line: str) -> None:
        if not line:
            self.send("ok")
            return
        self.lines.append(line)
        for pattern, code in self.error_on.items():
            if re.search(pattern, line):
                self.send(f"error:{code}")
                return
        if line == "$X":
            self.state = "Idle"
            self.send("[MSG:Caution: Unlocked]")
            self.send("ok")
            return
        if line == "$H":
            self.position = [0.0] * len(self.axes)
            self.state = "Idle"
            self.send("ok")
            return
        if self.state == "Alarm":
            self.send("error:9")
            return
        words = dict(re.findall(r"([A-Z])(-?\d+(?:\.\d*)?)", line.replace(" ", "")))
        if "1" == words.get("G") or " G1 " in f" {line} ":
            target = [float(words.get(axis, current))
                      for axis, current in zip(self.axes, self.position, strict=True)]
            if "F" not in words:
                self.send("error:22")
                return
            feed = float(words["F"])
            if "G93" in line:
                duration = 60.0 / feed
            else:
                distance = math.dist(target[:2], self.position[:2])
                duration = 60.0 * distance / feed
            index = self.moves
            self.moves += 1
            fault = ("alarm" if index == self.alarm_on_move else
                     "stall" if index == self.stall_on_move else
                     "drop" if index == self.drop_on_move else None)
            self._motion = (self.position[:], target, time.monotonic(),
                            duration / self.speed_up, fault)
            self.state = "Run"
            self.send("ok")
            return
        if line.startswith("G") or line.startswith("$"):
            self.send("ok")
            return
        self.send("error:20")


class RelayPeer(_PtyPeer):
    """The relay firmware: PING/ON/OFF/STATE?; opens the relay when the link drops."""

    def __init__(self) -> None:
        self.powered = False
        self.silent = False
        self.refuse = False
        self.commands: list[str] = []
        super().__init__()

    def feed(self, buffer: bytes) -> bytes:
        while b"\n" in buffer:
            line, _, buffer = buffer.partition(b"\n")
            self.command(line.decode().strip())
        return buffer

    def command(self, line: str) -> None:
        self.commands.append(line)
        if self.silent:
            return
        if self.refuse and line in ("ON", "OFF"):
            self.send("NAK relay coil fault")
            return
        if line == "PING":
            self.send("# READY")
            self.send("PONG")
        elif line in ("ON", "OFF"):
            self.powered = line == "ON"
            self.send(f"ACK {line}")
        elif line == "STATE?":
            self.send(f"STATE {'ON' if self.powered else 'OFF'}")
        else:
            self.send(f"NAK unknown command {line!r}")

    def drop_link(self) -> None:
        self.powered = False  # the firmware's link-loss fail-safe
        super().drop_link()


class ReplaySerial:
    """A serial-like object that replays a transcript.

    Transcript lines: ``> TEXT`` the host sends ``TEXT\\n``; ``! TEXT`` the host sends the
    real-time bytes ``TEXT`` (Python escapes: ``\\x18``, ``\\r\\n``) without a newline;
    ``< TEXT`` the device answers ``TEXT\\r\\n``; ``#`` comments.
    """

    def __init__(self, path: Path) -> None:
        self.steps: list[tuple[str, bytes]] = []
        for raw in Path(path).read_text(encoding="utf-8").splitlines():
            if not raw.strip() or raw.startswith("#"):
                continue
            tag, text = raw[0], raw[2:]
            if tag == ">":
                self.steps.append(("send", text.encode() + b"\n"))
            elif tag == "!":
                self.steps.append(("send", codecs.decode(text, "unicode_escape").encode("latin-1")))
            elif tag == "<":
                self.steps.append(("recv", text.encode() + b"\r\n"))
            else:
                raise ValueError(f"bad transcript line {raw!r}")
        self.position = 0
        self.buffer = b""
        self.closed = False

    def _release(self) -> None:
        while self.position < len(self.steps) and self.steps[self.position][0] == "recv":
            self.buffer += self.steps[self.position][1]
            self.position += 1

    def write(self, data: bytes) -> int:
        assert self.position < len(self.steps), f"unexpected write {data!r} past the transcript"
        kind, expected = self.steps[self.position]
        assert kind == "send" and data == expected, (
            f"step {self.position}: host wrote {data!r}, transcript expects {kind} {expected!r}")
        self.position += 1
        self._release()
        return len(data)

    def read_until(self, expected: bytes = b"\n") -> bytes:
        if not self.buffer:
            time.sleep(0.001)
            return b""
        line, sep, rest = self.buffer.partition(expected)
        self.buffer = rest
        return line + sep

    def reset_input_buffer(self) -> None:
        self.buffer = b""

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self.closed = True

    @property
    def finished(self) -> bool:
        return self.position == len(self.steps) and not self.buffer


@pytest.fixture
def hardware_env():
    """Read the environment variable naming a real device; skip the test when it is unset."""

    def get(name: str) -> str:
        value = os.environ.get(name)
        if not value:
            pytest.skip(f"set {name} to the device to test")
        return value

    return get


@pytest.fixture
def grbl_peer():
    peers = []

    def make(**kwargs) -> GrblPeer:
        peer = GrblPeer(**kwargs)
        peers.append(peer)
        return peer

    yield make
    for peer in peers:
        peer.close()


@pytest.fixture
def relay_peer():
    peer = RelayPeer()
    yield peer
    peer.close()


@pytest.fixture
def replay():
    def load(name: str) -> ReplaySerial:
        return ReplaySerial(DATA / name)

    return load


@pytest.fixture
def fake_linuxcnc():
    """A fake ``linuxcnc`` module: (module, state) with the commanded MDI lines."""
    module = types.SimpleNamespace(
        STATE_ON=4, MODE_MDI=3, MODE_MANUAL=1, INTERP_IDLE=1, NML_ERROR=1, OPERATOR_ERROR=11,
    )
    state = {"pos": [0.0] * 9, "mdi": []}

    class Stat:
        task_state, interp_state, inpos, linear_units = 4, 1, True, 1.0
        g5x_offset = g92_offset = (0.0,) * 9

        def poll(self):
            self.actual_position = tuple(state["pos"])

    class Command:
        def mode(self, mode):
            pass

        def wait_complete(self, timeout=5.0):
            return 1

        def mdi(self, line):
            state["mdi"].append(line)
            words = {w[0]: w[1:] for w in line.split()}
            for i, axis in ((0, "X"), (1, "Y"), (3, "A")):
                if axis in words:
                    state["pos"][i] = float(words[axis])

        def abort(self):
            state["mdi"].append("abort")

        def home(self, joint):
            state["pos"] = [0.0] * 9

    class Errors:
        def poll(self):
            return None

    module.stat, module.command, module.error_channel = Stat, Command, Errors
    return module, state


@pytest.fixture
def fake_nidaqmx(monkeypatch):
    """Strict fakes of the installed nidaqmx classes: every call must match its signature.

    Skips only the tests that use it when nidaqmx is not installed.
    """
    nidaqmx = pytest.importorskip("nidaqmx")
    from nidaqmx.stream_readers import AnalogMultiChannelReader
    from nidaqmx.task import InStream, Timing
    from nidaqmx.task.collections import AIChannelCollection

    task = create_autospec(nidaqmx.Task, instance=True)
    task.ai_channels = create_autospec(AIChannelCollection, instance=True)
    task.timing = create_autospec(Timing, instance=True)
    task.in_stream = create_autospec(InStream, instance=True)
    task.timing.ai_conv_rate = 250_000.0
    reader = create_autospec(AnalogMultiChannelReader, instance=True)
    monkeypatch.setattr(nidaqmx, "Task", create_autospec(nidaqmx.Task, return_value=task))
    monkeypatch.setattr("nidaqmx.stream_readers.AnalogMultiChannelReader",
                        create_autospec(AnalogMultiChannelReader, return_value=reader))
    return task, reader
