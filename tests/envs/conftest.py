"""Fixtures of the Gymnasium environment tests: one coarse scene library per course.

A field's library costs tens of seconds at the environments' own settings (the barricades'
strip, nine cylinder kinds); the tests build one per course, once per session, on coarse BEM
panels and tables, and draw fields of one cylinder radius (one kind). The environments' logic
does not depend on how fine the tables are; the superposed model's accuracy is tested with it.
"""

from __future__ import annotations

import warnings

import pytest

gymnasium = pytest.importorskip("gymnasium")

import electrolocation  # noqa: E402,F401  (registers the environments)
from electrolocation.envs import scene_library  # noqa: E402
from electrolocation.errors import AccuracyWarning  # noqa: E402

#: One cylinder radius: one kind per material case.
SCENE_OPTIONS = {"radius_min": 0.1, "radius_max": 0.1}
#: Coarse library: 4 cm panels, short tables.
COARSE = {"panel_size": 0.04, "nodes": 8, "rotations": 4, "tolerance": 1e-3}


@pytest.fixture(autouse=True)
def _quiet_accuracy():
    """The direct solves near obstacles warn about their accuracy; not the subject here."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        yield


@pytest.fixture(scope="session")
def libraries():
    """Coarse scene libraries of Field-v0 and Corridor-v0 (built lazily, shared)."""
    return {course: scene_library(course, scene_options=SCENE_OPTIONS, **COARSE)
            for course in ("field", "corridor")}


@pytest.fixture(scope="session")
def make(libraries):
    """``make(env_id, vector=0, **options)``: an environment, fields on the coarse library."""

    def build(env_id: str, vector: int = 0, **options):
        course = env_id.split("/")[1].split("-")[0].lower()
        if course in libraries:
            options = {"library": libraries[course], "scene_options": SCENE_OPTIONS, **options}
        if vector:
            return gymnasium.make_vec(env_id, num_envs=vector,
                                      vectorization_mode="vector_entry_point", **options)
        return gymnasium.make(env_id, **options)

    return build


def registered() -> list[str]:
    """Every registered ``electrolocation/*`` environment id."""
    return sorted(name for name in gymnasium.registry if name.startswith("electrolocation/"))
