"""The operation sequence: convergence like the simulation, the run log, and every fault.

The fault cases also produce the fault table of ``docs/rig.md``: each case builds its table row
from what it observed, and the row must appear there verbatim.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from electrolocation.hardware.clock import SimulatedClock
from electrolocation.hardware.config import load_rig_config
from electrolocation.hardware.faults import Fault
from electrolocation.hardware.rig import RigFault
from electrolocation.hardware.runlog import read_log
from electrolocation.jobs.rig import (
    _calibration_for,
    run_session,
    save_calibration,
    set_up,
)
from electrolocation.results import metrics_with_convergence

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "rig.md"
ITERATION_FIELDS = {"t", "trial", "k", "time", "pose_commanded", "pose", "amplitudes", "image",
                    "estimate", "command", "target", "reached", "clearance", "timing", "flags"}


def config(*overrides, scenario="tunnel"):
    return load_rig_config(None, list(overrides), scenario=scenario).all_simulated()


@pytest.fixture(scope="module")
def nominal(tmp_path_factory):
    """A calibration recorded once in the simulated world's free water (saved as a file)."""
    setup = set_up(config(), clock=SimulatedClock())
    try:
        calibration = _calibration_for(setup, None)[0]
    finally:
        setup.close()
    return save_calibration(tmp_path_factory.mktemp("calibration") / "nominal.json",
                            calibration)


def session(cfg, nominal, out, *, faults=(), setup=None, trials=(0,)):
    setup = setup or set_up(cfg, clock=SimulatedClock(), faults=faults)
    return setup, run_session(cfg, out, calibration=nominal, trials=list(trials), faults=faults,
                              figures=False, setup=setup)


def check_log(path: Path, iterations: int) -> None:
    """Assert that the log is whole: every record parses, seq counts up, ``iterations`` logged."""
    contents = read_log(path)
    assert contents.truncated is None
    records = contents.of_kind("iteration")
    assert len(records) == iterations
    assert [r["seq"] for r in contents.records] == list(range(len(contents.records)))
    assert contents.records[0]["kind"] == "start"
    for record in records:
        assert ITERATION_FIELDS <= set(record)
        assert len(record["amplitudes"]) == 16 and len(record["image"]) == 16


def test_simulated_rig_repeats_exactly_from_its_seed(nominal, tmp_path):
    """Processing is charged a fixed time on the simulated clock, so CPU jitter cannot leak
    into the simulated noise and drift: two runs give identical images and paths."""
    cfg = config("control.duration=1.0")
    runs = [session(cfg, nominal, tmp_path / f"run{i}")[1].result.trajectories for i in (1, 2)]
    np.testing.assert_array_equal(runs[0].images, runs[1].images)
    np.testing.assert_array_equal(runs[0].poses, runs[1].poses)


def test_simulated_rig_converges_like_the_simulation(nominal, tmp_path):
    cfg = config("control.duration=12.0")
    setup = set_up(cfg, clock=SimulatedClock())
    poses = np.array(setup.scenario.simulation.initial_poses)[[0, 4]]
    simulated = setup.assembly.loop.simulate(poses, setup.scenario.simulation.duration)
    estimator = setup.assembly.estimator
    _, outcome = session(cfg, nominal, tmp_path, setup=setup, trials=(0, 4))
    result, summary = outcome.result, outcome.summary
    assert summary["all_converged"] and not summary["any_collided"], summary["trajectories"]
    assert all(row["converged"] for row in metrics_with_convergence(simulated))
    # the same path as the noiseless simulation, to within the noise of the readings
    gap = np.abs(result.trajectories.poses[..., 1] - simulated.poses[..., 1])
    assert np.nanmax(gap) < 0.01
    # the rig's estimates and commands are the simulation's objects applied to its images
    images = result.trajectories.images[:, 0]
    np.testing.assert_allclose(result.trajectories.estimates[:, 0], estimator(images),
                               rtol=1e-12, atol=1e-15)
    check_log(tmp_path / "log.jsonl", 2 * (setup.settings.steps + 1))
    # summary.json: the format of `electrolocation run` plus timing
    written = json.loads((tmp_path / "summary.json").read_text())
    run_keys = {"scenario", "seed", "design", "controller", "tolerances", "all_converged",
                "any_collided", "trajectories", "electrolocation_version", "wall_time_s"}
    assert run_keys <= set(written)
    timing = written["timing"]
    assert {"acquire", "process", "move", "process_share"} <= set(timing)
    assert timing["acquire"] == pytest.approx(0.005 + 781 / 15625)
    assert timing["process_share"] > 0  # measured CPU time: no bound that depends on load
    assert json.loads((tmp_path / "state.json").read_text())["status"] == "completed"


def test_the_docs_convergence_claim_matches_the_run(nominal, tmp_path):
    """docs/rig.md states how many of the tunnel's starts converge on the simulated rig (the
    quick-start run, every trial); the run decides, and its table must be the docs' table."""
    from electrolocation.results.summary import summary_table

    cfg = config()
    outcome = session(cfg, nominal, tmp_path, trials=range(7))[1]
    rows = outcome.summary["trajectories"]
    converged = sum(row["converged"] for row in rows)
    words = dict(enumerate(["No", "One", "Two", "Three", "Four", "Five", "Six", "Seven"]))
    text = " ".join(DOCS.read_text(encoding="utf-8").split())
    assert f"**{words[converged]} of the seven starts converge**" in text
    table = summary_table(outcome.summary).splitlines()
    assert all(" ".join(line.split()) in text for line in table[:len(rows) + 3])


# --- faults ---------------------------------------------------------------------------------

# label, injection, overrides, faults, expected kind
CASES = [
    ("DAQ timeout", "daq:timeout@3", (), [Fault("daq", "timeout", 3)], "daq-timeout"),
    ("DAQ call hangs", "daq:hang@3", ("daq.timeout=0.05", "watchdog.acquire_margin=0.2"),
     [Fault("daq", "hang", 3)], "device-timeout"),
    ("stage serial link lost", "stage:link-lost@3", (), [Fault("stage", "link-lost", 3)],
     "link-lost"),
    ("stage error (GRBL error:N)", "stage:error@3", (), [Fault("stage", "error", 3)],
     "stage-error"),
    ("stage alarm (hard limit)", "stage:alarm@3", (), [Fault("stage", "alarm", 3)],
     "stage-alarm"),
    ("target not reached", "stage:stall@3", (), [Fault("stage", "stall", 3)],
     "target-not-reached"),
    ("stage call hangs", "stage:hang@3", ("watchdog.move_margin=0.3",),
     [Fault("stage", "hang", 3)], "device-timeout"),
    ("relay link lost", "relay:link-lost@5", (), [Fault("relay", "link-lost", 5)],
     "link-lost"),
    ("relay refuses (NAK)", "relay:nak@5", (), [Fault("relay", "nak", 5)], "relay-error"),
    ("move outside the workspace", "workspace x = [-0.01, 0.03] m", (
        "workspace.x=[-0.01, 0.03]", "workspace.y=[-0.2, 0.2]"), [], "workspace"),
    ("Ctrl-C during a device call", "daq:interrupt@3", (), [Fault("daq", "interrupt", 3)],
     "interrupted"),
]


def check_row(line: str) -> None:
    """The row must be in docs/rig.md; ``FAULT_TABLE_OUT=file`` collects rows instead."""
    collect = os.environ.get("FAULT_TABLE_OUT")
    if collect:
        with open(collect, "a", encoding="utf-8") as handle:
            handle.write(line + "\n")
        return
    assert line in DOCS.read_text(encoding="utf-8"), f"docs/rig.md lacks the row:\n{line}"


def row(label, injection, fault: RigFault, test: str) -> str:
    """The docs' table row; called only after ``check_log`` passed (the log is intact)."""
    phase = fault.where.rsplit(", ", 1)[-1]
    stage = {"halted": "feed hold sent", "unknown": "feed hold not delivered"}[fault.safe.stage]
    did = (f"stopped in '{phase}'; {stage}; motors off; state written; exit "
           f"{fault.exit_status}")
    motors = {"off": "yes (acknowledged)", "off (fail-safe)": "yes (relay fail-safe)"}.get(
        fault.safe.motors, "NO")
    return f"| {label} | `{injection}` | {did} | {motors} | yes | `{test}` |"


@pytest.mark.parametrize(("label", "injection", "overrides", "faults", "kind"), CASES,
                         ids=[case[0] for case in CASES])
def test_fault_stops_safely(nominal, tmp_path, label, injection, overrides, faults, kind):
    cfg = config("control.duration=1.0", *overrides)
    setup = set_up(cfg, clock=SimulatedClock(), faults=faults)
    relay, stage = setup.devices.relay, setup.devices.stage
    with pytest.raises(RigFault) as info:
        session(cfg, nominal, tmp_path, faults=faults, setup=setup)
    fault = info.value
    assert fault.kind == kind, fault
    assert relay.powered is False and fault.safe.motors_off
    if kind == "link-lost" and label.startswith("stage"):
        assert not stage.halted and fault.safe.stage == "unknown"
    else:
        assert stage.halted and fault.safe.stage == "halted"
    assert fault.check and str(fault)
    check_log(tmp_path / "log.jsonl", fault.result.iterations)
    last = read_log(tmp_path / "log.jsonl").records[-1]
    assert last["kind"] == "fault" and last["fault"] == kind and last["motors"].startswith("off")
    state = json.loads((tmp_path / "state.json").read_text())
    assert state["fault"] == kind and state["motors"] == fault.safe.motors
    assert state["iterations"] == fault.result.iterations and state["check"]
    assert fault.exit_status == (130 if kind == "interrupted" else 3)
    check_row(row(label, injection, fault, "test_fault_stops_safely"))


@pytest.mark.parametrize("on_flag", ["hold", "record"])
def test_a_clipped_reading_does_not_drive_the_controller(nominal, tmp_path, on_flag):
    """All 16 channels clipped (``daq:clip``): by default (``on_flag = "hold"``) the navigator
    keeps its last command and estimate; ``"record"`` acts on the reading, which is what
    makes the default matter."""
    overrides = ("control.duration=1.0",) + (() if on_flag == "hold" else
                                             ("signal.on_flag=record",))
    cfg = config(*overrides)
    assert cfg.signal.on_flag == on_flag
    faults = [Fault("daq", "clip", 4)]
    session(cfg, nominal, tmp_path, faults=faults)
    iterations = read_log(tmp_path / "log.jsonl").of_kind("iteration")
    flagged = [i for i, r in enumerate(iterations) if len(r["flags"]["clipped"]) == 16]
    assert len(flagged) == 1 and flagged[0] > 0
    k = flagged[0]
    before, clipped = iterations[k - 1], iterations[k]
    held = (clipped["command"] == before["command"]
            and clipped["estimate"] == before["estimate"])
    assert held is (on_flag == "hold"), (before, clipped)


def test_collision_ends_the_trial_with_motors_off(nominal, tmp_path):
    cfg = config("control.duration=2.0", "scenario_overrides=['simulation.initial_poses="
                 "[[0.0, 0.1, 1.2]]']")
    setup = set_up(cfg, clock=SimulatedClock())
    relay = setup.devices.relay
    simulated = setup.assembly.loop.simulate(np.array([[0.0, 0.1, 1.2]]), 2.0)
    _, outcome = session(cfg, nominal, tmp_path, setup=setup)
    assert simulated.collided.all()
    assert outcome.summary["any_collided"] and relay.powered is False
    assert read_log(tmp_path / "log.jsonl").of_kind("collision")


# --- real serial protocols end to end (pseudo-terminal peers) -----------------------------

GRBL_CASES = [
    ("GRBL link lost (pty peer closes)", "peer drops the link in move 3", "drop_on_move", 3,
     "link-lost"),
    ("GRBL ALARM:1 (pty peer)", "peer raises ALARM:1 in move 3", "alarm_on_move", 3,
     "stage-alarm"),
    ("GRBL stops short (pty peer)", "peer idles short in move 3", "stall_on_move", 3,
     "target-not-reached"),
]


@pytest.mark.parametrize(("label", "injection", "knob", "move", "kind"), GRBL_CASES,
                         ids=[case[0] for case in GRBL_CASES])
def test_grbl_and_relay_over_ptys(nominal, tmp_path, grbl_peer, relay_peer, label, injection,
                                  knob, move, kind):
    peer = grbl_peer(speed_up=200.0)
    setattr(peer, knob, move)
    cfg = load_rig_config(None, [
        "stage.driver='grbl'", f"stage.port='{peer.port}'", "stage.startup_delay=0.0",
        "stage.poll_interval=0.002", "relay.driver='serial'", f"relay.port='{relay_peer.port}'",
        "relay.timeout=0.5", "workspace.x=[-0.5, 0.5]", "workspace.y=[-0.5, 0.5]",
        "stage.travel_feed=0.5", "control.duration=1.0", "watchdog.move_margin=1.0",
    ], scenario="tunnel")
    setup = set_up(cfg)
    assert not setup.devices.clock.simulated
    with pytest.raises(RigFault) as info:
        session(cfg, nominal, tmp_path, setup=setup)
    fault = info.value
    assert fault.kind == kind, fault
    assert relay_peer.powered is False and fault.safe.motors == "off"
    assert "OFF" == relay_peer.commands[-1]
    if kind != "link-lost":
        assert any(b"!" in chunk for chunk in peer.received)  # the feed hold reached GRBL
    check_log(tmp_path / "log.jsonl", fault.result.iterations)
    assert json.loads((tmp_path / "state.json").read_text())["motors"] == "off"
    check_row(row(label, injection, fault, "test_grbl_and_relay_over_ptys"))


# --- the CLI process: Ctrl-C, and a kill at any instant --------------------------------------


def _cli(out: Path, *extra: str, sigint_ignored: bool = False,
         real_time: bool = True) -> subprocess.Popen:
    """``rig run`` in a child process; ``sigint_ignored`` starts it as a shell's ``&`` job."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-c", "import sys; from electrolocation.cli import main; "
         "sys.exit(main())", "rig", "run", "--simulated", "tunnel",
         "--out", str(out), "--trial", "0", *(["--real-time"] if real_time else []), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT,
        preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if sigint_ignored
        else None,
    )


def _wait_for_records(log: Path, kind: str, count: int, process: subprocess.Popen) -> None:
    """Wait until the log holds ``count`` records of ``kind`` (fails if the process ends)."""
    needle = f'"kind":"{kind}"'.encode()
    while process.poll() is None:
        if log.exists() and log.read_bytes().count(needle) >= count:
            return
        time.sleep(0.02)
    raise AssertionError(f"the rig ended (exit {process.returncode}) before {count} {kind} "
                         f"records: {process.stderr.read()}")


def _wait_for_iterations(log: Path, count: int, process: subprocess.Popen) -> None:
    _wait_for_records(log, "iteration", count, process)


def _stop_with(out: Path, signum: int, after: int, *, sigint_ignored: bool = False):
    """Send one ``signum`` after ``after`` iterations (0: during the move to the start pose)."""
    process = _cli(out, "--no-figures", sigint_ignored=sigint_ignored)
    if after:
        _wait_for_iterations(out / "log.jsonl", after, process)
    else:
        _wait_for_records(out / "log.jsonl", "trial", 1, process)
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=120)  # a guard against a hang, not a timing check
    assert "Traceback" not in stderr, stderr
    state = json.loads((out / "state.json").read_text())
    contents = read_log(out / "log.jsonl")
    assert contents.truncated is None
    last = contents.records[-1]
    # a fault (interrupt) record last: feed hold sent, motors off
    assert last["kind"] == "fault" and last["fault"] == "interrupted", last
    assert last["stage"] == "halted" and last["motors"] == "off", last
    assert [r["seq"] for r in contents.records] == list(range(len(contents.records)))
    assert state["status"] == "interrupted" and state["motors"] == "off"
    assert state["stage"] == "halted"
    assert state["iterations"] == len(contents.of_kind("iteration")) >= after
    assert state["log_records"] == len(contents.records)
    return process.returncode, stderr, state


def test_ctrl_c_makes_safe_and_exits_130(tmp_path):
    """One SIGINT, and only one, stops the rig safely (no second Ctrl-C as a crutch)."""
    status, stderr, state = _stop_with(tmp_path, signal.SIGINT, 2)
    assert status == 130, stderr
    assert "INTERRUPTED" in stderr and "motors off" in stderr and "check:" in stderr
    motors = "yes (acknowledged)" if state["motors"] == "off" else "NO"
    hold = "feed hold sent" if state["stage"] == "halted" else "feed hold not delivered"
    check_row(f"| Ctrl-C (SIGINT to the process) | `kill -INT` after 2 iterations | stopped in "
              f"the phase it interrupted; {hold}; motors off; state written; exit "
              f"{status} | {motors} | yes | `test_ctrl_c_makes_safe_and_exits_130` |")


@pytest.mark.parametrize("after", [0, 1, 4])
def test_sigterm_makes_safe_and_exits_143(tmp_path, after):
    """What systemd, docker and CI runners send: the same safe stop as Ctrl-C, exit 143."""
    status, stderr, _ = _stop_with(tmp_path, signal.SIGTERM, after)
    assert status == 143, stderr
    assert "INTERRUPTED" in stderr and "SIGTERM" in stderr and "motors off" in stderr
    if after == 4:
        check_row("| SIGTERM (systemd, docker, CI) | `kill -TERM` after 4 iterations | stopped "
                  "in the phase it interrupted; feed hold sent; motors off; state written; "
                  "exit 143 | yes (acknowledged) | yes | `test_sigterm_makes_safe_and_exits_143` |")


@pytest.mark.parametrize("after", [0, 3])
def test_sigint_stops_a_run_started_with_sigint_ignored(tmp_path, after):
    """A shell's ``&`` job starts with SIGINT ignored; the command installs its handler anyway."""
    status, stderr, _ = _stop_with(tmp_path, signal.SIGINT, after, sigint_ignored=True)
    assert status == 130, stderr
    assert "INTERRUPTED" in stderr and "SIGINT" in stderr


def test_log_is_readable_after_a_kill_at_any_instant(tmp_path, rng, check_complete_files):
    """``kill -9`` at 10 random instants of a whole run (set-up, trials, results, figures):
    every file left is complete, the log parses to its last record."""
    argv = ("--set", "simulation.duration=2")
    whole = _cli(tmp_path / "whole", *argv, real_time=False)
    start = time.monotonic()
    whole.communicate(timeout=300)
    span = time.monotonic() - start  # how long a run lasts here: the kills fall inside it
    assert "manifest.json" in check_complete_files(tmp_path / "whole")
    for attempt, delay in enumerate(rng.uniform(0.0, span, size=10)):
        out = tmp_path / f"kill{attempt}"
        process = _cli(out, *argv, real_time=False)
        time.sleep(delay)
        process.kill()
        process.communicate(timeout=60)
        if not out.exists():
            continue  # killed before it got to --out
        names = check_complete_files(out)
        if "log.jsonl" in names:
            contents = read_log(out / "log.jsonl")
            iterations = contents.of_kind("iteration")
            assert [r["k"] for r in iterations] == list(range(len(iterations)))
            assert [r["seq"] for r in contents.records] == list(range(len(contents.records)))
    check_row("| process killed (SIGKILL) | `kill -9` at 10 random instants | nothing: the "
              "process is gone; every file left is complete (atomic writes), the log parses to "
              "its last record "
              "| not by the rig: the relay's link-loss fail-safe | yes | "
              "`test_log_is_readable_after_a_kill_at_any_instant` |")
