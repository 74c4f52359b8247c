r"""The motor relay (§5.4): the stepper motors are switched off while the receptors are read.

On the dissertation's rig an XBee radio link carried on/off instructions to an Arduino driving a
relay in the motors' power supply. Any such board can serve if it speaks this one-line protocol
(ASCII, one command per line, ``\n`` terminated; replies end in ``\r\n`` or ``\n``):

=============  ==================  ===============================================
host sends     relay answers       meaning
=============  ==================  ===============================================
``PING``       ``PONG``            link check (sent on connect)
``ON``         ``ACK ON``          motors powered (the relay closes)
``OFF``        ``ACK OFF``         motors unpowered (the relay opens)
``STATE?``     ``STATE ON|OFF``    what the relay is doing
anything else  ``NAK <reason>``    refused; the relay's state is unchanged
=============  ==================  ===============================================

An answer is due within ``timeout`` (1 s); none means the link is lost. Lines starting with
``#`` are comments the firmware may send at any time (a ``# READY`` banner after reset) and are
ignored. **Fail-safe requirement**: the firmware must open the relay (motors off) by itself when
its link drops — for an XBee pair when no frame has arrived for 2 s, for a USB board when the
port is closed — and must power up with the relay open. The simulated twin behaves that way.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

from .._validation import check_nonnegative, check_positive
from ..errors import LinkLostError, ProtocolError, RelayError
from ._serial import LineLink, open_port
from .clock import Clock
from .faults import Fault, FaultSchedule

__all__ = ["NoRelay", "Relay", "SerialRelay", "SimulatedRelay"]

logger = logging.getLogger(__name__)

_CHECK = ("the relay board's power and its serial/radio link (XBee association LED); the "
          "motors should have been cut by the relay's fail-safe — confirm at the power supply")


@runtime_checkable
class Relay(Protocol):
    """Switches the stepper motors' power."""

    def motors_on(self) -> None:
        """Power the motors; returns once acknowledged."""
        ...

    def motors_off(self) -> None:
        """Cut the motors' power; returns once acknowledged."""
        ...

    def state(self) -> bool | None:
        """True if powered, False if not, None if the relay cannot tell."""
        ...

    def describe(self) -> dict:
        """The relay's driver and settings, for the run log.

        Returns
        -------
        dict
            JSON-serialisable description (``driver`` and its settings).
        """
        ...

    def close(self) -> None:
        """Release the link; the relay's fail-safe then cuts the motors."""
        ...


class SerialRelay:
    """The relay board over a serial link (pyserial URL, device path or serial-like object).

    Parameters
    ----------
    port : str or serial-like
        pyserial URL, device path, or an open serial-like object.
    baudrate : int, default 9600
        Line speed, baud.
    timeout : float, default 1
        Seconds to wait for each acknowledgement.

    Raises
    ------
    LinkLostError
        If the board does not answer the ``PING`` sent on connect.
    """

    def __init__(self, port: Any, baudrate: int = 9600, *, timeout: float = 1.0) -> None:
        self.timeout = check_positive("timeout", timeout)
        self.port_name = port if isinstance(port, str) else type(port).__name__
        self._link = LineLink(open_port(port, baudrate, device="relay", check=_CHECK), "relay",
                              _CHECK)
        self._lock = threading.Lock()
        try:
            self._exchange("PING", "PONG")
        except BaseException:
            self._link.close()
            raise

    def _exchange(self, command: str, expected: str | None = None) -> str:
        with self._lock:
            logger.info("relay: %s", command)
            self._link.write(command.encode("ascii") + b"\n")
            deadline = time.monotonic() + self.timeout
            while True:
                reply = self._link.readline(max(deadline - time.monotonic(), 0.0))
                if reply is None:
                    raise LinkLostError(f"the relay did not acknowledge {command!r} within "
                                        f"{self.timeout:g} s", device="relay", check=_CHECK)
                if reply == "" or reply.startswith("#"):
                    continue
                if reply.startswith("NAK"):
                    raise RelayError(f"the relay refused {command!r}: {reply[3:].strip()}",
                                     device="relay", check="the relay firmware and wiring")
                if expected is not None and reply != expected:
                    raise ProtocolError(f"the relay answered {reply!r} to {command!r} "
                                        f"(expected {expected!r})", device="relay",
                                        check="that the port is the relay board")
                return reply

    def motors_on(self) -> None:
        """Power the motors (``ON``); returns once acknowledged."""
        self._exchange("ON", "ACK ON")

    def motors_off(self) -> None:
        """Cut the motors' power (``OFF``); returns once acknowledged."""
        self._exchange("OFF", "ACK OFF")

    def state(self) -> bool | None:
        """Ask the relay what it is doing (``STATE?``).

        Returns
        -------
        bool
            True if the motors are powered, False if not.
        """
        reply = self._exchange("STATE?")
        if reply not in ("STATE ON", "STATE OFF"):
            raise ProtocolError(f"the relay answered {reply!r} to 'STATE?'", device="relay")
        return reply == "STATE ON"

    def describe(self) -> dict:
        """The driver and port, for the run log."""
        return {"driver": "serial", "port": self.port_name}

    def close(self) -> None:
        """Close the serial link (the firmware then opens the relay)."""
        self._link.close()


class SimulatedRelay:
    """The relay's twin: switching takes ``latency`` on the clock; link loss fails safe.

    Parameters
    ----------
    clock : Clock
        The clock that switching time is spent on.
    latency : float, default 0.02
        Seconds per acknowledged command (radio round trip and relay contact time).
    faults : sequence of Fault
        Injected ``relay`` faults, counted over every on/off command.
    """

    def __init__(self, clock: Clock, *, latency: float = 0.02,
                 faults: Sequence[Fault] = ()) -> None:
        self._clock = clock
        self.latency = check_nonnegative("latency", latency)
        self._faults = FaultSchedule("relay", faults)
        self._release = threading.Event()
        self.powered = False
        self.link_lost = False
        self.switchings = 0

    def _command(self, on: bool) -> None:
        if self.link_lost:
            raise LinkLostError("the relay link is lost (simulated)", device="relay",
                                check=_CHECK)
        fault = self._faults.next()
        if fault == "hang":
            self._release.wait()
        if fault == "link-lost":
            self.link_lost = True
            self.powered = False  # the firmware's fail-safe
            raise LinkLostError("the relay did not acknowledge (link lost, simulated)",
                                device="relay", check=_CHECK)
        if fault == "nak":
            raise RelayError("the relay refused the command (simulated)", device="relay",
                             check="the relay firmware and wiring")
        self._clock.sleep(self.latency)
        self.powered = on
        self.switchings += 1

    def motors_on(self) -> None:
        """Power the motors after ``latency`` s, unless an injected fault intervenes."""
        self._command(True)

    def motors_off(self) -> None:
        """Cut the motors' power after ``latency`` s, unless an injected fault intervenes."""
        self._command(False)

    def state(self) -> bool | None:
        """Whether the simulated motors are powered.

        Returns
        -------
        bool
            True if powered, False if not.

        Raises
        ------
        LinkLostError
            Once a ``link-lost`` fault has been injected.
        """
        if self.link_lost:
            raise LinkLostError("the relay link is lost (simulated)", device="relay",
                                check=_CHECK)
        return self.powered

    def describe(self) -> dict:
        """The driver and its latency, for the run log."""
        return {"driver": "simulated", "latency": self.latency}

    def close(self) -> None:
        """Release any command held by an injected ``hang`` fault."""
        self._release.set()


class NoRelay:
    """For rigs without a relay: the motors stay powered (their interference is then read)."""

    def motors_on(self) -> None:
        """Do nothing: the motors are always powered."""
        logger.debug("relay(none): motors stay on")

    def motors_off(self) -> None:
        """Do nothing: the motors cannot be switched off."""
        logger.debug("relay(none): cannot switch the motors off")

    def state(self) -> bool | None:
        """None: without a relay the state cannot be told."""
        return None

    def describe(self) -> dict:
        """The driver (``none``), for the run log."""
        return {"driver": "none"}

    def close(self) -> None:
        """Do nothing."""
        pass
