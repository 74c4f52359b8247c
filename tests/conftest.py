"""Shared fixtures and options.

Matplotlib is forced onto the Agg backend for every test. ``--hardware`` opts in to the tests
marked ``hardware``, which need the real rig devices (see ``tests/hardware/conftest.py``).
"""

import matplotlib
import numpy as np
import pytest
from PIL import Image

matplotlib.use("Agg")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests never draw from global random state."""
    return np.random.default_rng(20131213)


@pytest.fixture
def check_png():
    """A light check of a written figure: a valid PNG of a sensible size with something drawn.

    What a figure shows is tested on the figure itself (the ``plots`` functions return it);
    this only confirms that a command wrote it out.
    """

    def check(path, min_side: int = 300, max_side: int = 6000) -> tuple[int, int]:
        with Image.open(path) as image:
            assert image.format == "PNG", path
            image.load()  # decodes every row: a truncated file fails here
            size = image.size
            grey = np.asarray(image.convert("L"), dtype=float)
        assert min_side <= min(size) and max(size) <= max_side, (path, size)
        # not a blank canvas: dark ink (text, axes) on a light background
        assert grey.max() > 200 and grey.min() < 80 and grey.std() > 5, path
        return size

    return check


def pytest_addoption(parser):
    parser.addoption("--hardware", action="store_true", default=False,
                     help="run tests that need the real rig hardware")


def pytest_configure(config):
    config.addinivalue_line("markers", "hardware: needs real devices (opt in with --hardware)")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--hardware", default=False):
        return
    skip = pytest.mark.skip(reason="needs real hardware: run with --hardware")
    for item in items:
        if item.get_closest_marker("hardware") is not None:
            item.add_marker(skip)


@pytest.fixture
def check_complete_files():
    """Parse every file a killed or interrupted command left in a results folder.

    Each file under its final name must be complete: JSON and TOML parse, NetCDF opens and
    loads with xarray, PNG decodes with PIL, a JSON-lines log parses to its last record with
    no cut-short line, and a manifest, when there is one, matches the files. Temporary files
    of atomic writes (``.NAME.tmp-…``) are the only thing allowed to be partial. Returns the
    names checked.
    """
    import json
    import re

    import xarray as xr

    from electrolocation.hardware.runlog import read_log
    from electrolocation.results.folder import verify_manifest

    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib

    temporary = re.compile(r"^\..+\.tmp-[0-9a-f]{16}(\.[^.]*)?$")

    def check(folder) -> list[str]:
        names = []
        for path in sorted(p for p in folder.rglob("*") if p.is_file()):
            if temporary.match(path.name):
                continue
            names.append(path.relative_to(folder).as_posix())
            suffix = path.suffix
            if suffix == ".json":
                json.loads(path.read_text(encoding="utf-8"))
            elif suffix == ".toml":
                tomllib.loads(path.read_text(encoding="utf-8"))
            elif suffix == ".nc":
                with xr.open_dataset(path) as data:
                    data.load()
            elif suffix == ".png":
                with Image.open(path) as image:
                    image.load()
            elif suffix == ".jsonl":
                contents = read_log(path)
                assert contents.truncated is None, f"{path}: cut-short last line"
            else:
                raise AssertionError(f"unexpected file {path}")
        if (folder / "manifest.json").exists():
            assert verify_manifest(folder) == []
        return names

    return check
