"""Shared fixtures and options.

Matplotlib is forced onto the Agg backend for every test. ``--hardware`` opts in to the tests
marked ``hardware``, which need the real rig devices (see ``tests/hardware/conftest.py``).
"""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests never draw from global random state."""
    return np.random.default_rng(20131213)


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
