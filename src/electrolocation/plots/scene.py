"""Figures of scenes: obstacles coloured by material class, sensors, boundary panels.

Conducting obstacles (``|κ| > 1``: they conduct better than the water) are grey and insulating
ones brown, as in the dissertation's figures; each material gets its own shade in the legend.
"""

from __future__ import annotations

import matplotlib.colors as mcolors
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, FancyArrow, PathPatch
from matplotlib.path import Path

from ..scene.scene import Scene
from ._style import CONDUCTOR_COLOUR, INSULATOR_COLOUR, new_figure

__all__ = ["WATER_COLOUR", "draw_panels", "draw_scene", "scene_figure"]

#: Background colour of the water.
WATER_COLOUR = "#e8f1f8"


def _path(polygon) -> Path:
    rings = [np.asarray(polygon.exterior.coords)] + [np.asarray(h.coords)
                                                       for h in polygon.interiors]
    vertices = np.concatenate(rings)
    codes = np.concatenate([[Path.MOVETO] + [Path.LINETO] * (len(r) - 2) + [Path.CLOSEPOLY]
                            for r in rings])
    return Path(vertices, codes)


def _shade(base: str, index: int) -> tuple[float, float, float]:
    rgb = np.array(mcolors.to_rgb(base))
    return tuple(np.clip(rgb * (1.0 - 0.18 * index) + 0.0, 0, 1))


def draw_scene(ax: Axes, scene: Scene, *, legend: bool = True) -> None:
    """Draw the scene's obstacles on ``ax`` (metres, equal aspect).

    Conductors are shaded grey, insulators brown, one shade per material.

    Parameters
    ----------
    ax : Axes
        Where to draw.
    scene : Scene
        The obstacles (the limits follow the scene's bounds).
    legend : bool, default True
        Add a legend of the materials.
    """
    ax.set_facecolor(WATER_COLOUR)
    shades: dict[str, tuple] = {}
    counts = {"conductor": 0, "insulator": 0}
    for obstacle in scene.obstacles:
        kind = "conductor" if scene.is_conductive(obstacle) else "insulator"
        name = obstacle.material.name
        if name not in shades:
            base = CONDUCTOR_COLOUR if kind == "conductor" else INSULATOR_COLOUR
            shades[name] = (_shade(base, counts[kind]), kind)
            counts[kind] += 1
            label = f"{name} ({'conducting' if kind == 'conductor' else 'insulating'})"
        else:
            label = None
        ax.add_patch(PathPatch(_path(obstacle.geometry), facecolor=shades[name][0],
                               edgecolor="0.2", linewidth=0.6, label=label))
    if not scene.is_empty:
        xmin, ymin, xmax, ymax = scene.bounds
        pad = 0.05 * max(xmax - xmin, ymax - ymin, 0.1)
        ax.set_xlim(xmin - pad, xmax + pad)
        ax.set_ylim(ymin - pad, ymax + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if legend and shades:
        ax.legend(loc="upper right", fontsize=8, framealpha=0.9)


def draw_panels(ax: Axes, panels) -> None:
    """Overlay boundary panels (from :func:`electrolocation.field.bem.discretise`) with normals.

    Parameters
    ----------
    ax : Axes
        Where to draw.
    panels : Panels
        The panels (start, end, midpoints, normals, lengths); normals are drawn half a median
        panel long.
    """
    segments = np.stack([panels.start, panels.end], axis=1)
    for a, b in segments:
        ax.plot([a[0], b[0]], [a[1], b[1]], color="tab:blue", linewidth=0.5)
    scale = 0.5 * float(np.median(panels.length)) if panels.count else 0.0
    ax.quiver(panels.mid[:, 0], panels.mid[:, 1], panels.normal[:, 0] * scale,
              panels.normal[:, 1] * scale, angles="xy", scale_units="xy", scale=1,
              color="tab:red", width=0.002)


def scene_figure(
    scene: Scene, *, poses: np.ndarray | None = None, sensor_radius: float = 0.0375,
    title: str | None = None, width: float = 9.0,
) -> Figure:
    """A figure of the scene, optionally with the sensor (disc and heading) at poses ``(n, 3)``.

    Parameters
    ----------
    scene : Scene
        The scene.
    poses : array_like, shape ``(n, 3)``, optional
        Sensor poses to draw (m, m, rad).
    sensor_radius : float, default 0.0375
        Radius of the drawn sensor disc, m.
    title : str, optional
        Axes title; default the scene's name, obstacle count, frequency and materials.
    width : float, default 9
        Figure width, inches (the height follows the scene's aspect).

    Returns
    -------
    Figure
        The figure.
    """
    xmin, ymin, xmax, ymax = scene.bounds if not scene.is_empty else (-0.5, -0.5, 0.5, 0.5)
    aspect = (ymax - ymin + 0.1) / max(xmax - xmin + 0.1, 1e-9)
    figure = new_figure(width, float(np.clip(width * aspect + 0.8, 2.5, 9.0)))
    ax = figure.subplots()
    draw_scene(ax, scene)
    if poses is not None:
        for x, y, theta in np.atleast_2d(poses):
            ax.add_patch(Circle((x, y), sensor_radius, fill=False, edgecolor="tab:blue",
                                linewidth=1.2))
            ax.add_patch(FancyArrow(x, y, 1.6 * sensor_radius * np.cos(theta),
                                    1.6 * sensor_radius * np.sin(theta),
                                    width=0.12 * sensor_radius, color="tab:blue"))
    ax.set_title(title or f"{scene.name} — {len(scene.obstacles)} obstacle(s), "
                 f"{scene.frequency:g} Hz, materials: {scene.material_set}")
    return figure
