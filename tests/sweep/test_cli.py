"""``electrolocation sweep``: exit statuses, refusals, figures — and ``kill -9`` then resume."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("zarr", reason="the sweep store needs the 'sweep' extra (zarr 3)")
import xarray as xr

from electrolocation.cli import main
from electrolocation.sweep import open_sweep

from .conftest import SMALL_GRID, write_spec


def test_list_and_dry_run(tmp_path, capsys, small_spec):
    assert main(["sweep", "--list"]) == 0
    listing = capsys.readouterr().out
    assert "tunnel-width" in listing and "cells" in listing
    assert main(["sweep", str(small_spec), "--dry-run", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["cells"] == 8
    assert payload["dims"] == {"controller.double_pole": 2, "vehicle.speed": 2, "seed": 2}


@pytest.mark.parametrize(("argv", "words"), [
    (["sweep"], "give a sweep spec"),
    (["sweep", "tunnel-widht"], "did you mean 'tunnel-width'"),
    (["sweep", "tunnel-width", "--dask", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
    (["sweep", "tunnel-width", "--workers", "-2"], "--workers"),
])
def test_usage_errors_exit_2(argv, words, capsys):
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert error.startswith("electrolocation sweep: error: ")
    assert words in error


def test_out_holding_something_else_is_refused(tmp_path, capsys, small_spec):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "data.csv").write_text("1,2\n")
    assert main(["sweep", str(small_spec), "--out", str(foreign), "--workers", "0"]) == 2
    assert "--out" in capsys.readouterr().err
    assert sorted(p.name for p in foreign.iterdir()) == ["data.csv"]  # untouched
    out = tmp_path / "out"
    assert main(["sweep", str(small_spec), "--out", str(out), "--workers", "0",
                 "--quiet"]) == 0
    other = tmp_path / "b"
    other.mkdir()
    spec_b = write_spec(other, SMALL_GRID.replace("[-1.0, -2.0]", "[-1.0, -2.5]"))
    assert main(["sweep", str(spec_b), "--out", str(out), "--workers", "0"]) == 2
    assert "holds another sweep" in capsys.readouterr().err


def test_failed_cells_exit_1_and_figures(tmp_path, capsys):
    spec = write_spec(tmp_path, """
seeds = 2
plot = ["converged_fraction", "settling_time_max"]
[axes]
"controller.double_pole" = [-1.0, -2.0]
"estimator.harmonics" = [3, 6]
""")
    out = tmp_path / "out"
    status = main(["sweep", str(spec), "--out", str(out), "--workers", "0", "--json",
                   "--figures"])
    assert status == 1
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert (summary["cells"], summary["done"], summary["failed"]) == (8, 4, 4)
    assert "harmonics=6" in captured.err  # each failure is shown as it happens
    for name in ("converged_fraction.png", "settling_time_max.png"):
        assert (out / "figures" / name).stat().st_size > 0
    # a rerun runs nothing and still reports the recorded failures
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "0", "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["ran"] == 0


KILLABLE = """
seeds = 2
[axes]
"controller.double_pole" = [-1.0, -1.5, -2.0, -2.5]
[set]
"simulation.duration" = 30.0
"simulation.control_period" = 0.05
[jitter]
initial_poses = [0.0, 0.01, 0.05]
"""


def _alive(group: int) -> bool:
    try:
        os.killpg(group, 0)
    except ProcessLookupError:
        return False
    return True


def test_kill_9_then_rerun_finishes_only_the_missing_cells(tmp_path):
    spec = write_spec(tmp_path, KILLABLE)
    out = tmp_path / "killed"
    command = [sys.executable, "-c", "import sys; from electrolocation.cli import main; "
               "sys.exit(main())", "sweep", str(spec), "--out", str(out), "--workers", "1",
               "--json"]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    process = subprocess.Popen(command, start_new_session=True, env=env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cells = out / "cells"
    try:
        deadline = time.monotonic() + 120
        while len(list(cells.glob("*.json"))) < 2 if cells.is_dir() else True:
            assert process.poll() is None, "the sweep ended before it could be killed"
            assert time.monotonic() < deadline, "no cell finished in time"
            time.sleep(0.02)
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=30)
        deadline = time.monotonic() + 20
        while _alive(process.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _alive(process.pid), "a worker outlived the killed sweep"
    finally:
        if _alive(process.pid):
            os.killpg(process.pid, signal.SIGKILL)
    before = {path.name: path.read_bytes() for path in cells.glob("*.json")}
    assert 2 <= len(before) < 8
    rerun = subprocess.run(command, env=env, capture_output=True, text=True, timeout=240)
    assert rerun.returncode == 0, rerun.stderr
    summary = json.loads(rerun.stdout)
    assert summary["skipped"] == len(before)
    assert summary["ran"] == 8 - len(before)
    for name, content in before.items():  # finished cells were neither run nor rewritten
        assert (cells / name).read_bytes() == content
    reference = tmp_path / "uninterrupted"
    assert main(["sweep", str(spec), "--out", str(reference), "--workers", "0",
                 "--quiet"]) == 0
    xr.testing.assert_identical(open_sweep(out), open_sweep(reference))
    assert int((open_sweep(out).status == 1).sum()) == 8


def test_interrupt_exits_130(tmp_path, small_spec, monkeypatch, capsys):
    from electrolocation.sweep import engine

    def interrupted(self, tasks):
        raise KeyboardInterrupt
        yield  # pragma: no cover

    monkeypatch.setattr(engine.SerialBackend, "map", interrupted)
    assert main(["sweep", str(small_spec), "--out", str(tmp_path / "o"), "--workers",
                 "0"]) == 130
    assert "interrupted" in capsys.readouterr().err
    assert Path(tmp_path / "o" / "sweep.json").is_file()
