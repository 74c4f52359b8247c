"""The command line's SIGINT and SIGTERM handling: :class:`SignalGuard`.

The command installs its own handlers for both signals **whatever the inherited
disposition**: a non-interactive shell starts ``&`` jobs with SIGINT ignored, and CPython then
installs no ``KeyboardInterrupt`` handler, so without this a backgrounded rig would ignore
Ctrl-C. Both signals raise :class:`~electrolocation.errors.Interrupted` (a
``KeyboardInterrupt``), which the rig turns into its safe stop (feed hold, motors off, a fault
record, ``state.json``) and the command into exit status 130 (SIGINT) or 143 (SIGTERM).

Where raising would be unsafe, code runs inside :meth:`SignalGuard.deferred`: a signal that
arrives there is only noted, and raised when the section ends or at the next
:meth:`SignalGuard.check` (a simulation checks between samples, so a signal never lands inside a
compiled kernel; a run-log record is written whole). Only the first signal raises: the ones
after it are noted and do not interrupt the safe stop the first one started (``kill -9``
remains for a process that does not stop).
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType, TracebackType

from ..errors import Interrupted

__all__ = ["SignalGuard"]

#: The signals the command handles.
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class SignalGuard:
    """SIGINT and SIGTERM handlers that raise :class:`Interrupted` at safe points.

    Use it as a context manager around a command: the handlers are installed on entry (main
    thread only; elsewhere it does nothing) and the previous ones restored on exit.

    Parameters
    ----------
    signals : tuple of int, default (SIGINT, SIGTERM)
        The signals to handle.

    Attributes
    ----------
    received : int or None
        The first signal received, or None.
    """

    def __init__(self, signals: tuple[int, ...] = SIGNALS) -> None:
        self.signals = tuple(signals)
        self.received: int | None = None
        self._raised = False
        self._deferring = 0
        self._previous: dict[int, object] = {}

    # --- installing -----------------------------------------------------------------------

    def install(self) -> SignalGuard:
        """Install the handlers (whatever was installed or ignored before).

        Returns
        -------
        SignalGuard
            ``self``.
        """
        if threading.current_thread() is not threading.main_thread():
            return self
        for number in self.signals:
            self._previous[number] = signal.signal(number, self._handle)
        return self

    def restore(self) -> None:
        """Put the previous handlers back."""
        for number, previous in self._previous.items():
            signal.signal(number, previous)  # type: ignore[arg-type]
        self._previous.clear()

    def __enter__(self) -> SignalGuard:
        return self.install()

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        self.restore()

    # --- raising --------------------------------------------------------------------------

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.received is None:
            self.received = signum
        if self._deferring or self._raised:
            return
        self._raised = True
        raise Interrupted(signum)

    def settle(self) -> None:
        """The command has ended: later signals are noted, never raised."""
        self._raised = True

    def check(self) -> None:
        """Raise :class:`Interrupted` now if a signal arrived during a deferred section.

        Raises
        ------
        Interrupted
            A signal was received and not raised yet.
        """
        if self.received is not None and not self._raised:
            self._raised = True
            raise Interrupted(self.received)

    @contextlib.contextmanager
    def deferred(self) -> Iterator[SignalGuard]:
        """A section that a signal does not interrupt; it is raised when the section ends.

        Inside, call :meth:`check` at safe points (between samples) to stop early.

        Yields
        ------
        SignalGuard
            ``self``.

        Raises
        ------
        Interrupted
            On leaving the section, if a signal arrived in it (and the section did not raise).
        """
        self._deferring += 1
        try:
            yield self
        finally:
            self._deferring -= 1
        if not self._deferring:
            self.check()
