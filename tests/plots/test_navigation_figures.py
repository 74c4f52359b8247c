"""What the closed-loop figures draw: the paths, traces and environment of a run, in the units
their axes state."""

import dataclasses

import matplotlib.colors
import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.patches import Annulus

from electrolocation.assembly import assemble
from electrolocation.field import Tunnel
from electrolocation.navigate.reference import LineReference
from electrolocation.navigate.trajectories import Trajectories
from electrolocation.plots._style import CONDUCTOR_COLOUR, INSULATOR_COLOUR
from electrolocation.plots.navigation import (
    command_figure,
    composite_figure,
    navigation_figures,
    states_figure,
    trajectory_figure,
)
from electrolocation.scenario import load_scenario


def _run(name, duration, poses=None):
    scenario = load_scenario(name)
    assembly = assemble(scenario)
    start = scenario.simulation.initial_poses if poses is None else poses
    return assembly, assembly.loop.simulate(start, duration)


@pytest.fixture(scope="module")
def tunnel_run():
    return _run("tunnel", 2.0)


def _paths(trajectories):
    """Each trajectory's (x, y) samples up to where it stopped."""
    return [p[np.isfinite(p[:, 0]), :2] for p in np.moveaxis(trajectories.poses, 1, 0)]


def _lines_with_data(ax, data):
    return [line for line in ax.get_lines()
            if line.get_xydata().shape == np.shape(data)
            and np.allclose(line.get_xydata(), data, rtol=0, atol=1e-12)]


def _rgb(colour):
    return tuple(np.round(matplotlib.colors.to_rgb(colour), 3))


def test_trajectory_figure_draws_every_path_in_its_tunnel(tunnel_run):
    assembly, trajectories = tunnel_run
    assert trajectories.count >= 4 and not trajectories.collided.any()
    figure = trajectory_figure(trajectories, assembly.model, assembly.reference)
    (ax,) = figure.axes
    paths = _paths(trajectories)
    for i, path in enumerate(paths):
        (line,) = _lines_with_data(ax, path)  # exactly one line per trajectory, in metres
        assert line.get_linestyle() == ("-" if i == 0 else "--")  # the highlighted run solid
    # one line per trajectory and the reference's centre line, nothing else (no collisions)
    assert len(ax.get_lines()) == trajectories.count + 1
    reference = [line for line in ax.get_lines() if np.ptp(line.get_ydata()) == 0
                 and line.get_ydata()[0] == assembly.reference.y0]
    assert len(reference) == 1 and reference[0].get_label() == "steady state"
    # an arrow from each initial pose along its heading
    arrows = [child for child in ax.texts if hasattr(child, "arrow_patch")]
    assert len(arrows) == trajectories.count
    for arrow, pose in zip(arrows, trajectories.poses[0], strict=True):
        np.testing.assert_allclose(arrow.xyann, pose[:2])
        direction = np.subtract(arrow.xy, arrow.xyann)
        np.testing.assert_allclose(np.arctan2(direction[1], direction[0]), pose[2], atol=1e-12)
    # the two walls are bands beyond y = ±a, in the conductor's colour, and both are in view
    a = assembly.model.half_width
    bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(bands) == 2
    spans = sorted((float(b.get_paths()[0].vertices[:, 1].min()),
                    float(b.get_paths()[0].vertices[:, 1].max())) for b in bands)
    assert spans[0][1] == pytest.approx(-a) and spans[1][0] == pytest.approx(a)
    assert {_rgb(b.get_facecolor()[0][:3]) for b in bands} == {_rgb(CONDUCTOR_COLOUR)}
    y_low, y_high = ax.get_ylim()
    assert y_low < spans[0][0] and y_high > spans[1][1]
    x_low, x_high = ax.get_xlim()
    every = np.concatenate(paths)
    assert x_low <= every[:, 0].min() and x_high >= every[:, 0].max()
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    assert ax.get_title().startswith("trajectories")


def test_a_mixed_tunnel_colours_each_wall_by_its_material(tunnel_run):
    _, trajectories = tunnel_run
    model = Tunnel(0.15, upper="insulator", lower="conductor")
    ax = trajectory_figure(trajectories, model, LineReference()).axes[0]
    colour_at = {}
    for band in (c for c in ax.collections if isinstance(c, PolyCollection)):
        side = np.sign(band.get_paths()[0].vertices[:, 1].mean())
        colour_at[side] = _rgb(band.get_facecolor()[0][:3])
    assert colour_at == {1.0: _rgb(INSULATOR_COLOUR), -1.0: _rgb(CONDUCTOR_COLOUR)}


def test_a_collision_is_marked_where_the_path_ends(tunnel_run):
    _, trajectories = tunnel_run
    poses = trajectories.poses.copy()
    poses[40:, 1, :] = np.nan  # the second trajectory stops at sample 39 …
    collided = np.zeros(trajectories.count, dtype=bool)
    collided[1] = True  # … on a wall
    stopped = Trajectories(trajectories.time, poses, trajectories.states, trajectories.estimates,
                           trajectories.commands, trajectories.clearance, None, collided)
    ax = trajectory_figure(stopped, Tunnel(0.15), LineReference()).axes[0]
    marks = [line for line in ax.get_lines() if line.get_marker() == "x"]
    assert len(marks) == 1
    np.testing.assert_allclose(marks[0].get_xydata(), [poses[39, 1, :2]])
    assert _rgb(marks[0].get_color()) == _rgb("red")
    (path,) = _lines_with_data(ax, poses[:40, 1, :2])
    assert len(path.get_xydata()) == 40


def test_states_figure_traces_actual_and_estimated_states_in_cm_and_degrees(tunnel_run):
    _, trajectories = tunnel_run
    ax_y, ax_t = states_figure(trajectories).axes
    assert ax_y.get_ylabel() == "lateral y, ŷ (cm)" and ax_t.get_ylabel().endswith("(deg)")
    t = trajectories.time
    for i in range(trajectories.count):
        for series, dashed in ((trajectories.states, False), (trajectories.estimates, True)):
            (lateral,) = _lines_with_data(ax_y, np.column_stack([t, 100 * series[:, i, 0]]))
            (heading,) = _lines_with_data(ax_t,
                                          np.column_stack([t, np.degrees(series[:, i, 1])]))
            assert (lateral.get_linestyle() == "--") is dashed
            assert (heading.get_linestyle() == "--") is dashed
    # two traces per trajectory, the zero line, and (left) the two legend keys
    assert len(ax_t.get_lines()) == 2 * trajectories.count + 1
    assert len(ax_y.get_lines()) == 2 * trajectories.count + 3
    assert [text.get_text() for text in ax_y.get_legend().get_texts()] == ["actual",
                                                                          "estimated"]
    assert ax_y.get_xlabel() == ax_t.get_xlabel() == "time (s)"


def test_a_flat_estimate_gets_a_readable_axis(tunnel_run):
    # the gap estimator's ŷ is identically zero and a field run has no actual state: the axis
    # must not autoscale to a span of rounding errors
    _, trajectories = tunnel_run
    flat = np.array(trajectories.estimates)
    flat[..., 0] = 0.0
    run = dataclasses.replace(trajectories, estimates=flat,
                              states=np.full_like(trajectories.states, np.nan))
    ax_y, ax_t = states_figure(run).axes
    low, high = ax_y.get_ylim()
    assert low <= -0.5 and high >= 0.5  # cm
    assert np.ptp(ax_t.get_ylim()) >= 5.0  # deg; a real trace keeps its own span


def test_command_figure_draws_each_turn_rate_in_degrees_per_second(tunnel_run):
    _, trajectories = tunnel_run
    (ax,) = command_figure(trajectories).axes
    assert len(ax.get_lines()) == trajectories.count
    for i, line in enumerate(ax.get_lines()):
        np.testing.assert_allclose(line.get_ydata(), np.degrees(trajectories.commands[:, i]))
        np.testing.assert_allclose(line.get_xdata(), trajectories.time)
    assert ax.get_ylabel() == "turn rate u (deg/s)" and ax.get_xlabel() == "time (s)"
    # the controller does turn: the traces are not flat
    assert max(np.ptp(line.get_ydata()) for line in ax.get_lines()) > 1.0


def test_composite_figure_traces_the_highlighted_run(tunnel_run):
    assembly, trajectories = tunnel_run
    highlight = 2
    figure = composite_figure(trajectories, assembly.model, assembly.reference,
                              highlight=highlight, title="Figure 3.4")
    ax_traj, ax_y, ax_t = figure.axes
    assert figure.get_suptitle() == "Figure 3.4"
    assert [ax.get_title()[:3] for ax in figure.axes] == ["(A)", "(B)", "(C)"]
    (solid,) = [line for line in ax_traj.get_lines() if line.get_linestyle() == "-"]
    np.testing.assert_allclose(solid.get_xydata(), _paths(trajectories)[highlight])
    t = trajectories.time
    assert len(_lines_with_data(
        ax_y, np.column_stack([t, 100 * trajectories.states[:, highlight, 0]]))) == 1
    assert len(_lines_with_data(
        ax_t, np.column_stack([t, np.degrees(trajectories.estimates[:, highlight, 1])]))) == 1
    # only the highlighted run below: two traces, the zero line (and on the left two keys)
    assert len(ax_t.get_lines()) == 3 and len(ax_y.get_lines()) == 5


def test_arena_composite_with_rates_draws_the_arena_and_the_circle():
    assembly, trajectories = _run("arena", 1.0)
    figure = composite_figure(trajectories, assembly.model, assembly.reference, rates=True)
    ax_traj, ax_rate, ax_y, ax_t = figure.axes
    assert [ax.get_title()[:3] for ax in figure.axes] == ["(A)", "(B)", "(C)", "(D)"]
    assert ax_rate.get_title().endswith("angular rate")
    t = trajectories.time
    assert len(_lines_with_data(
        ax_y, np.column_stack([t, 100 * trajectories.states[:, 0, 0]]))) == 1
    assert len(_lines_with_data(
        ax_t, np.column_stack([t, np.degrees(trajectories.states[:, 0, 1])]))) == 1
    np.testing.assert_allclose(ax_rate.get_lines()[0].get_ydata(),
                               np.degrees(trajectories.commands[:, 0]))
    radius = assembly.model.radius
    (annulus,) = [p for p in ax_traj.patches if isinstance(p, Annulus)]
    assert tuple(annulus.get_center()) == (0.0, 0.0)
    assert annulus.get_radii()[0] - annulus.get_width() == pytest.approx(radius)  # inner edge
    for limits in (ax_traj.get_xlim(), ax_traj.get_ylim()):
        assert limits[0] < -radius and limits[1] > radius
    reference = assembly.reference
    (circle,) = [line for line in ax_traj.get_lines() if line.get_label() == "steady state"]
    xy = circle.get_xydata() - np.asarray(reference.centre)
    np.testing.assert_allclose(np.hypot(xy[:, 0], xy[:, 1]), reference.radius)
    for path in _paths(trajectories):
        assert len(_lines_with_data(ax_traj, path)) == 1
        assert np.all(np.hypot(path[:, 0], path[:, 1]) < radius)


def test_the_results_folder_figure_set(tunnel_run):
    assembly, trajectories = tunnel_run
    figures = navigation_figures(trajectories, assembly.model, assembly.reference,
                                 title="paths", composite_title="all")
    assert set(figures) == {"trajectories.png", "states.png", "command.png", "composite.png"}
    assert figures["trajectories.png"].axes[0].get_title() == "paths"
    assert figures["composite.png"].get_suptitle() == "all"


def test_a_scene_composite_crops_the_scene_to_the_run_and_draws_velocities(tunnel_run):
    """A boundary-element model is drawn from its scene (only ``scene`` and ``panels`` are
    read), cropped to the run plus a margin; the velocity panel differentiates the path."""
    from types import SimpleNamespace

    from matplotlib.patches import PathPatch

    from electrolocation.scene import load_scene

    scene = load_scene("plates-tunnel")
    model = SimpleNamespace(scene=scene, panels=None)
    _, trajectories = tunnel_run
    figure = composite_figure(trajectories, model, LineReference(), velocities=True)
    ax_traj, _, _, ax_v = figure.axes
    assert ax_v.get_title() == "(D) inertial velocity"
    assert len([p for p in ax_traj.patches if isinstance(p, PathPatch)]) == len(scene.obstacles)
    xs, ys = trajectories.poses[..., 0], trajectories.poses[..., 1]
    xmin, ymin, xmax, ymax = scene.bounds
    (x0, x1), (y0, y1) = ax_traj.get_xlim(), ax_traj.get_ylim()
    # the run is in view, and the view stays inside the scene
    assert x0 <= np.nanmin(xs) and x1 >= np.nanmax(xs) and y0 <= np.nanmin(ys)
    assert y1 >= np.nanmax(ys)
    assert xmin <= x0 and x1 <= xmax and ymin <= y0 and y1 <= ymax
    t, x, y = trajectories.time, xs[:, 0], ys[:, 0]
    vx, vy, speed = ax_v.get_lines()
    np.testing.assert_allclose(vx.get_ydata(), np.gradient(x, t))
    np.testing.assert_allclose(vy.get_ydata(), np.gradient(y, t))
    np.testing.assert_allclose(speed.get_ydata(), np.hypot(np.gradient(x, t), np.gradient(y, t)))
    # the unicycle moves at its constant speed: |v| stays at the scenario's speed inside the run
    scenario_speed = load_scenario("tunnel").vehicle.speed
    np.testing.assert_allclose(speed.get_ydata()[1:-1], scenario_speed, rtol=2e-2)
    assert [text.get_text() for text in ax_v.get_legend().get_texts()] == ["ẋ", "ẏ", "|v|"]
