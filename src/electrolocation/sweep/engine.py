"""Running a sweep's cells: in this process, on local worker processes, or on a Dask cluster.

Every backend maps :func:`~electrolocation.sweep.cell.evaluate` over independent
:class:`~electrolocation.sweep.cell.CellTask` s and yields outcomes as they finish, in any
order; :func:`run_sweep` writes each to the store as it arrives. A cell that raises is an
outcome like any other (``status = "failed"``, with its error). A cell whose worker *dies* is
retried: by :class:`ProcessBackend` in a fresh pool — alone, so that the culprit is known —
up to ``max_attempts`` times; by Dask's scheduler up to its ``allowed-failures``. After that
it is recorded as failed.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Protocol

from .._validation import check_int_at_least
from .cell import CellOutcome, CellTask, evaluate
from .cells import SweepPlan
from .store import SweepStore

__all__ = [
    "Backend",
    "DaskBackend",
    "ProcessBackend",
    "SerialBackend",
    "SweepReport",
    "make_backend",
    "run_sweep",
]


class Backend(Protocol):
    """Where cells run: a context manager that maps cells to outcomes.

    Attributes
    ----------
    description : str
        Where the cells run, in words (for messages).
    """

    description: str

    def __enter__(self) -> Backend:
        """Start the workers."""

    def __exit__(self, *exc: object) -> None:
        """Stop the workers this backend started."""

    def map(self, tasks: Iterable[CellTask]) -> Iterator[CellOutcome]:
        """Run ``tasks``; yield one outcome per task as each finishes (any order).

        Parameters
        ----------
        tasks : iterable of CellTask
            The cells to run.
        """


class SerialBackend:
    """Cells one after another in this process (no isolation: for debugging)."""

    description = "this process"

    def __enter__(self) -> SerialBackend:
        """Nothing to start."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Nothing to stop."""

    def map(self, tasks: Iterable[CellTask]) -> Iterator[CellOutcome]:
        """Run ``tasks`` in order.

        Parameters
        ----------
        tasks : iterable of CellTask
            The cells to run.
        """
        for task in tasks:
            yield evaluate(task)


def _watch_parent() -> None:
    """In a worker: exit when the parent dies (``kill -9`` leaves no orphans computing)."""
    parent = multiprocessing.parent_process()
    if parent is None:  # pragma: no cover
        return
    sentinel = parent.sentinel

    def watch() -> None:
        from multiprocessing.connection import wait as wait_for

        wait_for([sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def _init_worker() -> None:
    """Worker start-up: Ctrl-C is the parent's to handle; exit with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _watch_parent()


def _started() -> int:
    """A new pool's first task in each worker: return the worker's pid."""
    return os.getpid()


def _warm() -> int:
    """Import the numerics (in a worker, before the first cell); return the worker's pid."""
    from . import cell

    cell.warm_up()
    time.sleep(0.05)  # let the other workers take the other warm-up tasks
    return os.getpid()


class ProcessBackend:
    """Cells on local worker processes (``concurrent.futures``, spawned interpreters).

    At most ``workers`` cells are in flight. When a worker dies (the pool breaks), the cells
    that were in flight are run again, one at a time, so that a cell that kills its worker is
    identified; it is given up after ``max_attempts`` starts alone.

    Parameters
    ----------
    workers : int
        Number of worker processes.
    max_attempts : int
        Starts (alone) of a cell whose worker dies before it is recorded as failed.
    function : callable
        What runs a task in a worker (default :func:`~electrolocation.sweep.cell.evaluate`;
        a module-level function, since it is pickled by name).
    warm_up : bool
        On entering, wait until every worker has imported the numerics (so that start-up is
        not counted in the first cells' times).
    """

    def __init__(self, workers: int = 1, *, max_attempts: int = 3,
                 function: Callable[[CellTask], CellOutcome] = evaluate,
                 warm_up: bool = True) -> None:
        self.workers = check_int_at_least("workers", workers, 1)
        self.max_attempts = check_int_at_least("max_attempts", max_attempts, 1)
        self.function = function
        self.warm_up = bool(warm_up)
        self.description = f"{self.workers} local worker process{'es' * (self.workers > 1)}"
        self._pool: ProcessPoolExecutor | None = None
        self._pids: set[int] = set()  # workers seen, to stop on an interrupt

    def _new_pool(self) -> ProcessPoolExecutor:
        """A pool with every worker started.

        A pool of spawned workers otherwise starts them on demand inside ``submit``. In
        CPython 3.11's executor (read for this) a worker started while the pool is breaking
        (another worker just died) escapes the termination of the pool's workers, and shutting
        the broken pool down then waits for it forever: a race of the kind CPython
        gh-119592's fix closes for ``terminate_workers``. One task per worker, submitted
        before any can finish, starts them all, so no later ``submit`` starts one.
        """
        pool = ProcessPoolExecutor(max_workers=self.workers,
                                   mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_init_worker)
        started = [pool.submit(_started) for _ in range(self.workers)]
        try:
            self._pids.update(f.result() for f in started)
        except BrokenProcessPool:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        return pool

    def __enter__(self) -> ProcessBackend:
        """Start the pool and (``warm_up``) wait until every worker has imported the numerics.

        A pool restarted after a worker died imports them with its first cell.
        """
        self._pool = self._new_pool()
        warmed: set[int] = set()
        for _ in range(5 if self.warm_up else 0):
            warmed.update(f.result() for f in [self._pool.submit(_warm)
                                               for _ in range(self.workers)])
            if len(warmed) >= self.workers:
                break
        return self

    def __exit__(self, *exc: object) -> None:
        """Shut the pool down; on an error or interrupt, stop the running cells too."""
        if self._pool is None:
            return
        self._pool.shutdown(wait=exc[0] is None, cancel_futures=True)
        self._pool = None
        if exc[0] is not None:
            ours = [child for child in multiprocessing.active_children()
                    if child.pid in self._pids]  # only our own workers, still running
            for child in ours:
                child.terminate()
            for child in ours:
                child.join(timeout=10)
                if child.is_alive():  # SIGTERM not acted on in time (a long compiled call)
                    child.kill()
                    child.join(timeout=10)
        self._pids.clear()

    def map(self, tasks: Iterable[CellTask]) -> Iterator[CellOutcome]:
        """Run ``tasks`` on the pool; yield outcomes as they finish.

        Parameters
        ----------
        tasks : iterable of CellTask
            The cells to run.
        """
        queue: deque[CellTask] = deque(tasks)
        suspects: deque[CellTask] = deque()  # in flight when a worker died: run alone
        started: Counter[int] = Counter()
        alone_deaths: Counter[int] = Counter()
        inflight: dict[Future, CellTask] = {}
        idle_breaks = 0  # pools that broke with nothing in flight, in a row

        def fill() -> bool:
            """Submit up to the limit; False if the pool is broken."""
            limit = 1 if suspects else self.workers
            while len(inflight) < limit and (suspects or queue):
                if suspects and inflight:
                    break  # drain what runs, then isolate
                source = suspects or queue
                task = source.popleft()
                try:
                    inflight[self._pool.submit(self.function, task)] = task
                except BrokenProcessPool:
                    source.appendleft(task)
                    return False
                started[task.id] += 1
            return True

        while queue or suspects or inflight:
            if self._pool is None:
                try:
                    self._pool = self._new_pool()
                except BrokenProcessPool:
                    idle_breaks += 1
                    if idle_breaks >= 3:
                        raise RuntimeError("the worker pool breaks as soon as it starts") from None
                    continue
            broken = not fill()
            finished: list[CellOutcome] = []
            if not broken:
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                for future in done:
                    task = inflight[future]
                    try:
                        outcome = future.result()
                    except BrokenProcessPool:
                        broken = True
                        continue
                    del inflight[future]
                    finished.append(replace(outcome, attempts=started[task.id]))
                    with contextlib.suppress(ValueError):
                        self._pids.add(int(outcome.worker.rsplit(":", 1)[-1]))
                if not broken:
                    broken = not fill()  # keep the workers busy while outcomes are stored
            yield from finished
            if not broken:
                continue
            lost = list(inflight.values())
            inflight.clear()
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
            if not lost:
                idle_breaks += 1
                if idle_breaks >= 3:
                    raise RuntimeError("the worker pool breaks as soon as it starts")
                continue
            idle_breaks = 0
            if len(lost) > 1:
                suspects.extend(lost)  # the culprit is unknown: each will run alone
                continue
            task = lost[0]
            alone_deaths[task.id] += 1
            if alone_deaths[task.id] >= self.max_attempts:
                yield CellOutcome(task.id, "failed", {},
                                  "worker process died running this cell alone "
                                  f"({alone_deaths[task.id]} of {self.max_attempts} attempts)",
                                  attempts=started[task.id])
            else:
                suspects.appendleft(task)


class DaskBackend:
    """Cells as tasks on a Dask cluster: an existing one, or a ``LocalCluster`` started here.

    Parameters
    ----------
    address : str, optional
        Scheduler address of an existing cluster (``tcp://host:8786``); its workers need the
        package installed. Without it a ``distributed.LocalCluster`` is started on loopback.
    workers : int
        Worker processes of the local cluster (one thread each).
    """

    def __init__(self, address: str | None = None, *, workers: int = 1) -> None:
        self.address = address
        self.workers = check_int_at_least("workers", workers, 1)
        self.description = (f"Dask cluster at {address}" if address else
                            f"Dask LocalCluster of {self.workers} worker"
                            f"{'s' * (self.workers > 1)}")
        self._client = None
        self._cluster = None

    def __enter__(self) -> DaskBackend:
        """Connect (and start the local cluster)."""
        from ..errors import ParameterError

        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ParameterError("dask", True, "needs the 'sweep' extra: pip install "
                                 "'electrolocation[sweep]'") from None
        if self.address is None:
            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1,
                                         processes=True, host="127.0.0.1",
                                         dashboard_address=None)
            self._client = Client(self._cluster)
        else:
            try:
                self._client = Client(self.address, timeout="20s")
            except OSError as error:
                raise ParameterError("scheduler", self.address,
                                     f"cannot connect: {error}") from None
        self._client.run(_warm)  # import the numerics on every worker before the first cell
        return self

    def __exit__(self, *exc: object) -> None:
        """Disconnect (and stop the local cluster)."""
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def map(self, tasks: Iterable[CellTask]) -> Iterator[CellOutcome]:
        """Submit every task; yield outcomes as they finish.

        Parameters
        ----------
        tasks : iterable of CellTask
            The cells to run.
        """
        from distributed import as_completed

        client = self._client
        futures = {}
        for task in tasks:
            futures[client.submit(evaluate, task, pure=False)] = task
        try:
            for future in as_completed(futures):
                task = futures[future]
                try:
                    outcome = future.result()
                except Exception as error:  # KilledWorker and the like: the worker died
                    outcome = CellOutcome(task.id, "failed", {},
                                          f"{type(error).__name__}: {error}")
                future.release()
                yield outcome
        finally:
            for future in futures:
                future.cancel()


def make_backend(workers: int = 1, *, dask: bool = False, scheduler: str | None = None,
                 max_attempts: int = 3) -> Backend:
    """Build the backend the command line asks for.

    Parameters
    ----------
    workers : int
        Local worker processes (``0``: this process, no isolation), or the local Dask
        cluster's workers.
    dask : bool
        Start a ``distributed.LocalCluster``.
    scheduler : str, optional
        Use the Dask cluster at this address instead.
    max_attempts : int
        See :class:`ProcessBackend`.

    Returns
    -------
    Backend
    """
    workers = check_int_at_least("workers", workers, 0)
    if scheduler is not None:
        return DaskBackend(scheduler)
    if dask:
        return DaskBackend(workers=max(workers, 1))
    if workers == 0:
        return SerialBackend()
    return ProcessBackend(workers, max_attempts=max_attempts)


@dataclass
class SweepReport:
    """What a run of a sweep did.

    Parameters
    ----------
    total : int
        Cells in the sweep.
    skipped : int
        Cells already finished before this run (not run again).
    done : int
        Cells that finished in this run.
    failed : int
        Cells recorded as failed in this run.
    seconds : float
        Wall time of this run's cells, from the first submission to the last record (s).
    cell_seconds : list of float
        Each cell's wall time in its worker (s).
    cell_cpu_seconds : list of float
        Each cell's CPU time in its worker (s).
    failed_total : int
        Cells of the sweep recorded as failed, after this run.
    """

    total: int
    skipped: int
    done: int = 0
    failed: int = 0
    seconds: float = 0.0
    cell_seconds: list[float] = field(default_factory=list)
    cell_cpu_seconds: list[float] = field(default_factory=list)
    failed_total: int = 0

    @property
    def ran(self) -> int:
        """Cells run in this run."""
        return self.done + self.failed


def run_sweep(plan: SweepPlan, out: str | Path, backend: Backend, *,
              retry_failed: bool = False,
              on_start: Callable[[int, int], None] | None = None,
              on_cell: Callable[[CellOutcome], None] | None = None) -> SweepReport:
    """Run the cells of ``plan`` not yet in ``out`` on ``backend`` (already entered).

    Parameters
    ----------
    plan : SweepPlan
        The sweep.
    out : str or Path
        The sweep folder (created, or resumed if it holds the same sweep).
    backend : Backend
        Where the cells run; the caller starts and stops it (``with backend: …``).
    retry_failed : bool
        Run the cells recorded as failed again.
    on_start : callable, optional
        Called with ``(to_run, already_finished)`` before the first cell.
    on_cell : callable, optional
        Called with each outcome once it is stored (a progress bar).

    Returns
    -------
    SweepReport

    Raises
    ------
    ParameterError
        ``out`` holds something else.
    """
    with SweepStore(out, plan) as store:
        todo = store.pending(retry_failed=retry_failed)
        report = SweepReport(total=len(plan.cells), skipped=len(plan.cells) - len(todo))
        if on_start is not None:
            on_start(len(todo), report.skipped)
        cells = {cell.id: cell for cell in plan.cells}
        tasks = [CellTask(cell_id, plan.scenario(cells[cell_id])) for cell_id in todo]
        start = time.perf_counter()
        for outcome in backend.map(tasks) if tasks else ():
            store.write(outcome)
            if outcome.status == "done":
                report.done += 1
            else:
                report.failed += 1
            report.cell_seconds.append(outcome.seconds)
            report.cell_cpu_seconds.append(outcome.cpu_seconds)
            if on_cell is not None:
                on_cell(outcome)
        report.seconds = time.perf_counter() - start
        report.failed_total = sum(record["status"] == "failed"
                                  for record in store.records().values())
    return report
