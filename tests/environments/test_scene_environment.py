"""Scene environments: material roles, per-obstacle panels, the tank, user-authored scenes."""

import json

import numpy as np
import pytest

from electrolocation.cli import main
from electrolocation.errors import ConfigError
from electrolocation.field.bem import BemModel
from electrolocation.field.bem.panels import discretise
from electrolocation.materials import PRESETS
from electrolocation.navigate import ClosedLoop, NoReference
from electrolocation.results import trajectory_metrics
from electrolocation.scene import builders
from electrolocation.scene.files import load_scene, parse_scene
from electrolocation.scene.scene import Scene
from electrolocation.sensor import RingSensor


def test_roles_reassign_materials_and_unknown_roles_are_named():
    default = load_scene("curved-corridor")
    mixed = load_scene("curved-corridor", roles={"left": "wood"})
    names = {o.name: o.material.name for o in mixed.obstacles}
    assert names["upper wall"] == "wood" and names["L2"] == "wood"
    assert names["lower wall"] == "aluminium"
    assert {o.material.name for o in default.obstacles} == {"aluminium"}
    with pytest.raises(ConfigError, match="did you mean 'left'"):
        load_scene("curved-corridor", roles={"lefft": "wood"})


def test_per_obstacle_panel_size_overrides_the_solver_panel_size():
    data = {"obstacle": [{"shape": "rectangle", "x": [-0.5, 0.5], "y": [0.2, 0.25],
                          "material": "aluminium", "panel_size": 0.05}]}
    coarse = discretise(parse_scene(data), 0.01)
    data["obstacle"][0].pop("panel_size")
    fine = discretise(parse_scene(data), 0.01)
    assert coarse.count == 2 * (20 + 1) and fine.count == 2 * (100 + 5)
    assert coarse.bodies[0].panel_size == 0.05


def _tank(thickness):
    water = PRESETS["water"]
    return Scene((
        builders.enclosure((-0.4, 0.4), (-0.4, 0.4), thickness, PRESETS["glass"]),
        builders.rectangle((-0.3, 0.3), (0.1, 0.12), PRESETS["aluminium"], "plate"),
    ), water)


def test_the_field_inside_a_closed_insulating_tank_does_not_depend_on_its_thickness():
    """The water inside a closed perfect insulator cannot see beyond it: a thick wall stands
    in exactly for thin glass (whose thin-insulator panels the solver cannot resolve)."""
    sensor = RingSensor()
    poses = np.array([[0.0, 0.0, 0.0], [0.1, -0.05, 0.5]])
    images = []
    for thickness in (0.08, 0.16):
        obstacles = _tank(thickness).obstacles
        scene = Scene((obstacles[0].__class__(obstacles[0].geometry, obstacles[0].material,
                                              "tank", panel_size=0.02), obstacles[1]))
        images.append(BemModel(scene, panel_size=0.02).image(sensor, poses))
    without = BemModel(Scene((_tank(0.08).obstacles[1],)), panel_size=0.02).image(sensor, poses)
    tank_effect = np.abs(images[0] - without).max()
    assert tank_effect > 0.002 * np.ptp(images[0])           # the tank is seen …
    assert np.abs(images[0] - images[1]).max() < 0.02 * tank_effect  # … but not its thickness


def test_finish_line_stops_trajectories_and_no_reference_gives_no_states():
    from electrolocation.control.feedback import Gains, StaticFeedback
    from electrolocation.field.analytic import Tunnel
    from electrolocation.vehicle import Unicycle
    from electrolocation.wfi import design

    sensor = RingSensor()
    model = Tunnel(0.15)
    loop = ClosedLoop(model, sensor, design(model, sensor).estimator(),
                      StaticFeedback(Gains(-20.0, -3.5)), Unicycle(speed=0.15),
                      NoReference(), control_period=0.05, finish_x=0.3)
    trajectories = loop.simulate(np.array([[0.0, 0.02, 0.0], [0.1, 0.0, 0.0]]), 5.0)
    assert trajectories.finished.all() and not trajectories.collided.any()
    last = [int(np.flatnonzero(np.isfinite(trajectories.poses[:, i, 0]))[-1]) for i in range(2)]
    assert last[1] < last[0]  # the one that started nearer the line finished first
    for i, k in enumerate(last):
        assert trajectories.poses[k, i, 0] >= 0.3 > trajectories.poses[k - 1, i, 0]
    rows = trajectory_metrics(trajectories)
    assert all(r["finished"] and r["final_lateral_error"] is None for r in rows)
    assert np.isnan(trajectories.states).all()


def test_a_user_scene_file_and_bitmap_run_with_the_same_command(tmp_path, monkeypatch):
    """Environment authoring: a scene in TOML next to the scenario, and one drawn as a bitmap."""
    import matplotlib.image

    bitmap = np.ones((40, 120))
    bitmap[:4, :] = 0.0      # a wall along the top …
    bitmap[-4:, :] = 0.0     # … and the bottom (dark = obstacle)
    matplotlib.image.imsave(tmp_path / "drawn.png", bitmap, cmap="gray")
    (tmp_path / "my-scene.toml").write_text(
        'name = "drawn"\n[[bitmap]]\nfile = "drawn.png"\nscale = 0.005\n'
        'origin = [-0.3, -0.1]\nmaterial = "aluminium"\n', encoding="utf-8")
    scenario = tmp_path / "mine.toml"
    scenario.write_text("""
name = "mine"
[environment]
model = "scene"
scene = "my-scene.toml"
panel_size = 0.02
[estimator.design]
model = "tunnel"
half_width = 0.08
[controller]
double_pole = -1.75
[simulation]
duration = 2.0
control_period = 0.1
finish_x = 0.2
initial_poses = [[-0.2, 0.01, 0.0]]
""", encoding="utf-8")
    out = tmp_path / "out"
    # with an empty cache the run falls back to the direct BEM and says how to build the table
    monkeypatch.setenv("ELECTROLOCATION_CACHE", str(tmp_path / "cache"))
    with pytest.warns(UserWarning, match="no cached fast model of scene 'drawn'"):
        assert main(["run", str(scenario), "--out", str(out), "--quiet", "--no-figures"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trajectories"][0]["collided"] is False
    assert "my-scene.toml" in (out / "scenario.toml").read_text()
