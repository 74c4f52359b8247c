"""A watchdog for device calls: every call gets a deadline, in real and in clock time.

Each device gets its own daemon worker thread. :meth:`Watchdog.call` hands the call to that
thread and waits at most ``timeout`` wall-clock seconds for it; a call that does not return in
time raises :class:`~electrolocation.errors.DeviceTimeoutError` and leaves the device marked as
*hung* (its thread is still stuck inside the driver, so later calls to it fail at once instead
of queueing behind it). A call that returns but took longer than ``timeout`` on the rig's clock
(what a simulated device reports on a :class:`~.clock.SimulatedClock`) fails the same way.

The worker threads are daemons, so a driver that never returns cannot keep the process alive
after the rig has made the hardware safe and exited. Exceptions raised by the call — including
``KeyboardInterrupt`` — are re-raised in the caller's thread. A Ctrl-C while the caller waits
interrupts the wait itself.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, TypeVar

from .._validation import check_positive
from ..errors import DeviceTimeoutError
from .clock import Clock

__all__ = ["Watchdog"]

T = TypeVar("T")

_STOP = object()


class _Worker:
    """One daemon thread that runs submitted calls in order."""

    def __init__(self, name: str) -> None:
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._loop, name=f"watchdog-{name}", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while True:
            item = self._queue.get()
            if item is _STOP:
                return
            future, fn, args, kwargs = item
            if not future.set_running_or_notify_cancel():
                continue
            try:
                result = fn(*args, **kwargs)
            except BaseException as error:  # handed to the caller
                future.set_exception(error)
            else:
                future.set_result(result)

    def submit(self, fn: Callable[..., Any], args: tuple, kwargs: dict) -> Future:
        future: Future = Future()
        self._queue.put((future, fn, args, kwargs))
        return future

    def stop(self) -> None:
        self._queue.put(_STOP)


class Watchdog:
    """Run device calls with deadlines.

    Parameters
    ----------
    clock : Clock
        The rig's clock; a call that takes longer than its timeout on this clock also fails.
    """

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self._workers: dict[str, _Worker] = {}
        self._hung: dict[str, str] = {}
        self._lock = threading.Lock()

    def hung(self, device: str) -> bool:
        """Whether a call to ``device`` timed out and may still be stuck in its driver.

        Parameters
        ----------
        device : str
            Device name.

        Returns
        -------
        bool
            True once a call to ``device`` has passed its wall-clock deadline.
        """
        return device in self._hung

    def call(
        self,
        device: str,
        action: str,
        fn: Callable[..., T],
        *args: Any,
        timeout: float,
        check: str = "",
        **kwargs: Any,
    ) -> T:
        """Call ``fn(*args, **kwargs)`` for ``device`` with a deadline of ``timeout`` seconds.

        Parameters
        ----------
        device : str
            Device name (one worker thread per name).
        action : str
            What the call does, for the error message (``"acquire"``, ``"move"`` …).
        fn : callable
            The call, made as ``fn(*args, **kwargs)`` on the device's worker thread.
        *args, **kwargs
            Passed to ``fn``.
        timeout : float
            Deadline in seconds, applied to wall-clock time and to the rig's clock.
        check : str
            What to check if the deadline passes (put into the error).

        Returns
        -------
        object
            What ``fn`` returned; exceptions it raised are re-raised here.

        Raises
        ------
        DeviceTimeoutError
            The call did not return in time, or the device is still stuck in an earlier call.
        """
        timeout = check_positive("timeout", timeout)
        if device in self._hung:
            raise DeviceTimeoutError(
                f"{device} is unresponsive: its earlier call '{self._hung[device]}' never "
                "returned", device=device, check=check,
            )
        with self._lock:
            worker = self._workers.get(device)
            if worker is None:
                worker = self._workers[device] = _Worker(device)
        start = self.clock.now()
        future = worker.submit(fn, args, kwargs)
        try:
            result = future.result(timeout=timeout)
        except FutureTimeout:
            self._hung[device] = action
            with self._lock:
                self._workers.pop(device, None)
            raise DeviceTimeoutError(
                f"{device} did not finish '{action}' within the watchdog deadline of "
                f"{timeout:g} s", device=device, check=check,
            ) from None
        elapsed = self.clock.now() - start
        if elapsed > timeout:
            raise DeviceTimeoutError(
                f"{device} took {elapsed:.3g} s for '{action}' (watchdog deadline {timeout:g} s)",
                device=device, check=check,
            )
        return result

    def call_detached(self, device: str, action: str, fn: Callable[..., T], *args: Any,
                      timeout: float, **kwargs: Any) -> T:
        """Call ``fn`` in a fresh daemon thread, even if ``device`` is hung (for safe stops).

        Used to make hardware safe after a fault: a stuck acquisition or move must not keep the
        feed hold or the motor cut-off from being sent.

        Parameters
        ----------
        device : str
            Device name, for the error message.
        action : str
            What the call does, for the error message.
        fn : callable
            The call, made as ``fn(*args, **kwargs)``.
        *args, **kwargs
            Passed to ``fn``.
        timeout : float
            Deadline, wall-clock seconds.

        Returns
        -------
        object
            What ``fn`` returned.

        Raises
        ------
        DeviceTimeoutError
            ``fn`` did not return within ``timeout`` wall-clock seconds.
        """
        timeout = check_positive("timeout", timeout)
        worker = _Worker(f"{device}-detached")
        future = worker.submit(fn, args, kwargs)
        worker.stop()
        try:
            return future.result(timeout=timeout)
        except FutureTimeout:
            raise DeviceTimeoutError(
                f"{device} did not finish '{action}' within {timeout:g} s", device=device
            ) from None

    def close(self) -> None:
        """Stop the worker threads that are not stuck."""
        with self._lock:
            workers, self._workers = self._workers, {}
        for worker in workers.values():
            worker.stop()
