"""Reliability of the command line: --out checks, exit statuses, signals, kills, big runs.

Every check here runs the real command (in process through ``main``, or as a child process
where signals and ``kill -9`` are involved).
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from electrolocation.cli import build_parser, main
from electrolocation.cli._exit import TABLE, ExitStatus, markdown_table, status_for
from electrolocation.errors import ConfigError, HardwareError, Interrupted, OutputError
from electrolocation.hardware.runlog import read_log

ROOT = Path(__file__).resolve().parents[2]

#: Each command that writes, with the arguments that make it quick (``--out`` appended).
FOLDER_COMMANDS = {
    "run": ["run", "tunnel", "--no-figures", "--quiet", "--set", "simulation.duration=0.5"],
    "figures": ["figures", "ch2"],
    "rig run": ["rig", "run", "--simulated", "tunnel", "--trial", "0", "--no-figures",
                "--quiet", "--set", "simulation.duration=0.5"],
}
FILE_COMMANDS = {
    "rig calibrate": ["rig", "calibrate", "--simulated", "tunnel", "--readings", "2"],
    "scene show": ["scene", "show", "plates-tunnel"],
}


def _child(*argv: str, sigint_ignored: bool = False) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-c", "import sys; from electrolocation.cli import main; "
         "sys.exit(main())", *argv],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
        preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if sigint_ignored
        else None,
    )


def _usage_error(argv: list[str], capsys) -> str:
    status = main(argv)
    err = capsys.readouterr().err
    assert status == 2, err
    assert "Traceback" not in err and err.count("\n") == 1, err
    return err


# --- the exit-status table ------------------------------------------------------------------


def test_exit_statuses_are_distinct_and_documented_in_help_and_readme():
    codes = [int(status) for status, _ in TABLE]
    assert len(set(codes)) == len(codes) == len(ExitStatus)
    assert {0, 1, 2, 3, 130, 143} <= set(codes)
    help_text = build_parser().format_help()
    for status, meaning in TABLE:
        assert f"{int(status):<4} {meaning}" in help_text
    assert markdown_table() in (ROOT / "README.md").read_text(encoding="utf-8")


def test_exceptions_map_onto_the_table():
    assert status_for(ConfigError("x.toml", "a", "bad")) is ExitStatus.USAGE
    assert status_for(OutputError("x", "is a file")) is ExitStatus.USAGE
    assert status_for(HardwareError("stage gone", device="stage")) is ExitStatus.DEVICE
    assert status_for(Interrupted(signal.SIGINT)) is ExitStatus.INTERRUPTED
    assert status_for(Interrupted(signal.SIGTERM)) is ExitStatus.TERMINATED
    assert status_for(ZeroDivisionError()) is None


def test_an_interrupt_inside_a_compiled_kernel_is_an_interrupt(monkeypatch, tmp_path, capsys):
    """numba turns a handler's exception into ``SystemError: CPUDispatcher(...) returned a
    result with an exception set``; the command reports the interrupt, not the SystemError."""
    def kernel(*args, **kwargs):
        try:
            raise Interrupted(signal.SIGINT)
        except Interrupted as interrupt:
            raise SystemError("CPUDispatcher(<function _row>) returned a result with an "
                              "exception set") from interrupt

    monkeypatch.setattr("electrolocation.jobs.scenario_run.run_scenario", kernel)
    assert main(["run", "tunnel", "--out", str(tmp_path / "run")]) == 130
    err = capsys.readouterr().err
    assert "interrupted (SIGINT)" in err and "SystemError" not in err


def test_an_unexpected_error_prints_one_line_and_keeps_the_traceback(monkeypatch, tmp_path,
                                                                     capsys):
    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("electrolocation.jobs.scenario_run.run_scenario", broken)
    out = tmp_path / "run"
    assert main(["run", "tunnel", "--out", str(out)]) == 70
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"full traceback in {out / 'traceback.txt'}" in err
    assert "ZeroDivisionError: a bug" in (out / "traceback.txt").read_text()


# --- --out ------------------------------------------------------------------------------------


@pytest.mark.parametrize("command", list(FOLDER_COMMANDS))
def test_folder_out_is_checked_before_any_work(command, tmp_path, capsys, monkeypatch):
    argv = FOLDER_COMMANDS[command]
    a_file = tmp_path / "a-file"
    a_file.write_text("not a folder")
    assert "is an existing file" in _usage_error([*argv, "--out", str(a_file)], capsys)
    below = a_file / "results"
    assert "which is a file" in _usage_error([*argv, "--out", str(below)], capsys)
    assert "is empty" in _usage_error([*argv, "--out", ""], capsys)
    # a non-empty folder is refused without --overwrite, and even with it if it holds
    # files the command did not write
    used = tmp_path / "used"
    used.mkdir()
    (used / "notes.txt").write_text("mine")
    assert "is not empty" in _usage_error([*argv, "--out", str(used)], capsys)
    assert "did not write" in _usage_error([*argv, "--out", str(used), "--overwrite"], capsys)
    assert (used / "notes.txt").read_text() == "mine"
    # a read-only file system (simulated: the probe write fails with EROFS)
    def read_only(folder):
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr("electrolocation.results.folder._probe_write", read_only)
    assert "read-only file system" in _usage_error([*argv, "--out", str(tmp_path / "ro")],
                                                   capsys)


@pytest.mark.parametrize("command", list(FILE_COMMANDS))
def test_file_out_is_checked_before_any_work(command, tmp_path, capsys):
    argv = FILE_COMMANDS[command]
    assert "is a folder" in _usage_error([*argv, "--out", str(tmp_path)], capsys)
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    assert "which is a file" in _usage_error([*argv, "--out", str(a_file / "x.png")], capsys)
    assert "is empty" in _usage_error([*argv, "--out", ""], capsys)
    assert "exists" in _usage_error([*argv, "--out", str(a_file)], capsys)
    assert a_file.read_text() == "x"


def test_out_that_cannot_be_created(capsys):
    # /sys refuses new entries even to root (permission bits do not stop root)
    err = _usage_error([*FOLDER_COMMANDS["run"], "--out", "/sys/electrolocation-test"], capsys)
    assert "--out" in err and "creating the folder" in err


def test_overwrite_replaces_only_the_commands_own_files(tmp_path, capsys):
    out = tmp_path / "run"
    argv = [*FOLDER_COMMANDS["run"], "--out", str(out)]
    assert main(argv) in (0, 1)
    first = json.loads((out / "manifest.json").read_text())
    assert "is not empty" in _usage_error(argv, capsys)
    assert main([*argv, "--overwrite", "--set", "simulation.seed=3"]) in (0, 1)
    second = json.loads((out / "manifest.json").read_text())
    assert second["meta"]["seed"] == 3 and first["meta"]["seed"] == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["manifest.json", *(entry["name"] for entry in second["files"])])


def test_a_rig_run_never_continues_another_runs_log(tmp_path, capsys):
    out = tmp_path / "rig"
    argv = [*FOLDER_COMMANDS["rig run"], "--out", str(out)]
    assert main(argv) in (0, 1)
    assert "is not empty" in _usage_error(argv, capsys)
    assert main([*argv, "--overwrite"]) in (0, 1)
    records = read_log(out / "log.jsonl").records
    assert [r["kind"] for r in records].count("start") == 1
    assert [r["seq"] for r in records] == list(range(len(records)))
    state = json.loads((out / "state.json").read_text())
    assert state["log_records"] == len(records)


# --- input checked where scenarios enter ------------------------------------------------------


@pytest.mark.parametrize(("pose", "index"), [("[[0.0, 0.0, 0.0], [0.0, 0.5, 0.0]]", 1),
                                              ("[[0.0, 0.14, 0.0]]", 0)])
def test_initial_poses_outside_the_water_are_refused(tmp_path, capsys, pose, index):
    out = tmp_path / "run"
    err = _usage_error(["run", "tunnel", "--out", str(out), "--set",
                        f"simulation.initial_poses={pose}"], capsys)
    assert f"simulation.initial_poses[{index}]" in err
    assert not any(out.iterdir())  # refused before anything was written


def test_a_run_too_big_for_memory_is_refused_before_writing(tmp_path, capsys, monkeypatch):
    from electrolocation.jobs import scenario_run

    monkeypatch.setattr(scenario_run, "_memory_budget", lambda: 4 << 30)
    poses = ", ".join(["[0.0, 0.0, 0.0]"] * 200_000)
    path = tmp_path / "big.toml"
    from electrolocation.scenario import dump_scenario, load_scenario

    text = dump_scenario(load_scenario("tunnel"))
    head, _, tail = text.partition("initial_poses = ")
    tail = tail[tail.index("\n]\n") + 3:]
    path.write_text(f"{head}initial_poses = [{poses}]\n{tail}")
    out = tmp_path / "big"
    err = _usage_error(["run", str(path), "--out", str(out), "--quiet"], capsys)
    assert "simulation.initial_poses" in err and "200000 trajectories" in err
    assert not any(out.iterdir())


def test_images_are_not_recorded_above_the_limit(monkeypatch):
    from electrolocation.jobs import scenario_run
    from electrolocation.scenario import load_scenario

    monkeypatch.setattr(scenario_run, "IMAGE_LIMIT", 1000)
    result = scenario_run.simulate_scenario(
        load_scenario("tunnel", ["simulation.duration=0.5"]))
    assert result.summary["images_recorded"] is False and result.trajectories.images is None
    monkeypatch.setattr(scenario_run, "IMAGE_LIMIT", 1 << 30)
    result = scenario_run.simulate_scenario(
        load_scenario("tunnel", ["simulation.duration=0.5"]))
    assert result.summary["images_recorded"] is True and result.trajectories.images is not None


# --- signals and kill -9 during `run` ---------------------------------------------------------

LONG_RUN = ["run", "tunnel", "--quiet", "--no-figures", "--set", "simulation.duration=5000"]


@pytest.mark.parametrize(("signum", "status", "ignored"), [
    (signal.SIGINT, 130, False), (signal.SIGTERM, 143, False), (signal.SIGINT, 130, True)])
def test_a_signal_during_run_ends_it_cleanly(tmp_path, signum, status, ignored):
    out = tmp_path / "run"
    process = _child(*LONG_RUN, "--out", str(out), sigint_ignored=ignored)
    while not (out / "scenario.toml").exists():  # written just before the simulation
        assert process.poll() is None, process.communicate()
        time.sleep(0.02)
    process.send_signal(signum)
    _, err = process.communicate(timeout=120)  # a guard against a hang, not a timing check
    assert process.returncode == status, err
    assert "interrupted" in err and "Traceback" not in err and "SystemError" not in err
    assert not (out / "manifest.json").exists()  # an interrupted run is marked incomplete


def test_run_leaves_complete_files_after_kill_9(tmp_path, rng, check_complete_files):
    argv = ["run", "tunnel", "--quiet", "--set", "simulation.duration=2"]
    whole = _child(*argv, "--out", str(tmp_path / "whole"))
    start = time.monotonic()
    whole.communicate(timeout=300)
    span = time.monotonic() - start  # how long a run lasts here: the kills fall inside it
    assert "manifest.json" in check_complete_files(tmp_path / "whole")
    seen = set()
    for attempt, delay in enumerate(rng.uniform(0.0, span, size=10)):
        out = tmp_path / f"kill{attempt}"
        process = _child(*argv, "--out", str(out))
        time.sleep(delay)
        process.kill()
        process.communicate(timeout=60)
        if out.exists():
            seen.update(check_complete_files(out))
    assert seen  # some kills landed after the first file was written
