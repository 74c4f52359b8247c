"""The sweep folder: journal, Zarr dataset, resuming and refusing."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

pytest.importorskip("zarr", reason="the sweep store needs the 'sweep' extra (zarr 3)")
import xarray as xr

from electrolocation.errors import ParameterError
from electrolocation.sweep import (
    METRICS,
    STATUS,
    CellOutcome,
    SerialBackend,
    SweepStore,
    build_dataset,
    load_sweep_spec,
    open_sweep,
    plan_sweep,
    run_sweep,
)

from .conftest import SMALL_GRID, write_spec


def _fake(cell_id: int, status: str = "done") -> CellOutcome:
    metrics = {name: float(cell_id) + i / 100 for i, name in enumerate(METRICS)}
    metrics["settling_time_max"] = np.inf
    metrics["finished_fraction"] = np.nan
    if status == "failed":
        return CellOutcome(cell_id, "failed", {}, f"RuntimeError: cell {cell_id} broke")
    return CellOutcome(cell_id, "done", metrics, seconds=0.5)


@pytest.fixture
def plan(small_spec):
    return plan_sweep(*load_sweep_spec(small_spec))


def test_written_cells_read_back_with_coords_and_attrs(tmp_path, plan):
    out = tmp_path / "out"
    with SweepStore(out, plan) as store:
        store.write(_fake(3))
        store.write(_fake(6, "failed"))
        assert store.pending() == [0, 1, 2, 4, 5, 7]
        assert store.pending(retry_failed=True) == [0, 1, 2, 4, 5, 6, 7]
    data = open_sweep(out)
    assert list(data.dims) == ["controller.double_pole", "vehicle.speed", "seed"]
    np.testing.assert_array_equal(data["controller.double_pole"], [-1.0, -2.0])
    np.testing.assert_array_equal(data["seed"], [0, 1])
    # cell 3 = (-1.0, 0.2, seed 1); cell 6 = (-2.0, 0.2, seed 0)
    at3 = {"controller.double_pole": -1.0, "vehicle.speed": 0.2, "seed": 1}
    at6 = {"controller.double_pole": -2.0, "vehicle.speed": 0.2, "seed": 0}
    assert int(data.status.sel(at3)) == STATUS["done"]
    assert int(data.status.sel(at6)) == STATUS["failed"]
    assert str(data.error.sel(at6).values) == "RuntimeError: cell 6 broke"
    assert float(data.converged_fraction.sel(at3)) == 3.0
    assert float(data.settling_time_max.sel(at3)) == np.inf
    assert np.isnan(float(data.finished_fraction.sel(at3)))
    assert np.isnan(float(data.converged_fraction.sel(at6)))
    assert int((data.status == 0).sum()) == 6
    assert data.converged_fraction.attrs["units"] == "1"
    assert data.settling_time_max.attrs["units"] == "s"
    assert json.loads(data.attrs["spec_json"])["axes"]["vehicle.speed"] == [0.1, 0.2]
    assert "[axes]" in data.attrs["spec"]
    assert 'name = "tiny-tunnel"' in data.attrs["base_scenario"]
    versions = json.loads(data.attrs["versions"])
    assert {"electrolocation", "numpy", "xarray", "zarr", "python"} <= set(versions)
    # the store equals the dataset built from the journal
    with SweepStore(out, plan) as store:
        xr.testing.assert_identical(store.dataset(), build_dataset(plan, store.records()))


def test_refuses_foreign_folders(tmp_path, plan):
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    with pytest.raises(ParameterError, match="not a sweep"):
        SweepStore(other, plan)
    afile = tmp_path / "file"
    afile.write_text("x")
    with pytest.raises(ParameterError, match="is a file"):
        SweepStore(afile, plan)
    SweepStore(tmp_path / "out", plan).close()
    (tmp_path / "b").mkdir()
    spec = write_spec(tmp_path / "b", SMALL_GRID.replace("seeds = 2", "seeds = 3"))
    with pytest.raises(ParameterError, match="another sweep"):
        SweepStore(tmp_path / "out", plan_sweep(*load_sweep_spec(spec)))
    (tmp_path / "empty").mkdir()
    SweepStore(tmp_path / "empty", plan).close()  # an empty folder is fine


def test_one_process_at_a_time(tmp_path, plan):
    with SweepStore(tmp_path / "out", plan), pytest.raises(ParameterError, match="another"):
        SweepStore(tmp_path / "out", plan)


def test_journal_replayed_into_a_lost_or_broken_store(tmp_path, plan):
    out = tmp_path / "out"
    with SweepStore(out, plan) as store:
        for cell_id in (0, 2, 5):
            store.write(_fake(cell_id))
        reference = store.dataset()
    shutil.rmtree(out / "sweep.zarr")  # killed before the store was (re)written
    with SweepStore(out, plan) as store:
        xr.testing.assert_identical(store.dataset(), reference)
    for chunk in (out / "sweep.zarr" / "status").rglob("*"):
        if chunk.is_file() and chunk.name != "zarr.json":
            chunk.write_bytes(b"\x00garbage")  # torn writes
    (out / "sweep.zarr" / "error" / "zarr.json").write_text("{")
    with SweepStore(out, plan) as store:
        xr.testing.assert_identical(store.dataset(), reference)
    # a journal record without its store region (killed between the two writes)
    record = json.loads((out / "cells" / "0000002.json").read_text())
    record["id"] = 7
    (out / "cells" / "0000007.json").write_text(json.dumps(record))
    (out / "cells" / ".0000004.json.123.tmp").write_text('{"id": 4')  # half-written temp
    with SweepStore(out, plan) as store:
        data = store.dataset()
        assert sorted(store.records()) == [0, 2, 5, 7]
        assert store.pending() == [1, 3, 4, 6]
    assert int(data.status.isel({"controller.double_pole": 1, "vehicle.speed": 1,
                                 "seed": 1})) == 1
    assert not list((out / "cells").glob(".*.tmp"))


def test_rerun_runs_only_missing_cells(tmp_path, plan):
    out = tmp_path / "out"
    with SweepStore(out, plan) as store:
        store.write(_fake(1))
    before = (out / "cells" / "0000001.json").read_bytes()
    with SerialBackend() as backend:
        report = run_sweep(plan, out, backend)
    assert (report.total, report.skipped, report.done, report.failed) == (8, 1, 7, 0)
    assert (out / "cells" / "0000001.json").read_bytes() == before  # not run again
    with SerialBackend() as backend:
        again = run_sweep(plan, out, backend)
    assert (again.skipped, again.ran) == (8, 0)


def test_a_folder_killed_while_being_created_is_taken(tmp_path, plan):
    out = tmp_path / "out"
    out.mkdir()
    (out / ".lock").write_text("")
    (out / ".sweep.json.999.tmp").write_text('{"form')  # killed before the rename
    with SweepStore(out, plan) as store:
        assert store.pending() == list(range(8))
    assert not (out / ".sweep.json.999.tmp").exists()
    (tmp_path / "hidden").mkdir()
    (tmp_path / "hidden" / ".git").mkdir()
    with pytest.raises(ParameterError, match="not a sweep"):
        SweepStore(tmp_path / "hidden", plan)


def test_string_and_boolean_axes_round_trip_without_warnings(tmp_path):
    import warnings

    path = write_spec(tmp_path, """
[axes]
"environment.boundary" = ["conductor", "insulator"]
"controller.feedforward" = [true, false]
""")
    plan = plan_sweep(*load_sweep_spec(path))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with SweepStore(tmp_path / "out", plan) as store:
            store.write(_fake(2))  # (insulator, true, seed 0)
        data = open_sweep(tmp_path / "out")
    assert data["environment.boundary"].values.tolist() == ["conductor", "insulator"]
    assert data["controller.feedforward"].values.tolist() == [True, False]
    cell = data.sel({"environment.boundary": "insulator", "controller.feedforward": True})
    assert int(cell.status.values.item()) == 1
