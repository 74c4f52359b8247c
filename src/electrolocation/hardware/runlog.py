"""The append-only run log: one JSON object per line, each line flushed and fsync'd.

The log is created fresh for each run (a run never continues another run's log: the file must
not exist) and written with a single ``os.write`` per record on a file opened with
``O_APPEND``, followed by ``os.fsync``. A record is therefore either wholly on disk or (only if
the process is killed inside that one system call, which a regular file on a local file system
does not do) cut short as the file's last line. :func:`read_log` returns every complete record
and reports a cut-short last line instead of failing, so the log stays readable after the
process is killed at any instant. A signal handler that raises cannot split a record from its
bookkeeping either: each record is written inside ``shield()`` (the command line's deferred
section), and a signal that arrives there is raised once the record is on disk.

Record kinds written by the rig (field ``"kind"``): ``"start"`` (configuration, scenario,
calibration), ``"trial"`` (a trial begins: initial pose), ``"iteration"`` (one pass of the
operation sequence), ``"trial-end"``, ``"fault"`` (what failed and what the rig did about it),
``"end"``. Every record carries ``"seq"`` (0, 1, …) and ``"t"`` (the rig clock, s).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import OutputError

__all__ = ["LogContents", "RunLog", "read_log"]


def _plain(value: Any) -> Any:
    """JSON-ready copy: arrays to lists, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return _plain(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


class RunLog:
    """Append records to a JSON-lines file, durably.

    Parameters
    ----------
    path : Path
        The log file; it must not exist (a run never appends to another run's log).
    fsync : bool, default True
        ``os.fsync`` after every record (what makes a record survive a power cut; turning it
        off only keeps records through a crash of the process).
    shield : callable, optional
        Returns a context manager that keeps signals from interrupting one record's write
        (the command line's ``SignalGuard.deferred``).

    Raises
    ------
    OutputError
        The file exists already.
    """

    def __init__(self, path: Path, *, fsync: bool = True,
                 shield: Callable[[], contextlib.AbstractContextManager] | None = None
                 ) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        try:
            self._fd: int | None = os.open(
                self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_APPEND, 0o644)
        except FileExistsError:
            raise OutputError(self.path, "exists: a run log is never continued; write the "
                              "run to a new (or --overwrite'n) folder", parameter="log") from None
        self._fsync = fsync
        self._shield = shield or contextlib.nullcontext
        self.records = 0

    def write(self, kind: str, **fields: Any) -> dict:
        """Append one record ``{"seq", "kind", **fields}`` and make it durable.

        Parameters
        ----------
        kind : str
            The record kind (``"start"``, ``"trial"``, ``"iteration"`` …).
        **fields
            The record's other fields; arrays become lists and non-finite floats None.

        Returns
        -------
        dict
            The record as written.

        Raises
        ------
        ValueError
            If the log is closed.
        """
        if self._fd is None:
            raise ValueError(f"run log {self.path} is closed")
        record = {"seq": self.records, "kind": kind, **_plain(fields)}
        data = (json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n").encode()
        with self._shield():
            written = os.write(self._fd, data)
            while written < len(data):  # pragma: no cover - regular files take it in one go
                written += os.write(self._fd, data[written:])
            if self._fsync:
                os.fsync(self._fd)
            self.records += 1
        return record

    def close(self) -> None:
        """Close the file (further writes fail)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


@dataclass(frozen=True)
class LogContents:
    """What :func:`read_log` found.

    Parameters
    ----------
    records : list of dict
        Every complete record, in order.
    truncated : str or None
        The text of a cut-short last line (the process died while writing it), else None.
    """

    records: list[dict]
    truncated: str | None

    def of_kind(self, kind: str) -> list[dict]:
        """The records of one kind.

        Parameters
        ----------
        kind : str
            The record kind wanted.

        Returns
        -------
        list of dict
            The records whose ``"kind"`` is ``kind``, in order.
        """
        return [record for record in self.records if record.get("kind") == kind]


def read_log(path: Path) -> LogContents:
    """Read a run log, tolerating a cut-short last line.

    Parameters
    ----------
    path : Path
        The log file.

    Returns
    -------
    LogContents
        The complete records and the text of a cut-short last line, if any.

    Raises
    ------
    ValueError
        A line other than the last is not valid JSON (the file was edited or corrupted).
    """
    data = Path(path).read_bytes()
    lines = data.split(b"\n")
    tail = lines.pop()  # text after the last newline: empty unless the last write was cut
    records = []
    truncated = None
    for number, line in enumerate(lines, start=1):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            raise ValueError(f"{path}: line {number} is not a JSON record") from None
    if tail:
        try:
            records.append(json.loads(tail))
        except json.JSONDecodeError:
            truncated = tail.decode(errors="replace")
    return LogContents(records=records, truncated=truncated)
