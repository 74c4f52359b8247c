"""A cell runner that kills its worker process for chosen cells (imported by spawned workers).

``SWEEP_TEST_CRASH_ALWAYS`` and ``SWEEP_TEST_CRASH_ONCE`` are comma-separated cell ids;
``SWEEP_TEST_MARKERS`` is a folder where "once" remembers that it has crashed.
"""

from __future__ import annotations

import os
from pathlib import Path

from electrolocation.sweep.cell import CellOutcome


def _ids(name: str) -> set[int]:
    return {int(part) for part in os.environ.get(name, "").split(",") if part}


def crash(task):
    """Return a made-up outcome for ``task``, or first kill this process if it is chosen."""
    if task.id in _ids("SWEEP_TEST_CRASH_ALWAYS"):
        os._exit(3)
    if task.id in _ids("SWEEP_TEST_CRASH_ONCE"):
        marker = Path(os.environ["SWEEP_TEST_MARKERS"]) / str(task.id)
        if not marker.exists():
            marker.touch()
            os._exit(3)
    return CellOutcome(task.id, "done", {"value": 10.0 * task.id}, worker=str(os.getpid()))
