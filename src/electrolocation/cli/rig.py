"""``electrolocation rig``: run, calibrate and check the tank rig (Chapter 5).

``rig run --simulated SCENARIO --out DIR`` runs the whole operation sequence on simulated devices
in the scenario's world (on a simulated clock unless ``--real-time``); ``rig run --config
RIG.toml --out DIR`` runs it on the configured devices. ``rig calibrate`` records the nominal
(obstacle-free) readings; ``rig check`` talks to every device without moving anything.

Exit status: 0 done, 1 a trial collided or did not converge, 2 bad input (also ``--out``), 3 a
hardware fault (the rig held the stage and cut the motors first), 130 interrupted by SIGINT
(Ctrl-C), 143 terminated by SIGTERM (both made safe the same way).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["register"]


def _source(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--simulated", metavar="SCENARIO",
                       help="simulated devices in this scenario's world (built-in name or TOML)")
    parser.add_argument("--config", type=Path, metavar="RIG.toml",
                        help="rig configuration (devices, workspace, control step); with "
                        "--simulated its devices are replaced by simulated twins")
    parser.add_argument("--rig-set", dest="rig_overrides", action="append", default=[],
                        metavar="SECTION.KEY=VALUE", help="override a rig config value (TOML)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="SECTION.KEY=VALUE", help="override a scenario value (TOML)")


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``rig`` command.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        The command line's sub-commands.
    """
    parser = subparsers.add_parser(
        "rig", help="run, calibrate or check the tank rig (real or simulated devices)",
        description=__doc__.split("\n\n")[1],
    )
    commands = parser.add_subparsers(dest="rig_command", metavar="ACTION")
    commands.required = True

    run = commands.add_parser("run", help="run the operation sequence and write a results folder")
    _source(run)
    run.add_argument("--out", type=str, required=True,
                     help="results folder (new or empty unless --overwrite)")
    run.add_argument("--overwrite", action="store_true",
                     help="replace an earlier rig run's results in --out (its files only)")
    run.add_argument("--real-time", action="store_true",
                     help="pace simulated devices in real time (default: simulated clock)")
    run.add_argument("--trial", dest="trials", type=int, action="append", default=None,
                     metavar="N", help="run only the scenario's initial pose N (repeatable)")
    run.add_argument("--calibration", type=Path, help="nominal calibration JSON")
    run.add_argument("--inject", action="append", default=[], metavar="DEVICE:KIND@CALL",
                     help="inject a fault into a simulated device (fire drill), e.g. "
                     "daq:timeout@3")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--quiet", action="store_true", help="print only faults")
    run.set_defaults(handler=_run)

    calibrate = commands.add_parser("calibrate",
                                    help="record the nominal (obstacle-free) readings")
    _source(calibrate)
    calibrate.add_argument("--out", type=str, required=True,
                           help="calibration JSON to write (new unless --overwrite)")
    calibrate.add_argument("--overwrite", action="store_true",
                           help="replace an existing calibration file")
    calibrate.add_argument("--readings", type=int, default=None,
                           help="acquisitions to average (default: [calibration] readings)")
    calibrate.set_defaults(handler=_calibrate)

    check = commands.add_parser("check", help="talk to every device without moving anything")
    _source(check)
    check.set_defaults(handler=_check)


def _config(args: argparse.Namespace):
    from ..errors import ConfigError
    from ..hardware.config import load_rig_config

    if args.simulated is None and args.config is None:
        raise ConfigError("electrolocation rig", "", "give --simulated SCENARIO or --config "
                          "RIG.toml")
    config = load_rig_config(args.config, args.rig_overrides, scenario=args.simulated)
    if args.overrides:
        config = config.model_copy(update={
            "scenario_overrides": [*config.scenario_overrides, *args.overrides]})
    if args.simulated is not None:
        config = config.all_simulated()
    return config


def _fault_message(command: str, fault, out: Path | None) -> str:
    safe = fault.safe
    motors = {"off": "motors off (relay acknowledged)",
              "off (fail-safe)": "motors off by the relay's link-loss fail-safe "
              "(not acknowledged)"}.get(safe.motors, "motors state UNKNOWN")
    lines = [
        f"electrolocation rig {command}: "
        f"{'INTERRUPTED' if fault.interrupted else 'FAULT'} ({fault.kind}) at "
        f"{fault.where}: {fault.cause if str(fault.cause) else fault.kind}",
        f"  what the rig did: stopped; stage {safe.stage} (feed hold); {motors}",
    ]
    for note in safe.notes:
        lines.append(f"  note: {note}")
    if out is not None:
        lines.append(f"  state: {out / 'state.json'}; log: {out / 'log.jsonl'} "
                     f"({fault.result.iterations} iterations logged)")
    lines.append(f"  check: {fault.check}")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from ..hardware.faults import parse_fault
    from ..hardware.rig import RigFault
    from ..jobs.rig import run_session, timing_table
    from ..jobs.rig.run import RIG_FILES, check_trials
    from ..results.folder import ResultsFolder
    from ..results.summary import summary_table
    from ._exit import result_status

    config = _config(args)
    faults = [parse_fault(text) for text in args.inject]
    if faults and not config.simulated:
        from ..errors import ConfigError

        raise ConfigError("--inject", " ".join(args.inject),
                          "faults can only be injected into simulated devices")
    check_trials(config, args.trials)
    if args.calibration is not None:
        from ..jobs.rig import load_calibration

        load_calibration(args.calibration)  # readable before any work; matched to the rig later
    folder = ResultsFolder(args.out, overwrite=args.overwrite, owned=RIG_FILES)
    args.results = folder.path
    try:
        session = run_session(config, folder, real_time=args.real_time,
                              calibration=args.calibration, trials=args.trials, faults=faults,
                              figures=not args.no_figures,
                              interrupts=getattr(args, "signals", None))
    except RigFault as fault:
        print(_fault_message("run", fault, folder.path), file=sys.stderr)
        return fault.exit_status
    summary = session.summary
    if not args.quiet:
        print(f"{session.setup.scenario.name} on the rig "
              f"({'simulated' if config.simulated else 'real'} devices): "
              f"{session.setup.scenario.description}")
        print(summary_table(summary))
        print()
        print(timing_table(summary["timing"]))
        print(f"results in {args.out}/ (summary.json, log.jsonl, state.json, trajectories.nc, "
              "calibration.json, figures, manifest.json)")
    return int(result_status(summary))


def _calibrate(args: argparse.Namespace) -> int:
    from ..jobs.rig import record_calibration, save_calibration, set_up
    from ..results.folder import prepare_output_file

    config = _config(args)
    readings = args.readings if args.readings is not None else config.calibration.readings
    if readings < 1:
        from ..errors import ParameterError

        raise ParameterError("--readings", readings, "must be at least 1")
    out = prepare_output_file(args.out, overwrite=args.overwrite)
    setup = set_up(config, stream="calibration noise", world=False)
    try:
        calibration = record_calibration(setup, readings)
    finally:
        setup.close()
    save_calibration(out, calibration)
    nominal = calibration.nominal
    print(f"nominal calibration: {calibration.readings} readings of {calibration.channels} "
          f"channels; RMS {1e3 * nominal.min():.3f}–{1e3 * nominal.max():.3f} mV, spread "
          f"≤ {1e6 * calibration.spread.max():.1f} µV")
    print(f"written to {out}")
    return 0


def _check(args: argparse.Namespace) -> int:
    from ..jobs.rig import check_rig

    rows = check_rig(_config(args))
    for row in rows:
        print(f"{row['device']:<12} {'OK' if row['ok'] else 'FAIL':<5} {row['detail']}")
    ok = all(row["ok"] for row in rows)
    print("all devices answered" if ok else "some checks FAILED")
    return 0 if ok else 3
