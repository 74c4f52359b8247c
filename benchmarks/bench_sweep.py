"""Benchmark: a sweep on 1 and 2 local worker processes (and a Dask LocalCluster), side by side.

Cells are the built-in ``tunnel`` scenario (7 trajectories) with a long duration, so that one
cell takes a second or more; the grid is 4 double poles × ``--seeds`` seeds (pose jitter on).
Each repeat runs the same sweep into fresh folders on 1 worker, then on 2 (alternating, so that
load from elsewhere on the machine hits both alike), and reports:

* the median wall time of the sweep on each (workers already started: start-up is reported
  separately, it is paid once per run, not per cell), and the speed-up 1 → 2;
* the overhead per cell: the sweep's wall time on 1 worker minus the time spent inside the
  cells, per cell (submission, pickling, the journal record and the Zarr region write);
  and the same with near-empty cells (``--tiny``: 0.1 s simulated), where it dominates;
* that every run's dataset is identical to the first;
* the machine's own ceiling in the same run: the speed-up 1 → 2 processes of a plain Python
  loop (no NumPy, no I/O), so that a shared machine's load can be told from the engine's.

On Linux with ``sched_autogroup_enabled`` (this VM) the scheduler shares the CPU fairly between
*sessions*, whatever the number of processes in each: on a machine busy with other sessions, a
sweep's 2 workers together get what 1 would. ``--own-sessions`` moves each worker (and each
ceiling loop) into a session of its own (``os.setsid``) to measure the engine's scaling there —
a diagnostic of the benchmark, not something the package does.

Usage::

    python benchmarks/bench_sweep.py [--repeats 3] [--duration 120] [--seeds 2] [--dask]
                                     [--json results.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import xarray as xr

from electrolocation.sweep import (
    DaskBackend,
    ProcessBackend,
    evaluate,
    open_sweep,
    parse_sweep_spec,
    plan_sweep,
    run_sweep,
)


def _own_session() -> None:
    if os.getsid(0) != os.getpid():
        os.setsid()


def _evaluate_in_own_session(task):
    """``evaluate`` in a worker moved into a session of its own (``--own-sessions``)."""
    _own_session()
    return evaluate(task)


def _plan(duration: float, seeds: int):
    spec = parse_sweep_spec({
        "scenario": "tunnel", "name": f"bench-{duration:g}s", "seeds": seeds,
        "axes": {"controller.double_pole": [-1.0, -1.5, -2.0, -2.5]},
        "set": {"simulation.duration": duration},
        "jitter": {"initial_poses": [0.0, 0.01, 0.05]},
    })
    return plan_sweep(spec)


def _spin(own_session: bool) -> int:
    if own_session:
        _own_session()
    total = 0
    for i in range(3_000_000):
        total += i * i
    return total


def _ceiling(workers: int, own_sessions: bool, tasks: int = 4) -> float:
    """Seconds for ``tasks`` plain Python loops on ``workers`` processes (started first)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        list(pool.map(_spin, [own_sessions] * workers))
        start = time.perf_counter()
        list(pool.map(_spin, [own_sessions] * tasks))
        return time.perf_counter() - start


def _timed(plan, backend, out: Path) -> dict:
    load = os.getloadavg()[0]
    start = time.perf_counter()
    with backend:
        started = time.perf_counter()
        report = run_sweep(plan, out, backend)
    return {"startup_s": started - start, "sweep_s": report.seconds,
            "cells_s": sum(report.cell_seconds), "cells_cpu_s": sum(report.cell_cpu_seconds),
            "cells": report.ran, "load_before": load, "load_after": os.getloadavg()[0]}


def main() -> None:
    """Run the benchmark and print (optionally save) its results."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration", type=float, default=120.0,
                        help="simulated time per cell (s)")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--tiny", type=float, default=0.1,
                        help="simulated time of the near-empty cells (s)")
    parser.add_argument("--dask", action="store_true", help="also a 2-worker LocalCluster")
    parser.add_argument("--own-sessions", action="store_true",
                        help="each worker in a session of its own (see the notes above)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    plan = _plan(args.duration, args.seeds)
    runs: dict[str, list[dict]] = {"1 worker": [], "2 workers": []}
    if args.dask:
        runs["dask 2 workers"] = []
    reference = None
    ceiling: dict[int, list[float]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        for repeat in range(args.repeats):
            for workers in (1, 2):
                ceiling[workers].append(_ceiling(workers, args.own_sessions))
            for name in runs:
                out = root / f"{name.replace(' ', '-')}-{repeat}"
                function = _evaluate_in_own_session if args.own_sessions else evaluate
                backend = (ProcessBackend(1, function=function) if name == "1 worker" else
                           ProcessBackend(2, function=function) if name == "2 workers" else
                           DaskBackend(workers=2))
                runs[name].append(_timed(plan, backend, out))
                data = open_sweep(out)
                if reference is None:
                    reference = data
                else:
                    xr.testing.assert_identical(data, reference)
                shutil.rmtree(out)
                row = runs[name][-1]
                print(f"repeat {repeat + 1}, {name}: {row['sweep_s']:.2f} s (start-up "
                      f"{row['startup_s']:.2f} s; cells {row['cells_s']:.2f} s wall, "
                      f"{row['cells_cpu_s']:.2f} s CPU; load {row['load_before']:.1f} → "
                      f"{row['load_after']:.1f})", flush=True)
        tiny = _plan(args.tiny, args.seeds * 4)
        tiny_runs = [_timed(tiny, ProcessBackend(1), root / f"tiny-{i}")
                     for i in range(args.repeats)]

    def median(rows: list[dict], key: str) -> float:
        return statistics.median(row[key] for row in rows)

    cells = len(plan.cells)
    result = {
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, {platform.platform()}",
        "own_sessions": args.own_sessions,
        "cells": cells,
        "median_cell_s": median(runs["1 worker"], "cells_s") / cells,
        "median_cell_cpu_s": median(runs["1 worker"], "cells_cpu_s") / cells,
        "load_average": [min(r["load_before"] for rows in runs.values() for r in rows),
                         max(r["load_after"] for rows in runs.values() for r in rows)],
        "sweep_s": {name: median(rows, "sweep_s") for name, rows in runs.items()},
        "startup_s": {name: median(rows, "startup_s") for name, rows in runs.items()},
        "speedup_1_to_2": median(runs["1 worker"], "sweep_s") / median(runs["2 workers"],
                                                                       "sweep_s"),
        "overhead_per_cell_s": (median(runs["1 worker"], "sweep_s")
                                - median(runs["1 worker"], "cells_s")) / cells,
        "tiny_cells": len(tiny.cells),
        "tiny_cell_s": median(tiny_runs, "cells_s") / len(tiny.cells),
        "tiny_overhead_per_cell_s": (median(tiny_runs, "sweep_s")
                                     - median(tiny_runs, "cells_s")) / len(tiny.cells),
        "identical_datasets": True,
        "ceiling_speedup_1_to_2": statistics.median(ceiling[1]) / statistics.median(ceiling[2]),
        "runs": runs,
    }
    print(f"\n{cells} cells of {result['median_cell_s']:.2f} s wall, "
          f"{result['median_cell_cpu_s']:.2f} s CPU (median of {args.repeats} repeats, "
          f"{result['machine']}; load average {result['load_average'][0]:.1f} to "
          f"{result['load_average'][1]:.1f})")
    for name in runs:
        print(f"  {name:<15} sweep {result['sweep_s'][name]:6.2f} s   "
              f"start-up {result['startup_s'][name]:5.2f} s")
    print(f"  speed-up 1 -> 2 workers: {result['speedup_1_to_2']:.2f}x")
    print(f"  overhead per cell: {1e3 * result['overhead_per_cell_s']:.1f} ms; with "
          f"{result['tiny_cells']} near-empty cells ({1e3 * result['tiny_cell_s']:.1f} ms "
          f"each): {1e3 * result['tiny_overhead_per_cell_s']:.1f} ms")
    print(f"  the machine's ceiling (plain Python loops, 1 -> 2 processes, same run): "
          f"{result['ceiling_speedup_1_to_2']:.2f}x")
    print("  datasets identical across all runs")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2), encoding="utf-8")


if __name__ == "__main__":
    main()
