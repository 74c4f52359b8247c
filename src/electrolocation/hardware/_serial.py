"""Line-oriented serial links shared by the GRBL stage and the motor relay.

:func:`open_port` opens any pyserial URL or device path with :func:`serial.serial_for_url`
(``/dev/ttyUSB0``, ``COM3``, ``socket://host:port``, ``rfc2217://…``, ``loop://``) or passes an
already-open serial-like object through (anything with ``write``, ``read_until``, ``close`` and
``reset_input_buffer``: tests hand in transcript replayers). :class:`LineLink` reads whole
lines against wall-clock deadlines and turns every way a link can die into
:class:`~electrolocation.errors.LinkLostError`.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from ..errors import DriverMissingError, LinkLostError

__all__ = ["LineLink", "decode_line", "open_port"]

logger = logging.getLogger(__name__)

INSTALL = "pip install 'electrolocation[hardware]' (or: pip install pyserial)"


def open_port(port: Any, baudrate: int, *, device: str, check: str,
              timeout: float = 0.05) -> Any:
    """Open ``port`` (a pyserial URL or device path, or an open serial-like object).

    Parameters
    ----------
    port : str or serial-like
        pyserial URL or device path; anything else is returned as is.
    baudrate : int
        Line speed, baud.
    device : str
        Device name, for messages.
    check : str
        What to check if the port cannot be opened.
    timeout : float, default 0.05
        Read timeout of the opened port, s.

    Returns
    -------
    serial-like
        The open port.

    Raises
    ------
    DriverMissingError
        If pyserial is not installed.
    LinkLostError
        If the port cannot be opened.
    """
    if not isinstance(port, str):
        return port
    try:
        import serial
    except ImportError:
        raise DriverMissingError(
            f"the {device} adapter needs pyserial, which is not installed",
            device=device, check=INSTALL,
        ) from None
    logger.info("%s: opening %s at %d baud", device, port, baudrate)
    try:
        return serial.serial_for_url(port, baudrate=baudrate, timeout=timeout, write_timeout=2.0)
    except (serial.SerialException, OSError, ValueError) as error:
        raise LinkLostError(f"cannot open {port!r}: {error}", device=device, check=check) from None


def _link_errors() -> tuple[type[BaseException], ...]:
    errors: list[type[BaseException]] = [OSError]
    try:
        import termios  # a vanished tty fails tcdrain with termios.error (not an OSError)

        errors.append(termios.error)
    except ImportError:  # pragma: no cover - Windows
        pass
    try:
        import serial

        errors.append(serial.SerialException)
    except ImportError:  # pragma: no cover - replayers work without pyserial
        pass
    return tuple(errors)


def decode_line(raw: bytes) -> str:
    """A received line as text: ASCII (others as U+FFFD), line end and blanks stripped.

    Parameters
    ----------
    raw : bytes
        The line as received.

    Returns
    -------
    str
        The decoded, stripped line.
    """
    return raw.decode("ascii", errors="replace").strip()


class LineLink:
    """Whole-line reads and byte writes over a serial-like object.

    Parameters
    ----------
    port : serial-like
        From :func:`open_port`.
    device : str
        Device name for messages.
    check : str
        What to check when the link is lost.
    """

    def __init__(self, port: Any, device: str, check: str) -> None:
        self.port = port
        self.device = device
        self.check = check
        self._partial = b""
        self._errors = _link_errors()
        self.closed = False

    def _lost(self, what: str) -> LinkLostError:
        return LinkLostError(f"{self.device} serial link lost ({what})", device=self.device,
                             check=self.check)

    def write(self, data: bytes) -> None:
        """Write ``data``; a failed write means the link is gone.

        Parameters
        ----------
        data : bytes
            The bytes to send (flushed after writing).

        Raises
        ------
        LinkLostError
            If the port is closed or the write fails.
        """
        if self.closed:
            raise self._lost("port closed")
        logger.debug("%s <- %r", self.device, data)
        try:
            self.port.write(data)
            flush = getattr(self.port, "flush", None)
            if flush is not None:
                flush()
        except self._errors as error:
            raise self._lost(f"write failed: {error}") from None

    def readline(self, timeout: float) -> str | None:
        """The next line (stripped, decoded), or None after ``timeout`` wall-clock seconds.

        Bytes that are not ASCII become U+FFFD; :meth:`readline_raw` gives the bytes.

        Parameters
        ----------
        timeout : float
            Wall-clock seconds to wait for a complete line.

        Returns
        -------
        str or None
            The decoded line without its line end, or None on timeout.
        """
        raw = self.readline_raw(timeout)
        return None if raw is None else decode_line(raw)

    @property
    def pending(self) -> bytes:
        """Bytes received after the last complete line (a line still without its end)."""
        return self._partial

    def drop_pending(self) -> bytes:
        """Discard and return the bytes of an unfinished line (its end was lost)."""
        partial, self._partial = self._partial, b""
        return partial

    def readline_raw(self, timeout: float) -> bytes | None:
        """The next line as received (with its line end), or None after ``timeout`` s.

        Parameters
        ----------
        timeout : float
            Wall-clock seconds to wait for a complete line.

        Returns
        -------
        bytes or None
            The line's bytes, its newline included.
        """
        deadline = time.monotonic() + timeout
        while True:
            if b"\n" in self._partial:
                line, _, self._partial = self._partial.partition(b"\n")
                logger.debug("%s -> %r", self.device, line)
                return line + b"\n"
            if self.closed:
                raise self._lost("port closed")
            try:
                chunk = self.port.read_until(b"\n")
            except self._errors as error:
                raise self._lost(f"read failed: {error}") from None
            if chunk:
                self._partial += chunk
                continue
            if time.monotonic() >= deadline:
                return None

    def discard_input(self) -> None:
        """Drop whatever has been received and not read."""
        self._partial = b""
        try:
            self.port.reset_input_buffer()
        except self._errors as error:
            raise self._lost(f"flush failed: {error}") from None

    def close(self) -> None:
        """Close the port (never raises)."""
        if self.closed:
            return
        self.closed = True
        try:
            self.port.close()
        except Exception as error:  # closing must not raise
            logger.warning("%s: closing the port failed: %s", self.device, error)
