"""Fault injection for the simulated devices (fire drills and tests).

A :class:`Fault` names a device, what goes wrong, and at which call of the device's main action
(0-based: the DAQ's acquisitions, the stage's moves, the relay's switchings) it happens. The
simulated twins take a sequence of faults; the CLI takes them as ``DEVICE:KIND@CALL`` strings
(``--inject daq:timeout@3``).

Kinds:

* ``daq``: ``timeout`` (the driver gives up waiting for samples), ``hang`` (the call never
  returns), ``clip`` (the input saturates at the rails), ``interrupt`` (Ctrl-C arrives during
  the call);
* ``stage``: ``alarm`` (hard limit during the move), ``error`` (the controller rejects the
  command), ``stall`` (the stage stops short of the target), ``link-lost`` (serial link
  dropped), ``hang``, ``interrupt``;
* ``relay``: ``link-lost`` (the relay's fail-safe then cuts the motors), ``nak`` (the relay
  refuses), ``hang``.
"""

from __future__ import annotations

import threading
from collections.abc import Iterable
from dataclasses import dataclass

from .._validation import check_choice, closest
from ..errors import ParameterError

__all__ = ["FAULT_KINDS", "Fault", "FaultSchedule", "parse_fault"]

#: Valid fault kinds per device.
FAULT_KINDS = {
    "daq": ("timeout", "hang", "clip", "interrupt"),
    "stage": ("alarm", "error", "stall", "link-lost", "hang", "interrupt"),
    "relay": ("link-lost", "nak", "hang"),
}


@dataclass(frozen=True)
class Fault:
    """One injected fault.

    Parameters
    ----------
    device : {"daq", "stage", "relay"}
        The device that fails.
    kind : str
        One of :data:`FAULT_KINDS` for the device.
    at : int
        0-based index of the call of the device's main action at which it happens.
    """

    device: str
    kind: str
    at: int = 0

    def __post_init__(self) -> None:
        check_choice("fault device", self.device, FAULT_KINDS)
        check_choice(f"{self.device} fault kind", self.kind, FAULT_KINDS[self.device])
        if isinstance(self.at, bool) or not isinstance(self.at, int) or self.at < 0:
            raise ParameterError("fault call index", self.at, "must be an integer >= 0")

    def __str__(self) -> str:
        return f"{self.device}:{self.kind}@{self.at}"


def parse_fault(text: str) -> Fault:
    """Parse ``DEVICE:KIND@CALL`` (``@CALL`` optional, default 0).

    Parameters
    ----------
    text : str
        The fault, e.g. ``"daq:timeout@3"``.

    Returns
    -------
    Fault
        The parsed fault.

    Raises
    ------
    ParameterError
        If the text is malformed or names an unknown device or kind.
    """
    spec = text.strip()
    at = 0
    if "@" in spec:
        spec, _, index = spec.partition("@")
        try:
            at = int(index)
        except ValueError:
            raise ParameterError("--inject", text, "CALL after '@' must be an integer") from None
    device, sep, kind = spec.partition(":")
    if not sep:
        raise ParameterError("--inject", text, "expected DEVICE:KIND@CALL, e.g. daq:timeout@3")
    if device not in FAULT_KINDS:
        suggestion = closest(device, FAULT_KINDS)
        hint = f"; did you mean {suggestion!r}?" if suggestion else ""
        raise ParameterError("--inject", text, f"unknown device {device!r}{hint}")
    return Fault(device, kind, at)


class FaultSchedule:
    """Counts a device's calls and says which injected fault (if any) is due (thread-safe).

    Parameters
    ----------
    device : str
        The device whose calls are counted.
    faults : iterable of Fault
        Injected faults; those for other devices are ignored.
    """

    def __init__(self, device: str, faults: Iterable[Fault] = ()) -> None:
        self.device = device
        self._due = {fault.at: fault.kind for fault in faults if fault.device == device}
        self._calls = 0
        self._lock = threading.Lock()

    def next(self) -> str | None:
        """Advance the call counter; the kind of fault due at this call, or None."""
        with self._lock:
            kind = self._due.get(self._calls)
            self._calls += 1
            return kind

    @property
    def calls(self) -> int:
        """Calls counted so far."""
        return self._calls
