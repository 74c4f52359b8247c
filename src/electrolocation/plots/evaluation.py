"""The figure of ``electrolocation evaluate``: success against density, and the failures."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from ._style import new_figure
from .scene import draw_scene

__all__ = ["evaluation_figure"]


def evaluation_figure(record: Mapping, failures: Sequence[tuple], *,
                      most: int = 6) -> Figure:
    """Success rate per density band for every case, and up to ``most`` failed trajectories.

    Parameters
    ----------
    record : mapping
        The contents of ``evaluation.json`` (``cases`` with their ``bands``).
    failures : sequence of (str, Scene, ndarray, bool)
        ``(title, scene, poses (samples, 3), collided)`` of failed starts; the first ``most``
        are drawn over their fields.
    most : int, default 6
        How many failures to draw.

    Returns
    -------
    Figure
    """
    shown = list(failures)[:most]
    rows = 1 + (len(shown) + 1) // 2
    figure = new_figure(11.0, 3.2 * rows)
    grid = figure.add_gridspec(rows, 2)
    ax = figure.add_subplot(grid[0, :])
    markers = {"conductive": "o", "insulating": "s", "mixed": "^"}
    for case in record["cases"]:
        bands = [b for b in case["bands"] if b["success_rate"] is not None]
        centres = [0.5 * (b["density"][0] + b["density"][1]) for b in bands]
        rates = [100.0 * b["success_rate"] for b in bands]
        ax.plot(centres, rates, marker=markers.get(case["material"], "o"),
                linestyle="-" if case["navigator"] != "wfi" else "--",
                label=f"{case['material']}, {case['navigator']} "
                      f"({100.0 * case['success_rate']:.0f} % of {case['starts']})")
    ax.axhline(95.0, color="0.6", linewidth=0.8, linestyle=":")
    ax.set_xlabel("obstacle density (cylinders per m²)")
    ax.set_ylabel("success (%)")
    ax.set_ylim(-2, 102)
    ax.set_title("Success against obstacle density (dashed: the tunnel-designed WFI baseline)")
    ax.legend(fontsize=7, ncol=2, loc="lower left")
    for k, (title, scene, poses, collided) in enumerate(shown):
        sub = figure.add_subplot(grid[1 + k // 2, k % 2])
        draw_scene(sub, scene, legend=False)
        poses = np.asarray(poses, dtype=float)
        sub.plot(poses[:, 0], poses[:, 1], color="C3" if collided else "C1", linewidth=1.2)
        sub.plot(poses[0, 0], poses[0, 1], "o", color="C2", markersize=4)
        sub.set_title(f"{title}: {'collided' if collided else 'failed'}", fontsize=9)
    return figure
