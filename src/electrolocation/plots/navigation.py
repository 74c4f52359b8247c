"""Figures of closed-loop runs: environment and trajectories, state traces, commands."""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Annulus

from ..field.analytic import Arena, Tunnel, Wall
from ..navigate.engine import Trajectories
from ..navigate.reference import CircleReference, LineReference, Reference
from ._style import CONDUCTOR_COLOUR, INSULATOR_COLOUR, new_figure

__all__ = [
    "command_figure",
    "composite_figure",
    "draw_environment",
    "draw_trajectories",
    "states_figure",
    "trajectory_figure",
]

_WALL = 0.025  # drawn wall thickness, m


def _colour(boundary: str) -> str:
    return CONDUCTOR_COLOUR if boundary == "conductor" else INSULATOR_COLOUR


def _colours(count: int) -> np.ndarray:
    return matplotlib.colormaps["tab10"](np.arange(count) % 10)


def draw_environment(ax: Axes, model: object, reference: Reference | None, x_range) -> None:
    """Draw the boundaries (conductive grey, insulating brown) and the reference path."""
    x0, x1 = x_range
    if isinstance(model, Tunnel):
        a = model.half_width
        ax.fill_between([x0, x1], a, a + _WALL, color=_colour(model.upper), lw=0)
        ax.fill_between([x0, x1], -a - _WALL, -a, color=_colour(model.lower), lw=0)
        ax.set_ylim(-a - 1.5 * _WALL, a + 1.5 * _WALL)
    elif isinstance(model, Wall):
        ax.fill_between([x0, x1], -_WALL, 0.0, color=_colour(model.boundary), lw=0)
    elif isinstance(model, Arena):
        ax.add_patch(Annulus((0.0, 0.0), model.radius + _WALL, _WALL,
                             color=_colour(model.boundary), lw=0))
        lim = model.radius + 1.5 * _WALL
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal", adjustable="box")
    if isinstance(reference, LineReference):
        ax.axhline(reference.y0, color="0.3", ls=":", lw=1, label="steady state")
    elif isinstance(reference, CircleReference):
        angle = np.linspace(0, 2 * np.pi, 200)
        ax.plot(reference.centre[0] + reference.radius * np.cos(angle),
                reference.centre[1] + reference.radius * np.sin(angle),
                color="0.3", ls=":", lw=1, label="steady state")


def draw_trajectories(ax: Axes, trajectories: Trajectories, highlight: int = 0) -> None:
    """Trajectories with an arrowhead at each initial pose; ``highlight`` drawn solid."""
    colours = _colours(trajectories.count)
    for i in range(trajectories.count):
        path = trajectories.poses[:, i]
        path = path[np.isfinite(path[:, 0])]
        style = "-" if i == highlight else "--"
        ax.plot(path[:, 0], path[:, 1], style, color=colours[i], lw=1.6 if i == highlight else 1)
        x, y, theta = path[0]
        ax.annotate("", xy=(x + 0.03 * np.cos(theta), y + 0.03 * np.sin(theta)), xytext=(x, y),
                    arrowprops={"arrowstyle": "-|>", "color": colours[i], "lw": 1.5})
        if trajectories.collided[i]:
            ax.plot(path[-1, 0], path[-1, 1], "x", color="red", ms=8, mew=2)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)


def trajectory_figure(trajectories: Trajectories, model: object, reference: Reference,
                      title: str = "") -> Figure:
    """The environment with all trajectories."""
    figure = new_figure(10.0, 4.5 if isinstance(model, (Tunnel, Wall)) else 7.0)
    ax = figure.subplots()
    xs = trajectories.poses[..., 0]
    draw_environment(ax, model, reference, (np.nanmin(xs) - 0.05, np.nanmax(xs) + 0.05))
    draw_trajectories(ax, trajectories)
    ax.set_title(title or "trajectories (arrow: initial pose; x: collision)")
    return figure


def _state_axes(ax_y: Axes, ax_t: Axes, trajectories: Trajectories, indices) -> None:
    colours = _colours(trajectories.count)
    t = trajectories.time
    for i in indices:
        ax_y.plot(t, 100 * trajectories.states[:, i, 0], color=colours[i], lw=1.4)
        ax_y.plot(t, 100 * trajectories.estimates[:, i, 0], color=colours[i], lw=1, ls="--")
        ax_t.plot(t, np.degrees(trajectories.states[:, i, 1]), color=colours[i], lw=1.4)
        ax_t.plot(t, np.degrees(trajectories.estimates[:, i, 1]), color=colours[i], lw=1,
                  ls="--")
    ax_y.set_ylabel("lateral y, ŷ (cm)")
    ax_t.set_ylabel("heading θ, θ̂ (deg)")
    for ax in (ax_y, ax_t):
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.grid(alpha=0.3)
        ax.set_xlabel("time (s)")
    ax_y.plot([], [], color="k", lw=1.4, label="actual")
    ax_y.plot([], [], color="k", lw=1, ls="--", label="estimated")
    ax_y.legend(fontsize=8)


def states_figure(trajectories: Trajectories) -> Figure:
    """Actual (solid) and estimated (dashed) relative states of every trajectory."""
    figure = new_figure(11.0, 4.0)
    ax_y, ax_t = figure.subplots(1, 2)
    _state_axes(ax_y, ax_t, trajectories, range(trajectories.count))
    figure.suptitle("relative states: actual (solid) and estimated (dashed)")
    return figure


def command_figure(trajectories: Trajectories) -> Figure:
    """Turn-rate commands of every trajectory."""
    figure = new_figure(8.0, 3.5)
    ax = figure.subplots()
    colours = _colours(trajectories.count)
    for i in range(trajectories.count):
        ax.plot(trajectories.time, np.degrees(trajectories.commands[:, i]), color=colours[i])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("turn rate u (deg/s)")
    ax.grid(alpha=0.3)
    ax.set_title("command")
    return figure


def composite_figure(trajectories: Trajectories, model: object, reference: Reference, *,
                     highlight: int = 0, rates: bool = False, title: str = "") -> Figure:
    """The composite of Figures 3.4/3.5: trajectories, then traces of the highlighted run."""
    panels = 4 if rates else 3
    figure = new_figure(12.0, 8.0 if rates else 7.0)
    grid = figure.add_gridspec(2, panels - 1)
    ax_traj = figure.add_subplot(grid[0, :])
    xs = trajectories.poses[..., 0]
    draw_environment(ax_traj, model, reference, (np.nanmin(xs) - 0.05, np.nanmax(xs) + 0.05))
    draw_trajectories(ax_traj, trajectories, highlight)
    ax_traj.set_title("(A) trajectories")
    axes = [figure.add_subplot(grid[1, j]) for j in range(panels - 1)]
    if rates:
        ax_rate = axes.pop(0)
        ax_rate.plot(trajectories.time, np.degrees(trajectories.commands[:, highlight]),
                     color=_colours(trajectories.count)[highlight])
        ax_rate.set_xlabel("time (s)")
        ax_rate.set_ylabel("angular rate (deg/s)")
        ax_rate.grid(alpha=0.3)
        ax_rate.set_title("(B) angular rate")
    _state_axes(axes[0], axes[1], trajectories, [highlight])
    first = "C" if rates else "B"
    axes[0].set_title(f"({first}) lateral offset")
    axes[1].set_title(f"({chr(ord(first) + 1)}) angular offset")
    if title:
        figure.suptitle(title)
    return figure
