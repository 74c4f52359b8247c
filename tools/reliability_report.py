"""Write ``docs/reliability.md``: every bad input of issue 16 (and the new ones) run for real.

Each case runs the installed command line (``electrolocation …``) as a child process, in a
fresh temporary folder, and records its exit status and what it printed on stderr (temporary
paths shown as ``$TMP``). A case states the status it must end with; every user error must
exit 2 and print no traceback. The script exits 1 if any case disagrees, so it doubles as a
check::

    .venv/bin/python tools/reliability_report.py            # rewrite docs/reliability.md
    .venv/bin/python tools/reliability_report.py --check    # only check; write nothing

The output depends only on the package (no times, no random draws), except the one case whose
outcome is the machine's memory (the 200,000-trajectory scenario: its message states the
memory it compared with); that line is the only one that may differ between machines.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shlex
import signal
import struct
import subprocess
import sys
import tempfile
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "reliability.md"
CLI = [sys.executable, "-c", "import sys; from electrolocation.cli import main; sys.exit(main())"]
QUICK_RUN = ["--no-figures", "--quiet", "--set", "simulation.duration=0.5"]
QUICK_RIG = ["--simulated", "tunnel", "--trial", "0", "--no-figures", "--quiet",
             "--set", "simulation.duration=0.5"]


@dataclass
class Case:
    """One command line and the exit status it must end with."""

    section: str
    what: str
    argv: list[str]
    expect: tuple[int, ...] = (2,)
    prepare: Callable[[Path], None] | None = None
    code: str | None = None  # a Python snippet instead of a command line (API cases)
    notes: list[str] = field(default_factory=list)


def _png_header_only(width: int, height: int) -> bytes:
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b""))
            + chunk(b"IEND", b""))


def _files(tmp: Path) -> None:
    """The fixtures every case may name: a file, a used folder, scenarios, a huge bitmap."""
    (tmp / "a-file").write_text("not a folder\n")
    (tmp / "used").mkdir()
    (tmp / "used" / "notes.txt").write_text("the user's own notes\n")
    (tmp / "huge.png").write_bytes(_png_header_only(16000, 16000))
    (tmp / "huge-scene.toml").write_text(
        'name = "huge"\n[[bitmap]]\nfile = "huge.png"\nscale = 0.001\norigin = [0.0, 0.0]\n'
        'material = "aluminium"\n')
    (tmp / "no-controller.toml").write_text(
        'name = "no-controller"\n[environment]\nmodel = "tunnel"\nhalf_width = 0.15\n'
        '[simulation]\nduration = 0.5\ninitial_poses = [[0.0, 0.05, 0.0]]\n')
    (tmp / "in-obstacle.toml").write_text(
        'name = "in-obstacle"\n[environment]\nmodel = "scene"\nscene = "two-cylinders"\n'
        'panel_size = 0.02\n[estimator.design]\nmodel = "tunnel"\nhalf_width = 0.15\n'
        '[controller]\ndouble_pole = -1.75\n[simulation]\nduration = 1.0\n'
        'control_period = 0.1\ninitial_poses = [[0.0, -0.01, 0.0], [0.0, 0.12, 0.0]]\n')
    sys.path.insert(0, str(ROOT / "src"))
    from electrolocation.scenario import dump_scenario, load_scenario

    text = dump_scenario(load_scenario("tunnel"))
    head, _, tail = text.partition("initial_poses = ")
    tail = tail[tail.index("\n]\n") + 3:]
    poses = ", ".join(["[0.0, 0.0, 0.0]"] * 200_000)
    (tmp / "200k.toml").write_text(f"{head}initial_poses = [{poses}]\n{tail}")
    (tmp / "unstable.toml").write_text(text.replace("double_pole = -1.75",
                                                    "k_y = 20.0\nk_theta = -1.0"))


def _cases() -> list[Case]:
    cases: list[Case] = []
    folder_commands = {
        "run": ["run", "tunnel", *QUICK_RUN],
        "figures": ["figures", "ch2"],
        "rig run": ["rig", "run", *QUICK_RIG],
    }
    for name, argv in folder_commands.items():
        section = f"Output folder: `{name}`"
        cases += [
            Case(section, "`--out` is an existing file", [*argv, "--out", "{tmp}/a-file"]),
            Case(section, "`--out` lies below a file", [*argv, "--out", "{tmp}/a-file/out"]),
            Case(section, "`--out` cannot be created (no permission)",
                 [*argv, "--out", "/sys/electrolocation-out"]),
            Case(section, "`--out \"\"`", [*argv, "--out", ""]),
            Case(section, "`--out` holds files", [*argv, "--out", "{tmp}/used"]),
            Case(section, "`--overwrite` where `--out` holds files the command did not write",
                 [*argv, "--out", "{tmp}/used", "--overwrite"]),
        ]
    file_commands = {
        "rig calibrate": ["rig", "calibrate", "--simulated", "tunnel", "--readings", "2"],
        "scene show": ["scene", "show", "plates-tunnel"],
    }
    for name, argv in file_commands.items():
        section = f"Output file: `{name}`"
        cases += [
            Case(section, "`--out` is a folder", [*argv, "--out", "{tmp}"]),
            Case(section, "`--out` lies below a file",
                 [*argv, "--out", "{tmp}/a-file/out.json"]),
            Case(section, "`--out` cannot be created (no permission)",
                 [*argv, "--out", "/sys/electrolocation-out/x.png"]),
            Case(section, "`--out \"\"`", [*argv, "--out", ""]),
            Case(section, "`--out` exists (no `--overwrite`)", [*argv, "--out", "{tmp}/a-file"]),
        ]
    s = "Scenarios and runs"
    cases += [
        Case(s, "unknown scenario name", ["run", "tunel", "--out", "{tmp}/r"]),
        Case(s, "missing scenario file", ["run", "{tmp}/missing.toml", "--out", "{tmp}/r"]),
        Case(s, "unknown key", ["run", "tunnel", "--out", "{tmp}/r", "--set", "vehicle.sped=1"]),
        Case(s, "value of the wrong type",
             ["run", "tunnel", "--out", "{tmp}/r", "--set", "vehicle.speed=fast"]),
        Case(s, "negative duration",
             ["run", "tunnel", "--out", "{tmp}/r", "--set", "simulation.duration=-1"]),
        Case(s, "`control_period` longer than `duration`",
             ["run", "tunnel", "--out", "{tmp}/r", "--set", "simulation.control_period=30"]),
        Case(s, "a pose with two numbers",
             ["run", "tunnel", "--out", "{tmp}/r", "--set", "simulation.initial_poses=[[0, 0]]"]),
        Case(s, "an initial pose outside the tunnel",
             ["run", "tunnel", "--out", "{tmp}/r", "--set",
              "simulation.initial_poses=[[0, 0.05, 0], [0, 0.5, 0]]"]),
        Case(s, "an initial pose whose sensor touches the wall",
             ["run", "tunnel", "--out", "{tmp}/r", "--set",
              "simulation.initial_poses=[[0, 0.14, 0]]"]),
        Case(s, "an initial pose inside an obstacle (two-cylinders scene)",
             ["run", "{tmp}/in-obstacle.toml", "--out", "{tmp}/r", "--quiet"]),
        Case(s, "200,000 trajectories (memory estimated before any file is written)",
             ["run", "{tmp}/200k.toml", "--out", "{tmp}/r", "--quiet"]),
        Case(s, "unstable gains (k_y = 20, k_theta = -1) with `--strict`",
             ["run", "{tmp}/unstable.toml", "--out", "{tmp}/r", "--strict"]),
        Case(s, "a scenario without `[controller]` (allowed: documented default)",
             ["run", "{tmp}/no-controller.toml", "--out", "{tmp}/r", "--quiet",
              "--no-figures"], expect=(0, 1)),
    ]
    s = "Other commands"
    cases += [
        Case(s, "`image --receptors 100000`",
             ["image", "--model", "wall", "--pose", "0,0.1,0", "--receptors", "100000"]),
        Case(s, "`image --pose 0,x,0`", ["image", "--model", "wall", "--pose", "0,x,0"]),
        Case(s, "`image --pose 1,2`", ["image", "--model", "wall", "--pose", "1,2"]),
        Case(s, "`image --model nope`", ["image", "--model", "nope", "--pose", "0,0.1,0"]),
        Case(s, "`design --operating-point 0,x,0`", ["design", "--operating-point", "0,x,0"]),
        Case(s, "`design --model bem` without a scene", ["design", "--model", "bem"]),
        Case(s, "`figures ch3 --quick`", ["figures", "ch3", "--quick", "--out", "{tmp}/f"]),
        Case(s, "`figures nope`", ["figures", "nope", "--out", "{tmp}/f"]),
        Case(s, "`scene show` of a misspelt scene", ["scene", "show", "plates-tunel"]),
        Case(s, "`scene show` of a 16000×16000 bitmap", ["scene", "show",
                                                           "{tmp}/huge-scene.toml"]),
    ]
    s = "The rig"
    cases += [
        Case(s, "`rig run` without `--simulated` or `--config`", ["rig", "run", "--out",
                                                                   "{tmp}/r"]),
        Case(s, "`--trial 99`", ["rig", "run", *QUICK_RIG, "--trial", "99", "--out", "{tmp}/r"]),
        Case(s, "unknown fault kind", ["rig", "run", *QUICK_RIG, "--inject", "daq:melt@3",
                                       "--out", "{tmp}/r"]),
        Case(s, "unknown rig key", ["rig", "run", *QUICK_RIG, "--rig-set", "control.sped=1",
                                    "--out", "{tmp}/r"]),
        Case(s, "missing calibration file", ["rig", "run", *QUICK_RIG, "--calibration",
                                             "{tmp}/missing.json", "--out", "{tmp}/r"]),
        Case(s, "an initial pose outside the tunnel",
             ["rig", "run", *QUICK_RIG, "--set", "simulation.initial_poses=[[0, 0.5, 0]]",
              "--out", "{tmp}/r"]),
        Case(s, "`rig calibrate --readings 0`", ["rig", "calibrate", "--simulated", "tunnel",
                                                 "--readings", "0", "--out", "{tmp}/c.json"]),
        Case(s, "an injected stage alarm (a device fault, not a user error)",
             ["rig", "run", *QUICK_RIG, "--inject", "stage:alarm@2", "--out", "{tmp}/r"],
             expect=(3,)),
    ]
    s = "Results (the run's own outcome)"
    cases += [
        Case(s, "a run too short to converge", ["run", "tunnel", *QUICK_RUN, "--out",
                                                "{tmp}/r"], expect=(1,)),
        Case(s, "a start heading into the wall (collision)",
             ["run", "tunnel", "--no-figures", "--quiet", "--out", "{tmp}/r", "--set",
              "simulation.initial_poses=[[0, 0.09, 1.2]]", "--set", "simulation.duration=2"],
             expect=(1,)),
    ]
    s = "API"
    cases += [
        Case(s, "`Wall().clearance(pose, -1)`", [], code=(
            "from electrolocation.field import Wall; Wall().clearance([0, 0.1, 0], -1)"),
             expect=(1,)),
        Case(s, "`check_initial_poses` of a pose outside an arena", [], code=(
            "from electrolocation.field import Arena; from electrolocation.sensor import "
            "RingSensor; from electrolocation.navigate._start import check_initial_poses; "
            "check_initial_poses(Arena(radius=0.5), RingSensor(), [[0.6, 0, 0]])"),
             expect=(1,)),
    ]
    return cases


def _substitute(argv: list[str], tmp: Path) -> list[str]:
    return [part.replace("{tmp}", str(tmp)) for part in argv]


def _shown(argv: list[str]) -> str:
    return "electrolocation " + " ".join(shlex.quote(part).replace("{tmp}", "$TMP")
                                         for part in argv)


def _run(case: Case, tmp: Path) -> tuple[int, str]:
    env = {**os.environ, "PYTHONUNBUFFERED": "1", "COLUMNS": "100"}
    if case.code is not None:
        code = ("import sys\ntry:\n    " + case.code + "\nexcept Exception as error:\n"
                "    from electrolocation.errors import ElectrolocationError\n"
                "    print(f'{type(error).__name__} (package error: "
                "{isinstance(error, ElectrolocationError)}): {error}', file=sys.stderr)\n"
                "    sys.exit(1)\n")
        argv = [sys.executable, "-c", code]
    else:
        argv = [*CLI, *_substitute(case.argv, tmp)]
    done = subprocess.run(argv, capture_output=True, text=True, env=env, cwd=tmp, timeout=600)
    return done.returncode, done.stderr.replace(str(tmp), "$TMP")


def _signal_rows(tmp: Path) -> list[str]:
    """Stop real-time simulated rig runs (and a run) with one signal; what was left."""
    rows = []
    trials = [("SIGTERM after 2 iterations", signal.SIGTERM, False, 2, 143),
              ("SIGINT after 2 iterations", signal.SIGINT, False, 2, 130),
              ("SIGINT after 2 iterations, started with SIGINT ignored (a `&` job)",
               signal.SIGINT, True, 2, 130),
              ("SIGTERM during the move to the start pose", signal.SIGTERM, False, 0, 143)]
    for label, signum, ignored, after, expect in trials:
        out = tmp / f"sig-{len(rows)}"
        process = subprocess.Popen(
            [*CLI, "rig", "run", "--simulated", "tunnel", "--trial", "0", "--real-time",
             "--no-figures", "--out", str(out)], stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, cwd=tmp,
            preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignored
            else None)
        needle = b'"kind":"iteration"' if after else b'"kind":"trial"'
        while process.poll() is None:
            log = out / "log.jsonl"
            if log.exists() and log.read_bytes().count(needle) >= max(after, 1):
                break
            time.sleep(0.02)
        process.send_signal(signum)
        _, err = process.communicate(timeout=120)
        records = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
        last = records[-1]
        state = json.loads((out / "state.json").read_text())
        ok = (process.returncode == expect and "Traceback" not in err
              and last["kind"] == "fault" and last["stage"] == "halted"
              and last["motors"] == "off" and state["status"] == "interrupted")
        rows.append(f"| `rig run --real-time`: {label} | {process.returncode} | "
                    f"`{last['kind']}` ({last['fault']}): stage {last['stage']}, motors "
                    f"{last['motors']} | {state['status']} | {'yes' if ok else '**NO**'} |")
    return rows


def build() -> tuple[str, int]:
    """Run every case; return the Markdown and the number of cases that disagreed."""
    cases = _cases()
    failures = 0
    lines = [
        "# Reliability: bad input, signals and crashes",
        "",
        "<!-- generated by tools/reliability_report.py: do not edit by hand -->",
        "",
        "Every row below was produced by running the command line as a child process "
        "(`tools/reliability_report.py`, which rewrites this page and exits 1 if a row "
        "disagrees with its expected status). Temporary paths are shown as `$TMP`. Every "
        "user error exits 2 with a one-line message (argparse prints its usage first) and no "
        "traceback; the exit statuses are "
        "those of `electrolocation --help` (README, *Exit status*).",
        "",
        f"Generated with Python {platform.python_version()} on {platform.system()} "
        f"{platform.machine()}.",
    ]
    section = None
    with tempfile.TemporaryDirectory(prefix="electrolocation-reliability-") as name:
        tmp = Path(name)
        _files(tmp)
        for case in cases:
            if case.section != section:
                section = case.section
                lines += ["", f"## {section}", "", "| input | exit | message | as expected |",
                          "|---|---|---|---|"]
            for leftover in ("r", "f", "c.json"):
                path = tmp / leftover
                if path.is_dir():
                    import shutil

                    shutil.rmtree(path)
                elif path.exists():
                    path.unlink()
            status, err = _run(case, tmp)
            lines_out = err.strip().splitlines()
            # the command's own message starts with its name (argparse prints its usage first)
            starts = [i for i, line in enumerate(lines_out) if line.startswith("electrolocation")]
            own = lines_out[starts[-1]:] if starts else lines_out[-3:]
            message = " ".join(line.strip() for line in own[:4]) or "— (`--quiet`)"
            ok = status in case.expect and "Traceback" not in err and (
                status != 2 or len(own) == 1 or case.section == "API")
            failures += not ok
            shown = case.what + (f"<br>`{_shown(case.argv)}`" if case.argv else "")
            message = message.replace("|", "\\|")
            lines.append(f"| {shown} | {status} | {message} | "
                         f"{'yes' if ok else '**NO** (expected ' + str(case.expect) + ')'} |")
        lines += ["", "## Signals", "",
                  "One signal each; the rig is simulated on the real clock (`--real-time`). "
                  "The log's last record and `state.json` after the process ended:", "",
                  "| run | exit | last log record | state.json | as expected |",
                  "|---|---|---|---|---|"]
        rows = _signal_rows(tmp)
        failures += sum("**NO**" in row for row in rows)
        lines += rows
    lines += [
        "",
        "`kill -9` at 10 random (seeded) instants of `run` and of `rig run` leaves only "
        "complete files (JSON, TOML, NetCDF, PNG and the log all parse; `manifest.json`, when "
        "present, matches): `tests/cli/test_reliability.py::"
        "test_run_leaves_complete_files_after_kill_9` and `tests/hardware/test_rig.py::"
        "test_log_is_readable_after_a_kill_at_any_instant`.",
        "",
    ]
    return "\n".join(lines), failures


def main() -> int:
    """Write (or with ``--check`` only verify) docs/reliability.md; 1 if a case disagreed."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="write nothing")
    parser.add_argument("--out", type=Path, default=DOC, help="the Markdown file to write")
    args = parser.parse_args()
    text, failures = build()
    if not args.check:
        args.out.write_text(text, encoding="utf-8")
        print(f"wrote {args.out}")
    print(f"{failures} case(s) disagreed with their expected exit status", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
