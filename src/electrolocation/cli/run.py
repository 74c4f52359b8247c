"""``electrolocation run``: simulate a scenario (the main job)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The command line's sub-commands.
    """
    parser = subparsers.add_parser(
        "run",
        help="simulate a scenario and write its results folder",
        description=(
            "Simulate closed-loop electrolocation navigation for a built-in scenario (by name) "
            "or a scenario TOML file, and write the resolved scenario, summary.json, the time "
            "series (NetCDF) and figures to --out."
        ),
    )
    parser.add_argument("scenario", nargs="?", default="tunnel",
                        help="built-in scenario name or TOML file (default: tunnel)")
    parser.add_argument("--out", type=str, default=None,
                        help="results folder (default: results/<scenario>); must be new or "
                        "empty unless --overwrite")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an earlier run's results in --out (only the files "
                        "'run' writes; anything else there is refused)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="SECTION.KEY=VALUE", help="override a scenario value (TOML)")
    parser.add_argument("--strict", action="store_true",
                        help="refuse gains that make the nominal loop unstable (default: warn)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or table")
    parser.add_argument("--list", action="store_true", help="list the built-in scenarios")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ..jobs.scenario_run import RUN_FILES, run_scenario
    from ..results.folder import ResultsFolder
    from ..results.summary import summary_table
    from ..scenario import builtin_scenarios, load_scenario
    from ._exit import result_status

    if args.list:
        for name in builtin_scenarios():
            scenario = load_scenario(name)
            print(f"{name:<26} {scenario.description}  [{scenario.source}]")
        return 0
    overrides = list(args.overrides) + (["controller.strict=true"] if args.strict else [])
    scenario = load_scenario(args.scenario, overrides)
    out = args.out if args.out is not None else Path("results") / scenario.name
    folder = ResultsFolder(out, overwrite=args.overwrite, owned=RUN_FILES)
    args.results = folder.path
    result = run_scenario(scenario, folder, progress=not args.quiet, figures=not args.no_figures,
                          interrupts=getattr(args, "signals", None))
    if not args.quiet:
        print(f"{scenario.name}: {scenario.description}")
        print(summary_table(result.summary))
        print(f"results in {out}/ (summary.json, trajectories.nc, scenario.toml, figures, "
              "manifest.json)")
    return int(result_status(result.summary))
