"""Backends: identical datasets everywhere; failing cells; workers that die."""

from __future__ import annotations

import multiprocessing
import time

import pytest

pytest.importorskip("zarr", reason="the sweep store needs the 'sweep' extra (zarr 3)")
import xarray as xr

from electrolocation.sweep import (
    CellTask,
    DaskBackend,
    ProcessBackend,
    SerialBackend,
    load_sweep_spec,
    make_backend,
    open_sweep,
    plan_sweep,
    run_sweep,
)

from .conftest import write_spec

#: 12 cells, one failing at run time (6 harmonics need more than 12 receptors)
MIXED = """
seeds = [0, 4]
[axes]
"controller.double_pole" = [-1.0, -2.0, -3.0]
"estimator.harmonics" = [3, 6]
[jitter]
initial_poses = [0.0, 0.01, 0.05]
"""


def test_same_dataset_on_every_backend(tmp_path):
    """One process, 1 and 2 worker processes and a 2-worker Dask LocalCluster agree exactly."""
    plan = plan_sweep(*load_sweep_spec(write_spec(tmp_path, MIXED)))
    backends = {
        "serial": SerialBackend(),
        "one": ProcessBackend(1),
        "two": ProcessBackend(2),
        "dask": DaskBackend(workers=2),  # distributed.LocalCluster(n_workers=2, processes=True)
    }
    datasets = {}
    for name, backend in backends.items():
        with backend:
            report = run_sweep(plan, tmp_path / name, backend)
        datasets[name] = open_sweep(tmp_path / name)
        errors = sorted(set(datasets[name].error.values.ravel().tolist()))
        assert (report.done, report.failed) == (6, 6), f"{name}: {errors}"
    reference = datasets.pop("serial")
    assert int((reference.status == 1).sum()) == 6
    failed = reference.error.sel({"estimator.harmonics": 6}).values.ravel()
    assert all(text.startswith("ParameterError: harmonics=6") for text in failed)
    assert float(reference.converged_fraction.sel({"estimator.harmonics": 3}).min()) == 1.0
    clearance = reference.min_clearance.sel({"estimator.harmonics": 3})
    assert (clearance.sel(seed=0) != clearance.sel(seed=4)).all()  # the seed moves the poses
    for data in datasets.values():
        xr.testing.assert_identical(data, reference)


def test_failed_cells_kept_until_asked(tmp_path):
    path = write_spec(tmp_path, MIXED.replace("[3, 6]", "[6]"))
    plan = plan_sweep(*load_sweep_spec(path))
    with SerialBackend() as backend:
        first = run_sweep(plan, tmp_path / "out", backend)
        again = run_sweep(plan, tmp_path / "out", backend)
        retried = run_sweep(plan, tmp_path / "out", backend, retry_failed=True)
    assert (first.failed, first.failed_total) == (6, 6)
    assert (again.ran, again.failed_total) == (0, 6)  # not retried forever
    assert (retried.ran, retried.failed_total) == (6, 6)


def test_dead_workers_are_retried_alone_then_given_up(tmp_path, monkeypatch):
    import _crash  # from tests/sweep, on the path of the spawned workers too

    monkeypatch.setenv("SWEEP_TEST_CRASH_ALWAYS", "3")
    monkeypatch.setenv("SWEEP_TEST_CRASH_ONCE", "1")
    monkeypatch.setenv("SWEEP_TEST_MARKERS", str(tmp_path))
    tasks = [CellTask(cell_id, None) for cell_id in range(6)]
    with ProcessBackend(2, max_attempts=2, function=_crash.crash, warm_up=False) as backend:
        outcomes = {outcome.id: outcome for outcome in backend.map(tasks)}
    assert sorted(outcomes) == list(range(6))
    assert outcomes[3].status == "failed"
    assert outcomes[3].error == ("worker process died running this cell alone "
                                 "(2 of 2 attempts)")
    for cell_id in (0, 1, 2, 4, 5):  # bystanders of the crashes are not blamed
        assert outcomes[cell_id].status == "done", outcomes[cell_id].error
        assert outcomes[cell_id].metrics == {"value": 10.0 * cell_id}
    assert outcomes[1].attempts >= 2  # crashed once, then ran
    assert (tmp_path / "1").exists()
    assert len({outcome.worker for outcome in outcomes.values()}) >= 2  # pools restarted


def test_every_worker_is_started_before_the_first_cell():
    # Started on demand, a worker can start while the pool breaks and escape its termination;
    # shutting the broken pool down then waits for it forever (a race of the kind CPython
    # gh-119592's fix closes for terminate_workers).
    before = {child.pid for child in multiprocessing.active_children()}
    with ProcessBackend(2, warm_up=False):
        started = {child.pid for child in multiprocessing.active_children()} - before
        assert len(started) == 2


@pytest.fixture(autouse=True)
def _crash_on_path(monkeypatch, request):
    monkeypatch.syspath_prepend(str(request.path.parent))


def test_make_backend_choices():
    assert isinstance(make_backend(0), SerialBackend)
    assert make_backend(3).workers == 3
    assert isinstance(make_backend(2, dask=True), DaskBackend)
    cluster = make_backend(scheduler="tcp://127.0.0.1:1")
    assert cluster.address == "tcp://127.0.0.1:1"
    from electrolocation.errors import ParameterError

    with pytest.raises(ParameterError, match="workers"):
        make_backend(-1)


def test_interrupt_stops_the_running_cells(tmp_path):
    """Ctrl-C in the coordinator: the stored cells stay, the workers do not run on."""
    spec = write_spec(tmp_path, MIXED.replace("[3, 6]", "[3]").replace(
        "[jitter]", '[set]\n"simulation.duration" = 30.0\n[jitter]'))
    plan = plan_sweep(*load_sweep_spec(spec))

    import multiprocessing

    before = {child.pid for child in multiprocessing.active_children()}
    workers = []

    def interrupt(outcome):
        workers.extend(child for child in multiprocessing.active_children()
                       if child.pid not in before)
        raise KeyboardInterrupt

    backend = ProcessBackend(1)
    with pytest.raises(KeyboardInterrupt), backend:
        run_sweep(plan, tmp_path / "out", backend, on_cell=interrupt)
    assert len(workers) == 1
    # terminated (killed by a signal), not left to finish its cell and exit normally. The
    # pool's own thread may reap the process at the same moment as this one asks, and the
    # asking side then reads "no exit code yet" once: ask again until the reaper has set it.
    worker = workers[0]
    worker.join(timeout=60)
    for _ in range(200):
        if worker.exitcode is not None:
            break
        time.sleep(0.05)
    assert worker.exitcode is not None and worker.exitcode < 0
    data = open_sweep(tmp_path / "out")
    assert int((data.status == 1).sum()) == 1  # the one stored before the interrupt
