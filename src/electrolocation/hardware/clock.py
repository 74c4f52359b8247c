"""Clocks: the real one, and a simulated one so that simulated rigs run in seconds.

Every device and the operation sequence take their time from a :class:`Clock`:

* ``now()`` — seconds since an arbitrary origin;
* ``sleep(seconds)`` — wait (a simulated clock just advances);
* ``account(seconds)`` — report that real work of this duration has just been done (the real
  clock ignores it, because that time has already passed; a simulated clock advances by it, so
  that measured processing time appears on the simulated time line).

Simulated devices model their own durations (an acquisition takes ``samples / sample_rate``, a
move follows a trapezoidal velocity profile) by sleeping on the clock they were given; on a
:class:`SimulatedClock` a tank run of minutes takes seconds, on a :class:`RealClock` (the CLI's
``--real-time``) it is paced like the tank.
"""

from __future__ import annotations

import threading
import time
from typing import Protocol, runtime_checkable

from .._validation import check_nonnegative

__all__ = ["Clock", "RealClock", "SimulatedClock"]


@runtime_checkable
class Clock(Protocol):
    """What devices and the rig need from a clock (seconds throughout)."""

    simulated: bool

    def now(self) -> float:
        """Seconds since the clock's origin."""
        ...

    def sleep(self, seconds: float) -> None:
        """Wait ``seconds`` (≥ 0).

        Parameters
        ----------
        seconds : float
            Time to wait, s (≥ 0).
        """
        ...

    def account(self, seconds: float) -> None:
        """Record that ``seconds`` of real work were just done.

        Parameters
        ----------
        seconds : float
            Duration of the work just done, s (≥ 0).
        """
        ...


class RealClock:
    """Wall-clock time (``time.monotonic``); ``sleep`` really sleeps."""

    simulated = False

    def __init__(self) -> None:
        self._origin = time.monotonic()

    def now(self) -> float:
        """Seconds since the clock was made."""
        return time.monotonic() - self._origin

    def sleep(self, seconds: float) -> None:
        """Sleep for ``seconds``.

        Parameters
        ----------
        seconds : float
            Time to sleep, s (≥ 0).
        """
        seconds = check_nonnegative("seconds", seconds)
        if seconds:
            time.sleep(seconds)

    def account(self, seconds: float) -> None:
        """Check ``seconds`` and otherwise ignore it: that time has already passed.

        Parameters
        ----------
        seconds : float
            Duration of the work just done, s (≥ 0).
        """
        check_nonnegative("seconds", seconds)

    def __repr__(self) -> str:
        return "RealClock()"


class SimulatedClock:
    """Virtual time that advances only by ``sleep`` and ``account`` (thread-safe).

    Parameters
    ----------
    start : float, default 0
        Initial reading in seconds.
    processing : float or None, default 1e-3
        Seconds charged by :meth:`account` for each piece of real work, whatever it measured.
        A fixed charge keeps simulated runs repeatable from their seed: the simulated devices'
        noise and drift depend on the clock, and measured CPU time differs from run to run.
        ``None`` charges the measured time instead (the old behaviour).
    """

    simulated = True

    def __init__(self, start: float = 0.0, processing: float | None = 1e-3) -> None:
        self._now = float(start)
        self._processing = None if processing is None else check_nonnegative(
            "processing", processing)
        self._lock = threading.Lock()

    def now(self) -> float:
        """The virtual time, s."""
        with self._lock:
            return self._now

    def sleep(self, seconds: float) -> None:
        """Advance the virtual time by ``seconds`` without waiting.

        Parameters
        ----------
        seconds : float
            Time to advance, s (≥ 0).
        """
        seconds = check_nonnegative("seconds", seconds)
        with self._lock:
            self._now += seconds

    def account(self, seconds: float) -> None:
        """Advance the virtual time by the ``processing`` charge (or by ``seconds`` if None).

        Parameters
        ----------
        seconds : float
            Measured duration of the work just done, s; used only when ``processing`` is None.
        """
        self.sleep(seconds if self._processing is None else self._processing)

    def __repr__(self) -> str:
        return f"SimulatedClock(now={self.now():.6f})"
