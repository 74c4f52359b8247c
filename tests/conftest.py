"""Shared fixtures. Matplotlib is forced onto the Agg backend for every test."""

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator; tests never draw from global random state."""
    return np.random.default_rng(20131213)
