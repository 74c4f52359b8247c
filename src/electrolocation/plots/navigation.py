"""Figures of closed-loop runs: environment and trajectories, state traces, commands."""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Annulus

from ..field.analytic import Arena, Tunnel, Wall
from ..navigate.reference import CircleReference, LineReference, Reference
from ..navigate.steady import SteadyStateReference
from ..navigate.trajectories import Trajectories
from ._style import CONDUCTOR_COLOUR, INSULATOR_COLOUR, new_figure
from .scene import draw_scene

__all__ = [
    "command_figure",
    "composite_figure",
    "draw_environment",
    "draw_trajectories",
    "initial_conditions_figure",
    "states_figure",
    "steady_state_figure",
    "trajectory_figure",
]

_WALL = 0.025  # drawn wall thickness, m


def _colour(boundary: str) -> str:
    return CONDUCTOR_COLOUR if boundary == "conductor" else INSULATOR_COLOUR


def _colours(count: int) -> np.ndarray:
    return matplotlib.colormaps["tab10"](np.arange(count) % 10)


def _draw_steady_state(ax: Axes, reference: SteadyStateReference) -> None:
    steady = reference.steady
    for j, branch in enumerate(steady.branches):
        valid = branch.valid
        ax.plot(steady.stations[valid], branch.y[valid], color="0.25", ls=(0, (4, 2)), lw=1.1,
                label="steady state (Algorithm 2)" if j == 0 else None)
        k = int(np.flatnonzero(valid)[len(np.flatnonzero(valid)) // 2])
        ax.annotate(branch.label, (steady.stations[k], branch.y[k]), fontsize=8, color="0.2",
                    xytext=(0, 4), textcoords="offset points", ha="center")


def _is_scene_model(model: object) -> bool:
    """Whether ``model`` solves a scene (a boundary-element model) rather than analytic walls."""
    return hasattr(model, "scene") and hasattr(model, "panels")


def _draw_scene_view(ax: Axes, model: object, x_range, y_range) -> None:
    draw_scene(ax, model.scene, legend=True)
    if y_range is not None:
        x0, x1 = x_range
        y0, y1 = y_range
        pad = 0.12 * max(x1 - x0, y1 - y0)
        xmin, ymin, xmax, ymax = model.scene.bounds
        ax.set_xlim(max(x0 - pad, xmin), min(x1 + pad, xmax))
        ax.set_ylim(max(y0 - pad, ymin), min(y1 + pad, ymax))


def draw_environment(ax: Axes, model: object, reference: Reference | None, x_range,
                     y_range=None) -> None:
    """Draw the boundaries (conductive grey, insulating brown) and the reference path.

    Analytic walls are drawn as bands; a boundary-element model's scene is drawn obstacle by
    obstacle (:func:`~electrolocation.plots.scene.draw_scene`), cropped to ``x_range`` ×
    ``y_range`` plus a margin when ``y_range`` is given.

    Parameters
    ----------
    ax : Axes
        Where to draw.
    model : FieldModel
        The environment: an analytic :class:`Tunnel`, :class:`Wall` or :class:`Arena`, or a
        boundary-element model of a scene (other models draw no boundaries).
    reference : Reference or None
        The steady state to draw (line, circle or steady-state branches); None for none.
    x_range : (float, float)
        x extent of the walls (and of the crop), m.
    y_range : (float, float), optional
        y extent of the crop of a scene, m; default: the whole scene.
    """
    x0, x1 = x_range
    if _is_scene_model(model):
        _draw_scene_view(ax, model, x_range, y_range)
    elif isinstance(model, Tunnel):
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
    if isinstance(reference, SteadyStateReference):
        _draw_steady_state(ax, reference)
    elif isinstance(reference, LineReference):
        ax.axhline(reference.y0, color="0.3", ls=":", lw=1, label="steady state")
    elif isinstance(reference, CircleReference):
        angle = np.linspace(0, 2 * np.pi, 200)
        ax.plot(reference.centre[0] + reference.radius * np.cos(angle),
                reference.centre[1] + reference.radius * np.sin(angle),
                color="0.3", ls=":", lw=1, label="steady state")


def _extent(trajectories: Trajectories) -> tuple[tuple[float, float], tuple[float, float]]:
    xs, ys = trajectories.poses[..., 0], trajectories.poses[..., 1]
    return ((float(np.nanmin(xs)) - 0.05, float(np.nanmax(xs)) + 0.05),
            (float(np.nanmin(ys)), float(np.nanmax(ys))))


def draw_trajectories(ax: Axes, trajectories: Trajectories, highlight: int = 0) -> None:
    """Trajectories with an arrowhead at each initial pose; ``highlight`` drawn solid.

    A red cross marks the end of a trajectory that collided.

    Parameters
    ----------
    ax : Axes
        Where to draw.
    trajectories : Trajectories
        The runs.
    highlight : int, default 0
        Index of the run drawn solid (the others dashed); ``-1`` draws all dashed.
    """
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
    """The environment with all trajectories.

    Parameters
    ----------
    trajectories : Trajectories
        The runs.
    model : FieldModel
        The environment drawn behind the paths.
    reference : Reference
        The desired steady state.
    title : str, default ""
        Axes title; default a legend of the markers.

    Returns
    -------
    Figure
        The figure.
    """
    figure = new_figure(10.0, 4.5 if isinstance(model, (Tunnel, Wall)) else 7.0)
    ax = figure.subplots()
    draw_environment(ax, model, reference, *_extent(trajectories))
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
    for ax, least in ((ax_y, 1.0), (ax_t, 5.0)):
        low, high = ax.get_ylim()
        if high - low < least:  # a flat trace (the gap estimator's ŷ ≡ 0): a readable span
            ax.set_ylim(min(low, -least / 2), max(high, least / 2))
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.grid(alpha=0.3)
        ax.set_xlabel("time (s)")
    ax_y.plot([], [], color="k", lw=1.4, label="actual")
    ax_y.plot([], [], color="k", lw=1, ls="--", label="estimated")
    ax_y.legend(fontsize=8)


def states_figure(trajectories: Trajectories) -> Figure:
    """Actual (solid) and estimated (dashed) relative states of every trajectory.

    Parameters
    ----------
    trajectories : Trajectories
        The runs.

    Returns
    -------
    Figure
        Two panels: lateral offset (cm) and heading (deg) against time.
    """
    figure = new_figure(11.0, 4.0)
    ax_y, ax_t = figure.subplots(1, 2)
    _state_axes(ax_y, ax_t, trajectories, range(trajectories.count))
    figure.suptitle("relative states: actual (solid) and estimated (dashed)")
    return figure


def command_figure(trajectories: Trajectories) -> Figure:
    """Turn-rate commands of every trajectory.

    Parameters
    ----------
    trajectories : Trajectories
        The runs.

    Returns
    -------
    Figure
        The commands (deg/s) against time.
    """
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


def _velocity_axes(ax: Axes, trajectories: Trajectories, index: int) -> None:
    t = trajectories.time
    x, y = trajectories.poses[:, index, 0], trajectories.poses[:, index, 1]
    keep = np.isfinite(x)
    vx = np.gradient(x[keep], t[keep])
    vy = np.gradient(y[keep], t[keep])
    ax.plot(t[keep], vx, color="tab:blue", lw=1.3, label="ẋ")
    ax.plot(t[keep], vy, color="tab:orange", lw=1.3, label="ẏ")
    ax.plot(t[keep], np.hypot(vx, vy), color="0.4", lw=0.8, ls=":", label="|v|")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("inertial velocity (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def composite_figure(trajectories: Trajectories, model: object, reference: Reference, *,
                     highlight: int = 0, rates: bool = False, velocities: bool = False,
                     title: str = "") -> Figure:
    """The composite figure of the text (Figures 3.4/3.5, 4.3–4.14, 5.6–5.22).

    (A) trajectories over the environment (materials coloured, the steady state dashed), then
    for the highlighted (solid) run: the angular rate (``rates``), the lateral and angular
    offsets — actual solid, estimated dashed; only the estimates where the reference has no
    steady state — and the inertial velocity components (``velocities``).

    Parameters
    ----------
    trajectories : Trajectories
        The runs.
    model : FieldModel
        The environment drawn behind the paths.
    reference : Reference
        The desired steady state.
    highlight : int, default 0
        Index of the run traced in the lower panels.
    rates : bool, default False
        Add a panel of the highlighted run's turn rate.
    velocities : bool, default False
        Add a panel of the highlighted run's inertial velocity components.
    title : str, default ""
        Figure title (none if empty).

    Returns
    -------
    Figure
        The figure.
    """
    extras = int(rates) + int(velocities)
    columns = 2 + extras
    scene = _is_scene_model(model)
    figure = new_figure(4.2 * columns if columns > 2 else 12.0, 8.5 if scene else 7.0)
    grid = figure.add_gridspec(2, columns, height_ratios=(1.5, 1) if scene else (1, 1))
    ax_traj = figure.add_subplot(grid[0, :])
    draw_environment(ax_traj, model, reference, *_extent(trajectories))
    draw_trajectories(ax_traj, trajectories, highlight)
    ax_traj.set_title("(A) trajectories (arrow: start; solid: the run traced below)")
    axes = [figure.add_subplot(grid[1, j]) for j in range(columns)]
    letters = iter("BCDE")
    if rates:
        ax_rate = axes.pop(0)
        ax_rate.plot(trajectories.time, np.degrees(trajectories.commands[:, highlight]),
                     color=_colours(trajectories.count)[highlight])
        ax_rate.set_xlabel("time (s)")
        ax_rate.set_ylabel("angular rate (deg/s)")
        ax_rate.grid(alpha=0.3)
        ax_rate.set_title(f"({next(letters)}) angular rate")
    _state_axes(axes[0], axes[1], trajectories, [highlight])
    estimates_only = not np.any(np.isfinite(trajectories.states[:, highlight]))
    what = "estimated " if estimates_only else ""
    axes[0].set_title(f"({next(letters)}) {what}lateral offset")
    axes[1].set_title(f"({next(letters)}) {what}angular offset")
    if velocities:
        _velocity_axes(axes[2], trajectories, highlight)
        axes[2].set_title(f"({next(letters)}) inertial velocity")
    if title:
        figure.suptitle(title)
    return figure


def steady_state_figure(model: object, reference: SteadyStateReference,
                        title: str = "") -> Figure:
    """The scene with the branches of the steady-state trajectory (Figures 4.6, 4.8, 4.10).

    Stations without a steady state are marked in red along the bottom.

    Parameters
    ----------
    model : FieldModel
        The environment.
    reference : SteadyStateReference
        The steady state (its branches and missing stations are drawn).
    title : str, default ""
        Axes title; default the number of branches.

    Returns
    -------
    Figure
        The figure.
    """
    steady = reference.steady
    figure = new_figure(11.0, 5.0)
    ax = figure.subplots()
    xs = (float(steady.stations[0]), float(steady.stations[-1]))
    ys = np.concatenate([b.y[b.valid] for b in steady.branches]) if steady.branches else [0.0]
    draw_environment(ax, model, reference, xs, (float(np.min(ys)), float(np.max(ys))))
    missing = [x for x, _ in steady.missing]
    if missing:
        ax.plot(missing, np.full(len(missing), ax.get_ylim()[0]), "|", color="red", ms=10,
                label=f"no steady state ({len(missing)} stations)")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    ax.set_title(title or f"steady-state trajectory: {len(steady.branches)} branch(es)")
    return figure


def initial_conditions_figure(trajectories: Trajectories, model: object,
                              reference: Reference, title: str = "") -> Figure:
    """Trajectories from lateral offsets (θ₀ = 0) and angular offsets (y₀ = 0) side by side.

    As Figures 5.7, 5.9, 5.11, 5.13, 5.15, 5.17, 5.19 and 5.21. Runs are grouped by their
    initial inertial heading: exactly 0 in panel A, anything else in panel B.

    Parameters
    ----------
    trajectories : Trajectories
        The runs.
    model : FieldModel
        The environment drawn behind the paths.
    reference : Reference
        The desired steady state.
    title : str, default ""
        Figure title (none if empty).

    Returns
    -------
    Figure
        The figure (an empty group's panel is hidden).
    """
    start = trajectories.poses[0]
    groups = (("(A) initial lateral offset varied", np.flatnonzero(start[:, 2] == 0.0)),
              ("(B) initial angular offset varied", np.flatnonzero(start[:, 2] != 0.0)))
    figure = new_figure(12.0, 5.5)
    axes = figure.subplots(1, 2)
    for ax, (label, index) in zip(axes, groups, strict=True):
        if index.size == 0:
            ax.set_visible(False)
            continue
        subset = trajectories.select(index)
        draw_environment(ax, model, reference, *_extent(trajectories))
        draw_trajectories(ax, subset, highlight=-1)
        ax.set_title(label)
    if title:
        figure.suptitle(title)
    return figure


def navigation_figures(trajectories: Trajectories, model: object, reference: Reference, *,
                       title: str = "", composite_title: str = "", rates: bool = False,
                       velocities: bool = False) -> dict[str, Figure]:
    """The standard figure set of a results folder, by file name.

    Parameters
    ----------
    trajectories : Trajectories
        A simulated or rig run.
    model : FieldModel
        The environment drawn behind the paths.
    reference : Reference
        The desired steady state.
    title : str
        Title of ``trajectories.png``.
    composite_title : str
        Title of ``composite.png``.
    rates : bool
        Composite: plot turn rates (circle following).
    velocities : bool
        Composite: plot inertial velocities (scenes).

    Returns
    -------
    dict of str to Figure
        ``trajectories.png``, ``states.png``, ``command.png``, ``composite.png``.
    """
    return {
        "trajectories.png": trajectory_figure(trajectories, model, reference, title=title),
        "states.png": states_figure(trajectories),
        "command.png": command_figure(trajectories),
        "composite.png": composite_figure(trajectories, model, reference, rates=rates,
                                          velocities=velocities, title=composite_title),
    }
