"""``electrolocation sweep``: run a parameter sweep into a resumable Zarr store.

Exit status (:class:`._exit.ExitStatus`): 0 when every cell finished, 1 when some cell failed
(each is recorded with its error; ``--retry-failed`` runs them again), 2 for a bad spec or
folder, 130 / 143 when interrupted by SIGINT / SIGTERM (finished cells are kept: run the same
command again to go on).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``electrolocation`` command's sub-parsers.
    """
    parser = subparsers.add_parser(
        "sweep",
        help="run a parameter sweep (local processes or a Dask cluster) into a Zarr store",
        description=(
            "Run every cell of a sweep spec (a base scenario, grid axes or seeded random "
            "samples, replicated seeds, fixed overrides) and collect the per-cell metrics into "
            "one xarray dataset, written to --out as Zarr as cells finish. Rerunning the same "
            "command resumes: finished cells are skipped. See docs/sweeps.md."
        ),
    )
    parser.add_argument("spec", nargs="?", help="built-in sweep name or sweep TOML file")
    parser.add_argument("--out", type=Path, default=None,
                        help="sweep folder (default: results/sweeps/<name>)")
    engine = parser.add_argument_group("engine (default: local worker processes)")
    engine.add_argument("--workers", type=int, default=None, metavar="N",
                        help="worker processes (default: 1; 0 runs the cells in this process)")
    engine.add_argument("--dask", action="store_true",
                        help="start a distributed.LocalCluster of --workers workers")
    engine.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="use the Dask cluster at ADDRESS (e.g. tcp://host:8786)")
    engine.add_argument("--max-attempts", type=int, default=3, metavar="N",
                        help="runs of a cell whose worker process dies before it is recorded "
                        "as failed (default 3)")
    parser.add_argument("--retry-failed", action="store_true",
                        help="run the cells recorded as failed again")
    parser.add_argument("--figures", action="store_true",
                        help="write the spec's figures (plot = [...]) to DIR/figures/")
    parser.add_argument("--dry-run", action="store_true",
                        help="print the dimensions and cell count; run nothing")
    parser.add_argument("--list", action="store_true", help="list the built-in sweeps")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true", help="print one JSON object at the end")
    parser.set_defaults(handler=run)


def _renamed(error: Exception) -> Exception:
    """Name the CLI's options instead of the API's parameters in errors."""
    from ..errors import ParameterError

    names = {"out": "--out", "workers": "--workers", "max_attempts": "--max-attempts",
             "scheduler": "--scheduler", "dask": "--dask"}
    if isinstance(error, ParameterError) and error.parameter in names:
        return ParameterError(names[error.parameter], error.value, error.reason)
    return error


def _list() -> int:
    from ..sweep import builtin_sweeps, load_sweep_spec, plan_sweep
    from ._exit import ExitStatus

    for name in builtin_sweeps():
        spec, folder = load_sweep_spec(name)
        plan = plan_sweep(spec, folder, validate=False)
        shape = " × ".join(f"{dim} {n}" for dim, n in zip(plan.dims, plan.shape, strict=True))
        print(f"{name:<22} {len(plan.cells):>4} cells ({shape})  {spec.description}")
    return ExitStatus.OK


def _figures(out: Path, metrics: list[str]) -> list[Path]:
    from ..plots._style import save
    from ..plots.sweep import sweep_figure
    from ..sweep import open_sweep

    dataset = open_sweep(out)
    return [save(sweep_figure(dataset, metric), out / "figures" / f"{metric}.png")
            for metric in metrics]


def run(args: argparse.Namespace) -> int:
    """Handle ``electrolocation sweep``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status.
    """
    from ..errors import ParameterError
    from ..sweep import load_sweep_spec, make_backend, plan_sweep
    from ..sweep.store import check_out
    from ._exit import ExitStatus

    if args.list:
        return _list()
    if args.spec is None:
        raise ParameterError("SPEC", None, "give a sweep spec (a built-in name or a TOML "
                             "file; --list shows the built-in ones)")
    if args.dask and args.scheduler:
        raise ParameterError("--scheduler", args.scheduler, "give --dask or --scheduler")
    if args.scheduler and args.workers is not None:
        raise ParameterError("--workers", args.workers,
                             "the cluster at --scheduler has its own workers")
    spec, folder = load_sweep_spec(args.spec)
    plan = plan_sweep(spec, folder)
    out = args.out if args.out is not None else Path("results") / "sweeps" / spec.name
    if args.dry_run:
        payload = {"sweep": spec.name, "cells": len(plan.cells),
                   "dims": dict(zip(plan.dims, plan.shape, strict=True)), "out": str(out)}
        print(json.dumps(payload, indent=2) if args.json else
              f"{spec.name}: {len(plan.cells)} cells, "
              + " × ".join(f"{dim} {n}" for dim, n in zip(plan.dims, plan.shape, strict=True)))
        return ExitStatus.OK
    try:
        check_out(out, plan)  # before any worker starts
        backend = make_backend(1 if args.workers is None else args.workers, dask=args.dask,
                               scheduler=args.scheduler, max_attempts=args.max_attempts)
    except ParameterError as error:
        raise _renamed(error) from None
    report = _execute(plan, out, backend, args)
    figures = _figures(out, spec.plot) if args.figures else []
    summary = {
        "sweep": spec.name, "out": str(out), "engine": backend.description,
        "cells": report.total, "skipped": report.skipped, "ran": report.ran,
        "done": report.done, "failed": report.failed, "failed_total": report.failed_total,
        "seconds": round(report.seconds, 3),
        "figures": [str(path) for path in figures],
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    elif not args.quiet:
        print(f"{spec.name}: ran {report.ran} of {report.total} cells on {backend.description} "
              f"in {report.seconds:.1f} s ({report.skipped} already finished); "
              f"{report.failed_total} failed in all; dataset in {out / 'sweep.zarr'}")
    return ExitStatus.FAILED if report.failed_total else ExitStatus.OK


def _execute(plan, out: Path, backend, args: argparse.Namespace):
    from tqdm.auto import tqdm

    from ..errors import ParameterError
    from ..sweep import run_sweep

    bar = None

    def on_start(todo: int, finished: int) -> None:
        nonlocal bar
        if not args.quiet and finished:
            print(f"{plan.spec.name}: resuming, {finished} of {finished + todo} cells already "
                  "finished", file=sys.stderr)
        bar = tqdm(total=todo, desc=plan.spec.name, unit="cell", disable=args.quiet,
                   file=sys.stderr)

    def on_cell(outcome) -> None:
        if bar is not None:
            bar.update(1)
            if outcome.status == "failed":
                bar.write(f"cell {outcome.id} failed: {outcome.error}", file=sys.stderr)

    try:
        with backend:
            return run_sweep(plan, out, backend, retry_failed=args.retry_failed,
                             on_start=on_start, on_cell=on_cell)
    except ParameterError as error:
        raise _renamed(error) from None
    finally:
        if bar is not None:
            bar.close()
