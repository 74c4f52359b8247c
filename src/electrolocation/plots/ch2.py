"""Counterparts of the Chapter-2 figures: images against receptor angle (Figures 2.5 and 2.7)."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from ..field.base import FieldModel
from ..geometry import Pose
from ..sensor import RingSensor
from ._style import new_figure

__all__ = ["image_variation"]


def _closed(values: np.ndarray) -> np.ndarray:
    return np.concatenate([values, values[..., :1]], axis=-1)


def image_variation(
    model: FieldModel,
    sensor: RingSensor,
    *,
    lateral: Sequence[float],
    lateral_heading: float,
    angular: Sequence[float],
    angular_offset: float,
    title: str,
    offset_label: str = "y",
) -> Figure:
    """Two panels: image vs receptor angle for several lateral (A) and angular (B) offsets.

    Parameters
    ----------
    model : FieldModel
        The environment.
    sensor : RingSensor
        The sensor.
    lateral : sequence of float
        Lateral positions ``y`` (m) of panel A, at heading ``lateral_heading`` (rad).
    lateral_heading : float
        Heading of the poses of panel A, rad.
    angular : sequence of float
        Headings θ (rad) of panel B, at lateral position ``angular_offset`` (m).
    angular_offset : float
        Lateral position of the poses of panel B, m.
    title : str
        Figure title.
    offset_label : str
        How to name the lateral coordinate in legends.

    Returns
    -------
    Figure
        The figure.
    """
    gamma = np.degrees(_closed(sensor.gamma))
    gamma[-1] = 360.0
    figure = new_figure(11.0, 4.2)
    axes = figure.subplots(1, 2, sharey=True)
    lateral_poses = Pose(0.0, np.asarray(lateral, dtype=float), lateral_heading)
    angular_poses = Pose(0.0, angular_offset, np.asarray(angular, dtype=float))
    panels = (
        (axes[0], model.image(sensor, lateral_poses), lateral,
         lambda v: f"{offset_label} = {100 * v:.1f} cm",
         f"(A) lateral offset, θ = {np.degrees(lateral_heading):.0f}°"),
        (axes[1], model.image(sensor, angular_poses), angular,
         lambda v: f"θ = {np.degrees(v):.0f}°",
         f"(B) angular offset, {offset_label} = {100 * angular_offset:.1f} cm"),
    )
    for ax, images, values, label, heading in panels:
        colours = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.9, len(values)))
        for image, value, colour in zip(images, values, colours, strict=True):
            ax.plot(gamma, 1e3 * _closed(image), marker="o", ms=3, color=colour,
                    label=label(value))
        ax.set_xlabel("receptor angle γ (deg)")
        ax.set_xticks(np.arange(0, 361, 45))
        ax.set_xlim(0, 360)
        ax.set_title(heading)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("electric image Φ (mV)")
    figure.suptitle(title)
    return figure
