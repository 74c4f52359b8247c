"""Shared, module-built objects of the estimator tests: the tunnel and its image map."""

from __future__ import annotations

import pytest

from electrolocation.assembly import assemble
from electrolocation.estimation import ImageMap
from electrolocation.scenario import load_scenario


@pytest.fixture(scope="session")
def tunnel():
    """The built-in ``tunnel`` scenario, assembled (0.30 m conducting tunnel, WFI, gains)."""
    return assemble(load_scenario("tunnel"))


@pytest.fixture(scope="session")
def image_map(tunnel):
    """The tunnel's image map about the centre line (built once: about a second)."""
    return ImageMap(tunnel.model, tunnel.sensor)
