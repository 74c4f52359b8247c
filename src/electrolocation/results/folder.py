"""Results folders written so that a crash leaves complete files or none.

Every command that writes a results folder (``run``, ``figures``, ``rig run``,
``rig calibrate``, ``scene show`` …) goes through this module:

1. :func:`prepare_output` checks the ``--out`` path **before any work**: an empty string, an
   existing file, a path below a file, a folder that cannot be created or written and a
   read-only file system raise :class:`~electrolocation.errors.OutputError` (a usage error
   naming ``--out``). A folder that already holds files is refused unless ``overwrite`` is
   given; then only what the command owns is removed (see *Overwriting* below).
2. Each file is written under a temporary name beside its final one (a dot file
   ``.NAME.tmp-XXXXXXXX.SUFFIX``), flushed to disk (``fsync``) and renamed over the final name
   with :func:`os.replace`, which is atomic on POSIX and Windows file systems. A crash,
   an exception or ``kill -9`` therefore leaves either the complete new file, the complete
   previous file, or no file under the final name, never a partial one.
   :func:`atomic_write_text` and :func:`atomic_write_bytes` do this for data in memory;
   :func:`atomic_path` yields the temporary path for writers that take a file name
   (``xarray.Dataset.to_netcdf``, ``matplotlib.figure.Figure.savefig``).
3. :func:`write_manifest` writes ``manifest.json`` **last**: the names, sizes and SHA-256
   digests of the files. A folder with a manifest whose files match it is complete
   (:func:`verify_manifest`); a folder without one is the remains of an interrupted run.

:class:`ResultsFolder` ties the three together.

Overwriting
-----------
With ``overwrite=True`` the folder may hold only what the command itself writes: the names
(or :mod:`fnmatch` patterns) in ``owned``, ``manifest.json``, the files listed in an earlier
``manifest.json`` and temporary files left by an interrupted atomic write. Anything else
(a user's notes, another tool's output, a mistyped ``--out ~``) makes :func:`prepare_output`
refuse and name it, so ``--overwrite`` never deletes what the command did not write. The
manifest is removed first, so an overwrite interrupted half way leaves a folder without a
manifest (incomplete), not an old manifest describing a mixture of files.

Files appended while a job runs (a rig's ``log.jsonl``) cannot be written atomically; they
belong in a folder prepared by :func:`prepare_output` (so they never continue another run's
file) and are listed in the manifest once complete.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import hashlib
import json
import os
import re
import secrets
import shutil
from collections.abc import Iterable, Iterator, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from ..errors import OutputError, ParameterError

__all__ = [
    "MANIFEST",
    "ResultsFolder",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "prepare_output",
    "prepare_output_file",
    "read_manifest",
    "verify_manifest",
    "write_manifest",
]

#: Name of the manifest written last into every results folder.
MANIFEST = "manifest.json"

#: Temporary files of :func:`atomic_path` (``.NAME.tmp-<16 hex digits>[.SUFFIX]``).
_TEMPORARY = re.compile(r"^\..+\.tmp-[0-9a-f]{16}(\.[^.]*)?$")

_CHUNK = 1 << 20


# --- checking --out ---------------------------------------------------------------------------


def _reason(error: OSError, doing: str) -> str:
    if error.errno == errno.EROFS:
        return f"is on a read-only file system ({doing} failed)"
    if error.errno in (errno.EACCES, errno.EPERM):
        return f"is not writable: permission denied ({doing} failed)"
    if error.errno == errno.ENOSPC:
        return f"has no space left on its device ({doing} failed)"
    return f"cannot be used: {error.strerror or error} ({doing} failed)"


def _probe_write(folder: Path) -> None:
    """Create and remove a temporary file in ``folder``; raises OSError if that fails."""
    probe = folder / f".write-test.tmp-{secrets.token_hex(8)}"
    fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    os.close(fd)
    os.unlink(probe)


def _first_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path(".")  # pragma: no cover - the root always exists


def _is_owned(name: str, patterns: Iterable[str]) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in patterns)


def _manifest_names(folder: Path) -> list[str]:
    """Top-level names listed by an earlier manifest (none if it is missing or unreadable)."""
    try:
        data = json.loads((folder / MANIFEST).read_text(encoding="utf-8"))
        names = [str(entry["name"]) for entry in data["files"]]
    except (OSError, ValueError, KeyError, TypeError):
        return []
    return [Path(name).parts[0] for name in names if name and Path(name).parts]


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()


def prepare_output(path: str | os.PathLike[str], *, overwrite: bool = False,
                   owned: Iterable[str] = ()) -> Path:
    """Check an output folder before any work and make it ready to receive results.

    The folder (and its missing parents) is created if it does not exist, and a file is
    created and removed in it to prove that it can be written.

    Parameters
    ----------
    path : str or path-like
        The ``--out`` folder.
    overwrite : bool, default False
        Allow a folder that already holds files; the files the command owns are removed.
    owned : iterable of str
        Top-level names (or :mod:`fnmatch` patterns such as ``"figure-*.png"``) of the files
        and folders the command writes. ``manifest.json``, the files listed in an existing
        manifest and leftover temporary files of interrupted atomic writes are always owned.

    Returns
    -------
    Path
        The folder, existing, writable and empty of the command's earlier files.

    Raises
    ------
    OutputError
        ``path`` is empty, is an existing file (or another non-folder), lies below a file,
        cannot be created or written (permission denied, read-only file system), or holds
        files while ``overwrite`` is false, or (with ``overwrite``) holds files the command
        does not own. The message names ``--out``.

    Notes
    -----
    The refusal to delete foreign files with ``overwrite`` is deliberate: ``--overwrite``
    replaces the results of an earlier run of the same command, it does not empty arbitrary
    folders.
    """
    text = os.fspath(path)
    if not isinstance(text, str):
        text = os.fsdecode(text)
    if not text.strip():
        raise OutputError(text, "is empty; name a folder for the results, e.g. --out results")
    folder = Path(text)
    if os.path.lexists(folder) and not folder.is_dir():
        kind = "an existing file" if folder.is_file() else "not a folder"
        raise OutputError(text, f"is {kind}; name a folder (new or one holding results)")
    if not folder.exists():
        anchor = _first_existing(folder.parent)
        if not anchor.is_dir():
            raise OutputError(text, f"lies below {str(anchor)!r}, which is a file, not a folder")
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise OutputError(text, _reason(error, "creating the folder")) from None
    try:
        _probe_write(folder)
    except OSError as error:
        raise OutputError(text, _reason(error, "writing a file")) from None
    try:
        entries = sorted(entry.name for entry in folder.iterdir())
    except OSError as error:
        raise OutputError(text, _reason(error, "listing the folder")) from None
    if not entries:
        return folder
    if not overwrite:
        shown = ", ".join(map(repr, entries[:3])) + (", …" if len(entries) > 3 else "")
        raise OutputError(
            text, f"is not empty ({len(entries)} "
            f"{'entry' if len(entries) == 1 else 'entries'}: {shown}); pass --overwrite to "
            "replace the results of an earlier run, or name a new folder")
    patterns = [*owned, MANIFEST, *_manifest_names(folder)]
    foreign = [name for name in entries
               if not _is_owned(name, patterns) and not _TEMPORARY.match(name)]
    if foreign:
        shown = ", ".join(map(repr, foreign[:5])) + (", …" if len(foreign) > 5 else "")
        raise OutputError(
            text, f"holds files this command did not write ({shown}); --overwrite removes only "
            "the command's own results: move those away or name a new folder")
    # the manifest first: an interrupted clean-up leaves a folder marked incomplete
    ordered = sorted(entries, key=lambda name: name != MANIFEST)
    for name in ordered:
        try:
            _remove(folder / name)
        except OSError as error:
            raise OutputError(text, _reason(error, f"removing {name!r}")) from None
    return folder


def prepare_output_file(path: str | os.PathLike[str], *, overwrite: bool = False,
                        parameter: str = "--out") -> Path:
    """Check an output **file** (``rig calibrate --out``, ``scene show --out``) before any work.

    The file's folder is created if missing and proven writable, as :func:`prepare_output`
    does for a folder. Write the file itself with :func:`atomic_path` or
    :func:`atomic_write_text`.

    Parameters
    ----------
    path : str or path-like
        The file to write.
    overwrite : bool, default False
        Allow replacing an existing file.
    parameter : str, default "--out"
        The option that named the path, for messages.

    Returns
    -------
    Path
        The file's path (its folder exists and is writable).

    Raises
    ------
    OutputError
        ``path`` is empty, is a folder (or another non-file), lies below a file, its folder
        cannot be created or written, or it exists while ``overwrite`` is false.
    """
    text = os.fspath(path)
    if not isinstance(text, str):
        text = os.fsdecode(text)
    if not text.strip():
        raise OutputError(text, "is empty; name the file to write", parameter=parameter)
    target = Path(text)
    if os.path.lexists(target):
        if target.is_dir():
            raise OutputError(text, "is a folder; name a file to write", parameter=parameter)
        if not target.is_file():
            raise OutputError(text, "is not a regular file", parameter=parameter)
        if not overwrite:
            raise OutputError(text, "exists; pass --overwrite to replace it, or name a new "
                              "file", parameter=parameter)
    parent = target.parent
    if not parent.exists():
        anchor = _first_existing(parent)
        if not anchor.is_dir():
            raise OutputError(text, f"lies below {str(anchor)!r}, which is a file, not a "
                              "folder", parameter=parameter)
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise OutputError(text, _reason(error, "creating its folder"),
                              parameter=parameter) from None
    elif not parent.is_dir():
        raise OutputError(text, f"lies below {str(parent)!r}, which is a file, not a folder",
                          parameter=parameter)
    try:
        _probe_write(parent)
    except OSError as error:
        raise OutputError(text, _reason(error, "writing a file"), parameter=parameter) from None
    return target


# --- atomic writes ----------------------------------------------------------------------------


def _temporary_name(final: Path) -> Path:
    return final.with_name(f".{final.name}.tmp-{secrets.token_hex(8)}{final.suffix}")


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(folder: Path) -> None:
    """Make a rename durable (POSIX); silently skipped where folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - Windows
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - file systems without directory fsync
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary sibling of ``path`` to write; on success it replaces ``path``.

    The temporary name keeps the final suffix (``.trajectories.nc.tmp-….nc``), so writers that
    pick a format from the suffix (``savefig``) write the right one. The path does not exist
    when yielded: the writer creates it (with the usual permissions). When the block ends
    without an exception the file is flushed to disk and renamed over ``path`` with
    :func:`os.replace`; when it raises (or is interrupted) the temporary file is removed and
    ``path`` is left as it was.

    Parameters
    ----------
    path : str or path-like
        The final file name; its folder must exist.

    Yields
    ------
    Path
        The temporary path to write to.

    Raises
    ------
    FileNotFoundError
        The block ended without creating the temporary file.
    """
    final = Path(path)
    temporary = _temporary_name(final)
    try:
        yield temporary
        _fsync_file(temporary)
        os.replace(temporary, final)
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise
    _fsync_folder(final.parent)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, rename).

    Parameters
    ----------
    path : str or path-like
        The final file name; its folder must exist.
    data : bytes
        The complete contents.

    Returns
    -------
    Path
        ``path``.
    """
    final = Path(path)
    with atomic_path(final) as temporary:
        fd = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        with os.fdopen(fd, "wb") as stream:
            stream.write(data)
            stream.flush()
            os.fsync(stream.fileno())
    return final


def atomic_write_text(path: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (temporary file, fsync, rename).

    Parameters
    ----------
    path : str or path-like
        The final file name; its folder must exist.
    text : str
        The complete contents.
    encoding : str, default "utf-8"
        Text encoding.

    Returns
    -------
    Path
        ``path``.
    """
    return atomic_write_bytes(path, text.encode(encoding))


# --- the manifest -----------------------------------------------------------------------------


def _relative_name(folder: Path, name: str | os.PathLike[str]) -> str:
    candidate = Path(name)
    if candidate.is_absolute():
        try:
            candidate = candidate.relative_to(folder)
        except ValueError:
            raise ParameterError("files", os.fspath(name),
                                 f"is not inside the results folder {str(folder)!r}") from None
    parts = candidate.parts
    if not parts or ".." in parts or candidate.is_absolute():
        raise ParameterError("files", os.fspath(name),
                             "must be a path inside the results folder")
    return candidate.as_posix()


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for chunk in iter(lambda: stream.read(_CHUNK), b""):
            digest.update(chunk)
    return digest.hexdigest()


def write_manifest(folder: str | os.PathLike[str], files: Iterable[str | os.PathLike[str]],
                   **meta: Any) -> Path:
    """Write ``manifest.json`` (atomically) listing ``files`` with sizes and SHA-256 digests.

    Call it last, once every file is complete: its presence marks the folder complete.

    Parameters
    ----------
    folder : str or path-like
        The results folder.
    files : iterable of str or path-like
        The files written, relative to ``folder`` (or absolute paths inside it); the manifest
        itself is never listed.
    **meta
        JSON-serialisable facts about the run (command, package version, seed …), stored
        under the manifest's ``"meta"`` key.

    Returns
    -------
    Path
        The manifest's path.

    Raises
    ------
    ParameterError
        A name lies outside the folder, is listed twice, or is not an existing file, or
        ``meta`` is not JSON-serialisable.
    """
    root = Path(folder)
    entries = []
    seen: set[str] = set()
    for name in files:
        relative = _relative_name(root, name)
        if relative == MANIFEST:
            continue
        if relative in seen:
            raise ParameterError("files", relative, "is listed twice")
        seen.add(relative)
        target = root / relative
        if not target.is_file():
            raise ParameterError("files", relative, "is not a file in the results folder")
        entries.append({"name": relative, "size": target.stat().st_size,
                        "sha256": _sha256(target)})
    document = {
        "format": "electrolocation-results",
        "version": 1,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "files": entries,
        "meta": meta,
    }
    try:
        text = json.dumps(document, indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as error:
        raise ParameterError("meta", meta, f"must be JSON-serialisable ({error})") from None
    return atomic_write_text(root / MANIFEST, text)


def read_manifest(folder: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a folder's ``manifest.json``.

    Parameters
    ----------
    folder : str or path-like
        The results folder.

    Returns
    -------
    dict
        The manifest (``files``: list of ``{name, size, sha256}``; ``meta``; ``created``).

    Raises
    ------
    OutputError
        The manifest is missing (the run did not finish) or does not parse.
    """
    path = Path(folder) / MANIFEST
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise OutputError(os.fspath(folder), "has no manifest.json (the run did not finish)",
                          parameter="folder") from None
    except (OSError, ValueError) as error:
        raise OutputError(os.fspath(folder), f"has an unreadable manifest.json ({error})",
                          parameter="folder") from None
    if not isinstance(document, dict) or not isinstance(document.get("files"), list):
        raise OutputError(os.fspath(folder), "has a manifest.json without a file list",
                          parameter="folder")
    return document


def verify_manifest(folder: str | os.PathLike[str]) -> list[str]:
    """Compare a folder with its manifest.

    Parameters
    ----------
    folder : str or path-like
        The results folder.

    Returns
    -------
    list of str
        One line per problem (a listed file missing, of another size or digest); empty when
        every listed file is present and intact.

    Raises
    ------
    OutputError
        The manifest is missing or unreadable.
    """
    root = Path(folder)
    problems = []
    for entry in read_manifest(root)["files"]:
        if not isinstance(entry, Mapping) or not {"name", "size", "sha256"} <= set(entry):
            problems.append(f"malformed entry {entry!r}")
            continue
        target = root / str(entry["name"])
        if not target.is_file():
            problems.append(f"{entry['name']}: missing")
        elif target.stat().st_size != entry["size"]:
            problems.append(f"{entry['name']}: {target.stat().st_size} bytes, manifest says "
                            f"{entry['size']}")
        elif _sha256(target) != entry["sha256"]:
            problems.append(f"{entry['name']}: contents differ from the manifest (sha256)")
    return problems


# --- the folder -------------------------------------------------------------------------------


class ResultsFolder:
    """A results folder: checked up front, files written atomically, manifest last.

    Parameters
    ----------
    path : str or path-like
        The ``--out`` folder (see :func:`prepare_output`).
    overwrite : bool, default False
        Replace the command's earlier results in a non-empty folder.
    owned : iterable of str
        Names or patterns of what the command writes (see :func:`prepare_output`).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = ResultsFolder(pathlib.Path(tempfile.mkdtemp()) / "run", owned=["summary.json"])
    >>> _ = out.write_text("summary.json", "{}")
    >>> manifest = out.finish(command="run")
    >>> [entry["name"] for entry in read_manifest(out.path)["files"]]
    ['summary.json']
    """

    def __init__(self, path: str | os.PathLike[str], *, overwrite: bool = False,
                 owned: Iterable[str] = ()) -> None:
        self.path = prepare_output(path, overwrite=overwrite, owned=owned)
        self.written: list[str] = []

    def _target(self, name: str | os.PathLike[str]) -> Path:
        relative = _relative_name(self.path, name)
        if relative == MANIFEST:
            raise ParameterError("name", relative, "is reserved for the manifest (see finish)")
        return self.path / relative

    def _record(self, target: Path) -> None:
        name = target.relative_to(self.path).as_posix()
        if name not in self.written:
            self.written.append(name)

    @contextlib.contextmanager
    def file(self, name: str | os.PathLike[str]) -> Iterator[Path]:
        """Yield a temporary path for ``name`` (see :func:`atomic_path`) and record the file.

        Parameters
        ----------
        name : str or path-like
            File name relative to the folder (sub-folders are created).

        Yields
        ------
        Path
            The temporary path to write to.
        """
        target = self._target(name)
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(target) as temporary:
            yield temporary
        self._record(target)

    def write_bytes(self, name: str | os.PathLike[str], data: bytes) -> Path:
        """Write a file atomically and record it.

        Parameters
        ----------
        name : str or path-like
            File name relative to the folder.
        data : bytes
            Its contents.

        Returns
        -------
        Path
            The file's final path.
        """
        target = self._target(name)
        target.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(target, data)
        self._record(target)
        return target

    def write_text(self, name: str | os.PathLike[str], text: str) -> Path:
        """Write a UTF-8 text file atomically and record it.

        Parameters
        ----------
        name : str or path-like
            File name relative to the folder.
        text : str
            Its contents.

        Returns
        -------
        Path
            The file's final path.
        """
        return self.write_bytes(name, text.encode("utf-8"))

    def write_json(self, name: str | os.PathLike[str], data: Any) -> Path:
        """Write ``data`` as indented JSON (no NaN) atomically and record it.

        Parameters
        ----------
        name : str or path-like
            File name relative to the folder.
        data : object
            JSON-serialisable data.

        Returns
        -------
        Path
            The file's final path.
        """
        return self.write_text(name, json.dumps(data, indent=2, allow_nan=False) + "\n")

    def add(self, name: str | os.PathLike[str]) -> Path:
        """Record a file written by other means (e.g. a log appended during the run).

        Parameters
        ----------
        name : str or path-like
            File name relative to the folder; it must exist when :meth:`finish` is called.

        Returns
        -------
        Path
            The file's path.
        """
        target = self._target(name)
        self._record(target)
        return target

    def finish(self, **meta: Any) -> Path:
        """Write the manifest of every recorded file (last).

        Parameters
        ----------
        **meta
            JSON-serialisable facts stored under the manifest's ``"meta"`` key.

        Returns
        -------
        Path
            The manifest's path.
        """
        return write_manifest(self.path, self.written, **meta)
