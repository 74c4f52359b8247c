"""The results folder of a sweep: a journal of finished cells and the Zarr dataset.

A sweep folder holds

``sweep.json``
    the manifest: the spec, the resolved base scenario and their digest (a rerun of another
    spec into the same folder is refused);
``cells/<id>.json``
    one record per finished cell (done or failed), each written to a temporary file and
    renamed into place, so it exists whole or not at all — a ``kill -9`` at any moment cannot
    lose or corrupt a finished cell;
``sweep.zarr``
    the xarray dataset, one chunk per cell and variable, written cell by cell as they finish
    (its ``status`` chunk last). It is kept in step with the journal: at the start of every run
    records missing from it are written again, and a store that cannot be read is rebuilt.

Only one process runs a sweep folder at a time (an advisory lock on ``.lock``).
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import platform
import shutil
import warnings
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path

import numpy as np
import tomli_w
import xarray as xr

from ..errors import ConfigError, ParameterError
from .cell import METRICS, CellOutcome
from .cells import SweepPlan

__all__ = ["STATUS", "SweepStore", "build_dataset", "check_out", "open_sweep",
           "package_versions"]

#: Status codes of the ``status`` variable.
STATUS = {"pending": 0, "done": 1, "failed": 2}
_FORMAT = 1
_MANIFEST = "sweep.json"
_CELLS = "cells"
_DATA = "sweep.zarr"
_LOCK = ".lock"


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a sweep's results depend on.

    Returns
    -------
    dict of str to str
    """
    versions = {"python": platform.python_version()}
    for name in ("electrolocation", "numpy", "scipy", "numba", "xarray", "zarr", "dask",
                 "distributed", "pydantic"):
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "absent"
    return versions


def _attrs(plan: SweepPlan) -> dict[str, str]:
    spec = plan.spec.model_dump(mode="json", by_alias=True, exclude_none=True)
    return {
        "sweep": plan.spec.name,
        "description": plan.spec.description,
        "spec": tomli_w.dumps(spec),
        "spec_json": plan.spec.as_json(),
        "base_scenario": plan.base_text,
        "digest": plan.digest,
        "versions": json.dumps(package_versions(), sort_keys=True),
    }


def _variables() -> dict[str, dict]:
    attrs = {name: {"units": units, "long_name": text} for name, (units, text) in METRICS.items()}
    attrs["status"] = {"flag_values": list(STATUS.values()),
                       "flag_meanings": " ".join(STATUS)}
    attrs["error"] = {"long_name": "error of a failed cell"}
    return attrs


def build_dataset(plan: SweepPlan, records: dict[int, dict], *, lazy: bool = False
                  ) -> xr.Dataset:
    """Build the sweep's dataset from its finished records (pending cells NaN, status 0).

    Parameters
    ----------
    plan : SweepPlan
        The sweep.
    records : dict of int to dict
        Finished cells' records, by id (see :meth:`SweepStore.records`).
    lazy : bool
        Dask arrays of one chunk per cell with nothing filled in (``records`` ignored): the
        template a store is created from.

    Returns
    -------
    xarray.Dataset
    """
    shape = plan.shape
    chunks = (1,) * len(shape)
    if lazy:
        import dask.array as da

        arrays = {name: da.full(shape, np.nan, chunks=chunks) for name in METRICS}
        arrays["status"] = da.zeros(shape, dtype=np.int8, chunks=chunks)
        arrays["error"] = da.full(shape, "", dtype=object, chunks=chunks)
    else:
        arrays = {name: np.full(shape, np.nan) for name in METRICS}
        arrays["status"] = np.zeros(shape, dtype=np.int8)
        arrays["error"] = np.full(shape, "", dtype=object)
        for cell in plan.cells:
            record = records.get(cell.id)
            if record is None:
                continue
            for name in METRICS:
                arrays[name][cell.index] = float(record["metrics"].get(name, np.nan))
            arrays["status"][cell.index] = STATUS[record["status"]]
            arrays["error"][cell.index] = record["error"]
    attrs = _variables()
    data = {name: (plan.dims, array, attrs[name]) for name, array in arrays.items()}
    # strings as variable-length (object) arrays: Zarr 3 has no specification for fixed-width
    coords = {name: (dims, np.asarray(values, dtype=object)
                     if any(isinstance(v, str) for v in values) else np.asarray(values))
              for name, (dims, values) in plan.coords.items()}
    return xr.Dataset(data, coords=coords, attrs=_attrs(plan))


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    with warnings.catch_warnings():
        # zarr 3 marks consolidated metadata as outside its format's specification
        warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
        # the template's error strings are objects: xarray loads them (all empty) to type them
        warnings.filterwarnings("ignore", message=".*dask array with dtype=object.*")
        yield


def open_sweep(out: str | Path) -> xr.Dataset:
    """Read a sweep folder's dataset (loaded into memory).

    Parameters
    ----------
    out : str or Path
        The sweep folder (or its ``sweep.zarr``).

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    ParameterError
        Not a sweep folder.
    """
    path = Path(out)
    if path.name != _DATA:
        path = path / _DATA
    if not path.is_dir():
        raise ParameterError("out", str(out), "no sweep dataset there (sweep.zarr)")
    with _quiet():
        return xr.open_zarr(path, consolidated=True).load()


def _atomic_write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


def check_out(root: str | Path, plan: SweepPlan) -> None:
    """Check that ``root`` can hold ``plan``'s sweep: absent, empty, or the same sweep.

    Parameters
    ----------
    root : str or Path
        The sweep folder.
    plan : SweepPlan
        The sweep.

    Raises
    ------
    ParameterError
        ``root`` is a file, a non-empty folder that is not a sweep, or a sweep of another
        spec or base scenario.
    """
    root = Path(root)
    if root.exists() and not root.is_dir():
        raise ParameterError("out", str(root), "is a file, not a folder")
    if not root.exists():
        return
    # a run killed while it was creating the folder leaves only its lock and temporary files
    if all(entry.name == _LOCK or (entry.name.startswith(".") and entry.name.endswith(".tmp"))
           for entry in root.iterdir()):
        return
    manifest = root / _MANIFEST
    if not manifest.is_file():
        raise ParameterError("out", str(root), "is a non-empty folder that is not a sweep "
                             "(no sweep.json): choose a new or empty folder")
    try:
        stored = json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        raise ParameterError("out", str(root), "its sweep.json is unreadable") from None
    if stored.get("format") != _FORMAT:
        raise ParameterError("out", str(root),
                             f"holds a sweep of store format {stored.get('format')!r}, "
                             f"this version writes {_FORMAT}")
    if stored.get("digest") != plan.digest:
        raise ParameterError(
            "out", str(root),
            f"holds another sweep ({stored.get('sweep')!r}, a different spec or base "
            "scenario): choose a new folder, or rerun the spec it was made with")


class SweepStore:
    """A sweep folder, opened for one run (holds its lock until :meth:`close`).

    Parameters
    ----------
    root : Path
        The folder: absent, empty, or a sweep of the same spec (resumed).
    plan : SweepPlan
        The sweep.

    Raises
    ------
    ParameterError
        ``root`` is a file, a non-empty folder that is not a sweep, a sweep of another spec,
        or is being run by another process.
    """

    def __init__(self, root: str | Path, plan: SweepPlan) -> None:
        self.root = Path(root)
        self.plan = plan
        self._by_id = {cell.id: cell for cell in plan.cells}
        check_out(self.root, plan)
        self.root.mkdir(parents=True, exist_ok=True)
        self._lock = open(self.root / _LOCK, "w")
        try:
            fcntl.flock(self._lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._lock.close()
            raise ParameterError("out", str(self.root),
                                 "another process is running this sweep") from None
        try:
            check_out(self.root, plan)  # again, now that no other process can change it
        except ParameterError:
            self.close()
            raise
        manifest = self.root / _MANIFEST
        if not manifest.exists():
            _atomic_write(manifest, json.dumps({
                "format": _FORMAT, "digest": plan.digest, "sweep": plan.spec.name,
                "spec": json.loads(plan.spec.as_json()), "base_scenario": plan.base_text,
                "dims": list(plan.dims), "shape": list(plan.shape),
            }, indent=2))
        (self.root / _CELLS).mkdir(exist_ok=True)
        for stale in [*(self.root / _CELLS).glob(".*.tmp"), *self.root.glob(".*.tmp")]:
            stale.unlink(missing_ok=True)
        self._group = None
        self._sync()

    # -- opening ------------------------------------------------------------------------------

    def _sync(self) -> None:
        """Bring ``sweep.zarr`` in step with the journal (rebuild it if unreadable)."""
        import zarr

        records = self.records()
        path = self.root / _DATA
        status = None
        if path.is_dir():
            try:
                with _quiet():
                    group = zarr.open_group(str(path), mode="r+")
                    status = np.asarray(group["status"][...])
                if status.shape != self.plan.shape:
                    status = None
            except Exception:  # any unreadable store is rebuilt from the journal
                status = None
        if status is None:
            shutil.rmtree(path, ignore_errors=True)
            with _quiet():
                build_dataset(self.plan, {}, lazy=True).to_zarr(
                    path, mode="w", compute=False, consolidated=True,
                    encoding={"status": {"fill_value": 0}})
                group = zarr.open_group(str(path), mode="r+")
            status = np.zeros(self.plan.shape, dtype=np.int8)
        self._group = group
        for cell_id, record in records.items():
            cell = self._by_id[cell_id]
            if status[cell.index] != STATUS[record["status"]]:
                self._write_zarr(cell_id, record)

    # -- reading ------------------------------------------------------------------------------

    def records(self) -> dict[int, dict]:
        """Read the journal: every finished cell's record, by id.

        Returns
        -------
        dict of int to dict
            ``{"id", "status" ("done" or "failed"), "metrics", "error", "seconds",
            "cpu_seconds", "attempts", "worker"}``.
        """
        records = {}
        for path in sorted((self.root / _CELLS).glob("*.json")):
            try:
                record = json.loads(path.read_text(encoding="utf-8"))
                cell_id = int(record["id"])
            except (OSError, ValueError, KeyError, TypeError):
                continue  # not one of ours; a record is never half-written
            if cell_id in self._by_id and record.get("status") in ("done", "failed"):
                records[cell_id] = record
        return records

    def pending(self, *, retry_failed: bool = False) -> list[int]:
        """Ids of the cells still to run.

        Parameters
        ----------
        retry_failed : bool
            Also run the cells recorded as failed.

        Returns
        -------
        list of int
        """
        records = self.records()
        return [cell.id for cell in self.plan.cells
                if cell.id not in records
                or (retry_failed and records[cell.id]["status"] == "failed")]

    def dataset(self) -> xr.Dataset:
        """Read the dataset as stored in ``sweep.zarr`` (loaded).

        Returns
        -------
        xarray.Dataset
        """
        return open_sweep(self.root)

    # -- writing ------------------------------------------------------------------------------

    def write(self, outcome: CellOutcome) -> None:
        """Record a finished cell: its journal record, then its region of the dataset.

        Parameters
        ----------
        outcome : CellOutcome
            The finished cell.
        """
        if outcome.id not in self._by_id:
            raise ConfigError(str(self.root), "", f"cell {outcome.id} is not in this sweep")
        if outcome.status not in ("done", "failed"):
            raise ConfigError(str(self.root), "", f"cell status {outcome.status!r}")
        record = {
            "id": outcome.id, "status": outcome.status,
            "metrics": {name: _jsonable(outcome.metrics.get(name, np.nan)) for name in METRICS}
            if outcome.status == "done" else {},
            "error": outcome.error, "seconds": outcome.seconds,
            "cpu_seconds": outcome.cpu_seconds, "attempts": outcome.attempts,
            "worker": outcome.worker,
        }
        _atomic_write(self.root / _CELLS / f"{outcome.id:07d}.json", json.dumps(record))
        self._write_zarr(outcome.id, record)

    def _write_zarr(self, cell_id: int, record: dict) -> None:
        index = self._by_id[cell_id].index
        group = self._group
        with _quiet():
            for name in METRICS:
                group[name][index] = float(record["metrics"].get(name, np.nan))
            group["error"][index] = record["error"]
            group["status"][index] = STATUS[record["status"]]  # last: marks the cell written

    def close(self) -> None:
        """Release the folder's lock."""
        if not self._lock.closed:
            fcntl.flock(self._lock, fcntl.LOCK_UN)
            self._lock.close()

    def __enter__(self) -> SweepStore:
        """Use as a context manager (closes on exit)."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Release the lock."""
        self.close()


def _jsonable(value: float) -> float | str:
    """JSON has no NaN or infinities: keep them as strings ``float()`` reads back."""
    value = float(value)
    return value if np.isfinite(value) else repr(value)
