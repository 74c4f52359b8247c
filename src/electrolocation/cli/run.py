"""``electrolocation run``: simulate a scenario (the main job)."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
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
    parser.add_argument("--out", type=Path, default=None,
                        help="results folder (default: results/<scenario>)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="SECTION.KEY=VALUE", help="override a scenario value (TOML)")
    parser.add_argument("--strict", action="store_true",
                        help="refuse gains that make the nominal loop unstable (default: warn)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    parser.add_argument("--quiet", action="store_true", help="no progress bar or table")
    parser.add_argument("--list", action="store_true", help="list the built-in scenarios")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from ..runner import run_scenario, summary_table
    from ..scenario import builtin_scenarios, load_scenario

    if args.list:
        for name in builtin_scenarios():
            scenario = load_scenario(name)
            print(f"{name:<26} {scenario.description}  [{scenario.source}]")
        return 0
    overrides = list(args.overrides) + (["controller.strict=true"] if args.strict else [])
    scenario = load_scenario(args.scenario, overrides)
    out = args.out if args.out is not None else Path("results") / scenario.name
    result = run_scenario(scenario, out, progress=not args.quiet, figures=not args.no_figures)
    if not args.quiet:
        print(f"{scenario.name}: {scenario.description}")
        print(summary_table(result.summary))
        print(f"results in {out}/ (summary.json, trajectories.nc, scenario.toml, figures)")
    return 0 if not result.summary["any_collided"] else 1
