"""The results-folder writer: --out checks, atomic files, the manifest, crashes and kill -9."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from electrolocation.errors import ElectrolocationError, OutputError, ParameterError
from electrolocation.results import (
    MANIFEST,
    ResultsFolder,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    prepare_output,
    read_manifest,
    verify_manifest,
    write_manifest,
)
from electrolocation.results import folder as folder_module

# --- --out checked before any work ------------------------------------------------------------


def test_output_error_is_a_usage_error_naming_out(tmp_path):
    with pytest.raises(OutputError) as info:
        prepare_output("")
    assert isinstance(info.value, ParameterError)
    assert isinstance(info.value, ElectrolocationError)
    assert str(info.value).startswith("--out=''")
    assert "empty" in str(info.value)


def test_existing_file_is_refused(tmp_path):
    target = tmp_path / "results.txt"
    target.write_text("keep me")
    with pytest.raises(OutputError, match=r"--out=.*is an existing file"):
        prepare_output(target)
    assert target.read_text() == "keep me"


def test_path_below_a_file_is_refused(tmp_path):
    blocker = tmp_path / "plain-file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match=r"--out=.*lies below .*plain-file.*which is a file"):
        prepare_output(blocker / "deeper" / "run")


def test_missing_folder_and_parents_are_created(tmp_path):
    target = tmp_path / "a" / "b" / "run"
    assert prepare_output(target) == target
    assert target.is_dir()
    assert list(target.iterdir()) == []  # the write probe is gone


def _messages_as(uid: int | None, targets: list[Path]) -> list[str]:
    """prepare_output's error for each target, checked in a forked child running as ``uid``."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: drop root (permission bits do not bind root), report, exit
        status = 0
        try:
            os.close(read)
            if uid is not None:
                os.setgid(uid)
                os.setuid(uid)
            lines = []
            for target in targets:
                try:
                    prepare_output(target)
                    lines.append(f"accepted {target}")
                except OutputError as error:
                    lines.append(str(error))
            os.write(write, "\n".join(lines).encode())
        except BaseException:  # the child must never return into pytest
            status = 1
        finally:
            os._exit(status)
    os.close(write)
    with os.fdopen(read) as stream:
        text = stream.read()
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    return text.splitlines()


def test_unwritable_folder_is_refused(tmp_path):
    root = os.geteuid() == 0
    # an unprivileged user must reach the folder: pytest's base folder is private to root
    base = Path(tempfile.mkdtemp(prefix="out-check-")) if root else tmp_path
    try:
        os.chmod(base, 0o755)
        locked = base / "locked"
        locked.mkdir()
        os.chmod(locked, 0o555)
        lines = _messages_as(65534 if root else None, [locked, locked / "new"])
    finally:
        os.chmod(base / "locked", 0o755)
        if root:
            shutil.rmtree(base)
    assert len(lines) == 2
    assert all(line.startswith("--out=") and "permission denied" in line for line in lines)


def test_read_only_file_system_is_named(tmp_path, monkeypatch):
    # no read-only mount is available to the tests: the probe reports what the kernel would
    def read_only(folder):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(folder))

    monkeypatch.setattr(folder_module, "_probe_write", read_only)
    with pytest.raises(OutputError, match=r"--out=.*read-only file system"):
        prepare_output(tmp_path)


def test_non_empty_folder_needs_overwrite(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(OutputError, match=r"not empty.*'summary\.json'.*--overwrite"):
        prepare_output(tmp_path, owned=["summary.json"])
    assert (tmp_path / "summary.json").exists()


def test_overwrite_removes_only_what_the_command_owns(tmp_path):
    for name in ("summary.json", "figure-1.png", "figure-2.png", "old-extra.csv", MANIFEST,
                 ".summary.json.tmp-0123456789abcdef.json"):
        (tmp_path / name).write_text(name)
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "a.png").write_text("a")
    # the earlier run listed old-extra.csv in its manifest, so it is the command's too
    (tmp_path / MANIFEST).write_text(json.dumps({"files": [{"name": "old-extra.csv"}]}))
    prepare_output(tmp_path, overwrite=True, owned=["summary.json", "figure-*.png", "figures"])
    assert list(tmp_path.iterdir()) == []


def test_overwrite_refuses_foreign_files_and_removes_nothing(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    (tmp_path / MANIFEST).write_text("{}")
    (tmp_path / "my-notes.txt").write_text("precious")
    with pytest.raises(OutputError, match=r"did not write \('my-notes\.txt'\)"):
        prepare_output(tmp_path, overwrite=True, owned=["summary.json"])
    assert sorted(p.name for p in tmp_path.iterdir()) == [MANIFEST, "my-notes.txt",
                                                           "summary.json"]


# --- atomic writes ----------------------------------------------------------------------------


def test_atomic_writes_replace_the_file(tmp_path):
    target = tmp_path / "a.txt"
    atomic_write_text(target, "first")
    atomic_write_text(target, "second ü")
    assert target.read_text(encoding="utf-8") == "second ü"
    atomic_write_bytes(target, b"\x00\x01")
    assert target.read_bytes() == b"\x00\x01"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_exception_mid_write_leaves_no_partial_file(tmp_path):
    target = tmp_path / "trajectories.nc"
    with pytest.raises(RuntimeError, match="disk on fire"):
        with atomic_path(target) as temporary:
            with open(temporary, "wb") as stream:
                stream.write(b"half a file")
            raise RuntimeError("disk on fire")
    assert list(tmp_path.iterdir()) == []


def test_exception_mid_write_keeps_the_previous_file(tmp_path):
    target = tmp_path / "summary.json"
    atomic_write_text(target, '{"run": 1}')
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(target) as temporary:
            temporary.write_text('{"run": 2, "trunc')
            raise KeyboardInterrupt
    assert json.loads(target.read_text()) == {"run": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_atomic_path_suits_writers_that_take_a_file_name(tmp_path):
    import matplotlib.figure
    import xarray as xr

    figure = matplotlib.figure.Figure()
    figure.add_subplot().plot([0, 1], [1, 0])
    with atomic_path(tmp_path / "figure.png") as temporary:
        assert temporary.suffix == ".png" and not temporary.exists()
        figure.savefig(temporary)
    assert (tmp_path / "figure.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = xr.Dataset({"x": ("time", np.arange(5.0))})
    with atomic_path(tmp_path / "trajectories.nc") as temporary:
        data.to_netcdf(temporary)
    with xr.open_dataset(tmp_path / "trajectories.nc") as back:
        np.testing.assert_array_equal(back["x"].values, np.arange(5.0))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figure.png", "trajectories.nc"]


def test_writer_that_writes_nothing_creates_nothing(tmp_path):
    with pytest.raises(FileNotFoundError):
        with atomic_path(tmp_path / "never.txt"):
            pass
    assert list(tmp_path.iterdir()) == []


# --- the manifest -----------------------------------------------------------------------------


def test_manifest_lists_sizes_and_digests(tmp_path):
    (tmp_path / "sub").mkdir()
    contents = {"a.txt": b"alpha", "sub/b.bin": bytes(range(256)) * 3}
    for name, data in contents.items():
        (tmp_path / name).write_bytes(data)
    write_manifest(tmp_path, list(contents), command="run", seed=7)
    document = json.loads((tmp_path / MANIFEST).read_text())
    assert document["meta"] == {"command": "run", "seed": 7}
    assert {entry["name"]: (entry["size"], entry["sha256"]) for entry in document["files"]} == {
        name: (len(data), hashlib.sha256(data).hexdigest()) for name, data in contents.items()}
    assert verify_manifest(tmp_path) == []
    (tmp_path / "a.txt").write_bytes(b"alphA")
    assert verify_manifest(tmp_path) == ["a.txt: contents differ from the manifest (sha256)"]
    (tmp_path / "sub" / "b.bin").unlink()
    assert "sub/b.bin: missing" in verify_manifest(tmp_path)


@pytest.mark.parametrize("name", ["../outside.txt", "/etc/passwd", "missing.txt"])
def test_manifest_refuses_names_outside_or_missing(tmp_path, name):
    with pytest.raises(ParameterError):
        write_manifest(tmp_path, [name])
    assert not (tmp_path / MANIFEST).exists()


def test_missing_manifest_means_incomplete(tmp_path):
    with pytest.raises(OutputError, match=r"no manifest\.json"):
        read_manifest(tmp_path)


def test_results_folder_ties_it_together(tmp_path):
    out = ResultsFolder(tmp_path / "run", owned=["summary.json", "trajectories.npy", "log"])
    out.write_json("summary.json", {"converged": 4})
    with out.file("trajectories.npy") as temporary:
        np.save(temporary, np.eye(2))
    with pytest.raises(ValueError, match="boom"):
        with out.file("log/broken.txt") as temporary:
            temporary.write_text("partial")
            raise ValueError("boom")
    manifest = out.finish(command="run")
    assert manifest.name == MANIFEST
    assert [entry["name"] for entry in read_manifest(out.path)["files"]] == [
        "summary.json", "trajectories.npy"]
    assert verify_manifest(out.path) == []
    assert not (out.path / "log" / "broken.txt").exists()
    with pytest.raises(OutputError, match="not empty"):
        ResultsFolder(tmp_path / "run")
    again = ResultsFolder(tmp_path / "run", overwrite=True, owned=["log"])
    assert list(again.path.iterdir()) == []


# --- kill -9 ----------------------------------------------------------------------------------

_WRITER = textwrap.dedent("""
    import hashlib, sys
    from electrolocation.results import atomic_write_bytes
    target, size = sys.argv[1], int(sys.argv[2])
    iteration = 0
    while True:
        body = bytes([iteration % 251]) * size
        # a self-checking file: 8-byte length, body, digest of the body
        data = len(body).to_bytes(8, "little") + body + hashlib.sha256(body).digest()
        atomic_write_bytes(target, data)
        if iteration == 0:
            print("written", flush=True)
        iteration += 1
""")


def _complete(data: bytes) -> bool:
    length = int.from_bytes(data[:8], "little")
    body, digest = data[8:8 + length], data[8 + length:]
    return len(body) == length and hashlib.sha256(body).digest() == digest


def test_sigkill_during_repeated_writes_leaves_only_complete_files(tmp_path):
    rng = np.random.default_rng(1613)
    size = 8 << 20  # 8 MiB: each write takes long enough for the kill to land inside one
    for attempt in range(4):
        target = tmp_path / f"big-{attempt}.bin"  # a fresh name each time
        child = subprocess.Popen([sys.executable, "-c", _WRITER, str(target), str(size)],
                                 stdout=subprocess.PIPE, text=True)
        try:
            assert child.stdout.readline().strip() == "written"
            time.sleep(float(rng.uniform(0.0, 0.3)))
        finally:
            os.kill(child.pid, signal.SIGKILL)
            child.wait(timeout=30)
            child.stdout.close()
        assert child.returncode == -signal.SIGKILL
        assert _complete(target.read_bytes())
        # anything else left is a temporary name, never the final one
        for leftover in tmp_path.iterdir():
            assert leftover.name in {f"big-{i}.bin" for i in range(attempt + 1)} or (
                leftover.name.startswith(".big-") and ".bin.tmp-" in leftover.name)
    # such leftovers count as the command's own files
    prepare_output(tmp_path, overwrite=True, owned=["big-*.bin"])
    assert list(tmp_path.iterdir()) == []
