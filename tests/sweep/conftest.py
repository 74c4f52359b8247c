"""Fixtures of the sweep tests: a tiny tunnel scenario and small specs that run in ms a cell."""

from __future__ import annotations

from pathlib import Path

import pytest

TINY_SCENARIO = """
name = "tiny-tunnel"
[environment]
model = "tunnel"
half_width = 0.15
[sensor]
receptors = 12
[vehicle]
speed = 0.15
[estimator]
harmonics = 3
[controller]
double_pole = -1.75
[simulation]
duration = 6.0
control_period = 0.1
initial_poses = [[0.0, 0.04, 0.0], [0.0, -0.03, 0.3]]
"""


def write_spec(folder: Path, body: str, name: str = "spec.toml") -> Path:
    """Write the tiny scenario beside a sweep spec whose ``scenario`` is that file."""
    (folder / "tiny.toml").write_text(TINY_SCENARIO, encoding="utf-8")
    path = folder / name
    path.write_text('scenario = "tiny.toml"\n' + body, encoding="utf-8")
    return path


SMALL_GRID = """
seeds = 2
[axes]
"controller.double_pole" = [-1.0, -2.0]
"vehicle.speed" = [0.1, 0.2]
[jitter]
initial_poses = [0.0, 0.01, 0.05]
"""


@pytest.fixture
def small_spec(tmp_path: Path) -> Path:
    """A 2 × 2 grid × 2 seeds sweep of the tiny tunnel (8 cells)."""
    return write_spec(tmp_path, SMALL_GRID)
