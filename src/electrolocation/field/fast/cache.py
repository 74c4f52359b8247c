"""The on-disk cache of fast scene models.

A table is stored as one ``.npz`` file named by its key, a SHA-256 over everything the table
depends on: the scene (obstacle geometry, outlines, materials, per-obstacle panel sizes and
conductor flags, the water, the frequency), the sensor geometry (receptors, ring radius), the
direct solver's settings, the tabulation settings, the region, this module's format version and
the package version. The file also holds a SHA-256 of its arrays, checked on loading: a file
that is unreadable, of another key or format, or whose arrays do not match their checksum is
ignored (and rebuilt by :func:`~electrolocation.field.fast.scene_model`), never used. Files are
written to a temporary name in the same directory and moved into place with ``os.replace``, so
a reader never sees half a file.

The directory is, in order of precedence: the ``cache_dir`` argument, the environment variable
``ELECTROLOCATION_CACHE``, and the user cache directory of platformdirs
(``…/electrolocation/scene-models``).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np
import shapely

from ... import __version__
from ...scene.scene import Scene
from ...sensor import RingSensor
from .build import FastSettings, Table
from .discs import DiscTable
from .tree import CellTree

__all__ = ["CACHE_ENV", "FORMAT", "array_checksum", "cache_directory", "cache_path",
           "load_arrays", "load_table", "model_key", "save_arrays", "save_table"]

#: Environment variable that overrides the cache directory.
CACHE_ENV = "ELECTROLOCATION_CACHE"
#: Version of the table format (part of the key).
FORMAT = 3

_TREE = ("origin", "root_size", "root_shape", "roots", "axis", "split", "children", "leaf")
_TABLE = ("leaf_lo", "leaf_hi", "leaf_nodes", "leaf_error", "node_values", "node_positions",
          "collar_centre", "collar_inner", "collar_outer")
_DISCS = ("centre", "kind", "inner", "lo", "hi", "offset", "first", "period", "values")


def cache_directory(cache_dir: str | os.PathLike | None = None) -> Path:
    """The directory of cached tables.

    Parameters
    ----------
    cache_dir : path-like, optional
        Explicit directory (wins over the environment variable and the default).

    Returns
    -------
    pathlib.Path
        Not created here.
    """
    if cache_dir is not None:
        return Path(cache_dir)
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    import platformdirs

    return Path(platformdirs.user_cache_dir("electrolocation")) / "scene-models"


def _scene_fingerprint(scene: Scene) -> dict:
    def material(m):
        return [float(m.conductivity), float(m.relative_permittivity)]

    obstacles = []
    for obstacle in scene.obstacles:
        outline = obstacle.outline
        obstacles.append({
            "geometry": shapely.to_wkb(obstacle.geometry, hex=True),
            "outline": None if outline is None else [type(outline).__name__, repr(outline)],
            "material": material(obstacle.material),
            "perfect_conductor": obstacle.perfect_conductor,
            "panel_size": obstacle.panel_size,
        })
    return {"obstacles": obstacles, "water": material(scene.water),
            "frequency": float(scene.frequency)}


def model_key(scene: Scene, sensor: RingSensor, bem_settings: dict, settings: FastSettings,
              bounds: tuple[float, float, float, float] | None = None) -> str:
    """The cache key of a table.

    Parameters
    ----------
    scene : Scene
    sensor : RingSensor
        Only the receptor count and ring radius enter (images scale with the current).
    bem_settings : dict
        Keyword arguments of the direct :class:`~electrolocation.field.bem.BemModel`.
    settings : FastSettings
        The tabulation settings.
    bounds : tuple of float, optional
        An explicit region, m.

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    document = {
        "format": FORMAT, "version": __version__, "scene": _scene_fingerprint(scene),
        "sensor": [int(sensor.receptors), float(sensor.radius)],
        "bem": {k: bem_settings[k] for k in sorted(bem_settings)},
        "settings": asdict(settings),
        "bounds": None if bounds is None else [float(v) for v in bounds],
    }
    text = json.dumps(document, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()


def cache_path(key: str, cache_dir: str | os.PathLike | None = None) -> Path:
    """Where the table of ``key`` is stored.

    Parameters
    ----------
    key : str
        From :func:`model_key`.
    cache_dir : path-like, optional
        See :func:`cache_directory`.

    Returns
    -------
    pathlib.Path
    """
    return cache_directory(cache_dir) / f"scene-model-{key[:32]}.npz"


def _arrays(table: Table) -> dict[str, np.ndarray]:
    arrays = {f"tree_{name}": np.asarray(getattr(table.tree, name)) for name in _TREE}
    arrays.update({name: np.asarray(getattr(table, name)) for name in _TABLE})
    arrays["solves"] = np.array(table.solves)
    for number, tree in enumerate(table.collars):
        arrays.update({f"collar{number}_{name}": np.asarray(getattr(tree, name))
                       for name in _TREE})
    if table.discs is not None:
        arrays.update({f"discs_{name}": np.asarray(getattr(table.discs, name))
                       for name in _DISCS})
        arrays["discs_solves"] = np.array(table.discs.solves)
    return arrays


def array_checksum(arrays: dict[str, np.ndarray]) -> str:
    """A SHA-256 over named arrays: their names, dtypes, shapes and bytes.

    Parameters
    ----------
    arrays : dict of str to ndarray

    Returns
    -------
    str
        64 hexadecimal digits.
    """
    digest = hashlib.sha256()
    for name in sorted(arrays):
        value = np.ascontiguousarray(arrays[name])
        digest.update(name.encode())
        digest.update(str((value.dtype.str, value.shape)).encode())
        digest.update(value.tobytes())
    return digest.hexdigest()


def save_arrays(path: str | os.PathLike, header: dict, arrays: dict[str, np.ndarray], *,
                compressed: bool = False) -> Path:
    """Write ``header`` (JSON, with the arrays' checksum added) and ``arrays`` to an ``.npz``.

    The file is written to a temporary name in the same directory and moved into place with
    ``os.replace``, so a reader never sees half a file; the directory is created.

    Parameters
    ----------
    path : path-like
        Destination file.
    header : dict
        JSON-serialisable facts (the key, the format …); ``checksum`` is added.
    arrays : dict of str to ndarray
    compressed : bool, default False
        ``np.savez_compressed`` instead of ``np.savez``.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header = {**header, "checksum": array_checksum(arrays)}
    handle, temporary = tempfile.mkstemp(prefix=path.stem, suffix=".tmp", dir=path.parent)
    write = np.savez_compressed if compressed else np.savez
    try:
        with os.fdopen(handle, "wb") as stream:
            write(stream, header=np.array(json.dumps(header, default=repr)), **arrays)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def load_arrays(path: str | os.PathLike, key: str, format: int
                ) -> tuple[dict, dict[str, np.ndarray]] | None:
    """Read what :func:`save_arrays` wrote, or ``None`` unless it is whole and of ``key``.

    Parameters
    ----------
    path : path-like
    key : str
        The header's ``key`` must be this.
    format : int
        The header's ``format`` must be this.

    Returns
    -------
    tuple of (dict, dict of str to ndarray) or None
        The header and the arrays; None for a missing, unreadable, foreign or stale file, or
        one whose arrays do not match their checksum.
    """
    path = Path(path)
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(str(data["header"]))
            arrays = {name: data[name] for name in data.files if name != "header"}
    except Exception:  # any unreadable file is a miss
        return None
    if header.get("key") != key or header.get("format") != format:
        return None
    if header.get("checksum") != array_checksum(arrays):
        return None
    return header, arrays


def save_table(path: str | os.PathLike, key: str, table: Table, metadata: dict) -> Path:
    """Write a table atomically (temporary file, then ``os.replace``).

    Parameters
    ----------
    path : path-like
        Destination file; its directory is created.
    key : str
        The table's key (stored and checked on loading).
    table : Table
    metadata : dict
        JSON-serialisable facts to keep with it (build time, settings …).

    Returns
    -------
    pathlib.Path
        The file written.
    """
    return save_arrays(path, {"key": key, "format": FORMAT, **metadata}, _arrays(table))


def load_table(path: str | os.PathLike, key: str) -> tuple[Table, dict] | None:
    """Read a table, or ``None`` when the file is missing, unreadable, stale or corrupt.

    Parameters
    ----------
    path : path-like
        The file.
    key : str
        The key the table must have.

    Returns
    -------
    tuple of (Table, dict) or None
        The table and the stored metadata.
    """
    found = load_arrays(path, key, FORMAT)
    if found is None:
        return None
    header, arrays = found
    try:
        tree = CellTree(**{name: arrays[f"tree_{name}"] for name in _TREE})
        collars = tuple(
            CellTree(**{name: arrays[f"collar{number}_{name}"] for name in _TREE})
            for number in range(len(arrays["collar_inner"])))
        discs = None
        if "discs_centre" in arrays:
            discs = DiscTable(**{name: arrays[f"discs_{name}"] for name in _DISCS},
                              solves=int(arrays["discs_solves"]))
        table = Table(tree=tree, **{name: arrays[name] for name in _TABLE},
                      solves=int(arrays["solves"]), discs=discs, collars=collars)
        p = table.leaf_nodes.shape[1:]
        if (len(p) != 2 or (table.leaf_nodes.size and (
                table.leaf_nodes.max() >= len(table.node_values) or table.leaf_nodes.min() < 0))):
            return None
    except Exception:  # any unreadable file is a cache miss, rebuilt
        return None
    return table, header
