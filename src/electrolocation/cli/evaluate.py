"""``electrolocation evaluate``: navigators over seeded random fields (``docs/navigation.md``).

Exit status (:class:`._exit.ExitStatus`): 0 when the evaluation was written, 2 for bad options
or an unusable ``--out`` (checked before any work), 130 / 143 when interrupted (nothing but
complete files is left in ``--out``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

__all__ = ["register"]


def _names(text: str) -> tuple[str, ...]:
    return tuple(part.strip() for part in text.split(",") if part.strip())


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``evaluate`` sub-command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The ``electrolocation`` command's sub-parsers.
    """
    parser = subparsers.add_parser(
        "evaluate",
        help="run navigators over seeded random obstacle fields; success by density",
        description=(
            "Draw --fields random fields per material case (scene generate field, seeds "
            "--seed, --seed + 1, …), build each one's superposed image model, drive every "
            "--navigator from the same seeded starts and write DIR/evaluation.json (one case "
            "per material × navigator: success_rate, collision_rate, clearance distribution, "
            "path-length ratio, time to finish, success per density band; "
            "default_navigator) and DIR/evaluation.png. See docs/navigation.md."
        ),
    )
    parser.add_argument("--fields", type=int, metavar="N",
                        help="random fields per material case (default 100)")
    parser.add_argument("--seed", type=int, metavar="S",
                        help="generator seed of the first field (default 0)")
    parser.add_argument("--materials", type=_names, metavar="LIST",
                        help="comma-separated material cases (default all three)")
    parser.add_argument("--navigator", type=_names, metavar="LIST",
                        dest="navigators",
                        help="comma-separated navigators: wfi (the tunnel-designed baseline), "
                             "clutter, gap, guarded (gap with the nearest-image guard; its "
                             "lookup is simulated once, minutes, and cached) "
                             "(default wfi,clutter)")
    parser.add_argument("--scale", help="1m (default) or tank")
    parser.add_argument("--starts", type=int, metavar="K",
                        help="seeded starts per field (default 5)")
    parser.add_argument("--density-bands", type=lambda t: tuple(float(v) for v in t.split(",")),
                        metavar="EDGES",
                        help="comma-separated density band edges, per m² (default: one band)")
    parser.add_argument("--panel-size", type=float, metavar="H",
                        help="override the field scenario's largest panel (m): coarser is "
                             "faster and less exact")
    parser.add_argument("--turn-rate-limit", type=float, metavar="W",
                        help="the vehicle's turn-rate limit for every navigator (rad/s; default "
                             "the field scenario's: π at 1 m, π/2 at tank scale)")
    parser.add_argument("--time-budget", type=float, metavar="F",
                        help="simulated time of each start, as a multiple of the straight "
                             "course's time (default: the 1 m field scenarios' ratio)")
    parser.add_argument("--spec", type=Path, metavar="FILE",
                        help="a spec file: TOML with EvaluationSpec's fields (fields, seed, "
                             "materials, navigators, scale, …), or an earlier evaluation.json "
                             "to run the same evaluation again; the options above override it")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="results folder (new, or an earlier evaluation's with --overwrite)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace an earlier evaluation's files in --out")
    parser.add_argument("--no-figures", action="store_true", help="skip evaluation.png")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--json", action="store_true", help="print the record as JSON")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Handle ``electrolocation evaluate``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments.

    Returns
    -------
    int
        The exit status.
    """
    from tqdm import tqdm

    from ..errors import ParameterError
    from ..jobs.evaluation import EvaluationSpec, run_evaluation
    from ._exit import ExitStatus

    names = {"fields": "--fields", "seed": "--seed", "materials": "--materials",
             "navigators": "--navigator", "scale": "--scale", "starts": "--starts",
             "density_bands": "--density-bands", "panel_size": "--panel-size",
             "turn_rate_limit": "--turn-rate-limit", "time_budget": "--time-budget",
             "path": "--out"}
    # the defaults are EvaluationSpec's: only what was given is passed on
    given = {name: getattr(args, name) for name in names if name != "path"
             and getattr(args, name) is not None}
    try:
        spec = (EvaluationSpec(**given) if args.spec is None
                else EvaluationSpec.from_file(args.spec, **given))
    except ParameterError as error:
        # an option given is named as the option, a value from the spec file as its key there
        where = (names.get(error.parameter, error.parameter) if error.parameter in given
                 or args.spec is None else f"{args.spec}: {error.parameter}")
        raise ParameterError(where, error.value, error.reason) from None
    total = spec.fields * len(spec.materials)
    with tqdm(total=total, desc="evaluate", unit="field", disable=args.quiet,
              delay=1.0) as bar:
        record = run_evaluation(
            spec, args.out, overwrite=args.overwrite, figures=not args.no_figures,
            progress=not args.quiet,
            on_field=lambda material, seed: (bar.set_postfix_str(f"{material} {seed}"),
                                             bar.update(1)))
    if args.json:
        print(json.dumps(record, indent=2))
    else:
        print(f"{'material':<11} {'navigator':<9} {'starts':>6} {'success':>8} "
              f"{'collision':>9} {'u-turn':>7} {'finished':>8} {'clearance p5 (mm)':>18}")
        for case in record["cases"]:
            p5 = case["clearance"]["p5"]
            print(f"{case['material']:<11} {case['navigator']:<9} {case['starts']:>6} "
                  f"{100 * case['success_rate']:>7.1f}% {100 * case['collision_rate']:>8.1f}% "
                  f"{100 * case['uturn_rate']:>6.1f}% {100 * case['finish_rate']:>7.1f}% "
                  f"{'-' if p5 is None else f'{1000 * p5:.1f}':>18}")
        print(f"default navigator: {record['default_navigator']}; {record['elapsed_s']} s; "
              f"written to {args.out}")
    return ExitStatus.OK
