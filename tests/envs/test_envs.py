"""The Gymnasium environments: registration, Gymnasium's checker, definitions, seeding."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import electrolocation  # noqa: E402
from electrolocation.envs import IMAGE_SCALE, FieldEnv, TunnelEnv, wfi_policy  # noqa: E402
from electrolocation.envs.field import CorridorEnv  # noqa: E402
from electrolocation.errors import ParameterError  # noqa: E402

IDS = ("electrolocation/Corridor-v0", "electrolocation/Field-v0", "electrolocation/Tunnel-v0")


def _registered() -> list[str]:
    return sorted(name for name in gymnasium.registry if name.startswith("electrolocation/"))


def test_the_three_environments_are_registered_with_string_entry_points():
    assert tuple(_registered()) == IDS
    for name in IDS:
        spec = gymnasium.spec(name)
        assert isinstance(spec.entry_point, str) and spec.entry_point.startswith(
            "electrolocation.envs.")
        assert isinstance(spec.vector_entry_point, str)


def test_registering_again_changes_nothing_and_warns_nothing():
    before = {name: gymnasium.spec(name) for name in IDS}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        electrolocation._register_environments()
    assert {name: gymnasium.spec(name) for name in IDS} == before


@pytest.mark.parametrize("env_id", _registered())
def test_check_env_passes(make, env_id):
    env = make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Box observation space (min|max)imum.*")
        check_env(env.unwrapped, skip_render_check=False)
    env.close()


@pytest.mark.parametrize("env_id", _registered())
def test_check_env_passes_with_noise_and_estimates(make, env_id):
    # (mixed materials on the tunnel only: a field's would build another frame's table)
    materials = "mixed" if "Tunnel" in env_id else "conductive"
    env = make(env_id, noise=2e-7, observe_estimates=True, materials=materials)
    assert env.observation_space.shape == (18,)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*Box observation space (min|max)imum.*")
        check_env(env.unwrapped)


def _run(env, seed: int, actions: np.ndarray) -> list:
    out = [env.reset(seed=seed)]
    for action in actions:
        result = env.step(action)
        out.append(result)
        if result[2] or result[3]:
            out.append(env.reset())
    return out


def _same(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _same(a[key], b[key])
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _same(x, y)
    else:
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("env_id", IDS)
def test_a_seeded_reset_reproduces_observations_and_steps_exactly(make, env_id, rng):
    actions = rng.uniform(-1, 1, (60, 1)).astype(np.float32)
    first = make(env_id, noise=1e-6, time_limit=1.0)
    second = make(env_id, noise=1e-6, time_limit=1.0)
    runs = [_run(first, 7, actions), _run(second, 7, actions), _run(first, 7, actions)]
    _same(runs[0], runs[1])
    _same(runs[0], runs[2])
    assert sum(len(r) == 2 for r in runs[0]) >= 3  # episodes ended and were reset in turn
    other = make(env_id).reset(seed=8)
    assert not np.array_equal(other[0], runs[0][0][0])


@pytest.mark.parametrize("env_id", ["electrolocation/Field-v0", "electrolocation/Corridor-v0"])
def test_each_reset_draws_a_new_field_from_the_seed(make, env_id):
    env = make(env_id)
    seeds = [env.reset(seed=s)[1]["scene_seed"] for s in (1, 2)]
    seeds += [env.reset()[1]["scene_seed"] for _ in range(2)]
    assert len(set(seeds)) == 4
    assert env.reset(seed=1)[1]["scene_seed"] == seeds[0]


def test_a_field_from_the_seeds_given_is_drawn_again_without_drawing(make):
    env = make("electrolocation/Field-v0", scene_seeds=[3, 4])
    seen = {env.reset(seed=s)[1]["scene_seed"] for s in range(12)}
    assert seen == {3, 4}
    assert set(env.unwrapped._scenes) == {3, 4}


def test_the_observation_is_the_scaled_image_and_the_wfi_estimates(make):
    env = make("electrolocation/Tunnel-v0", observe_estimates=True).unwrapped
    observation, info = env.reset(seed=3)
    settings = env.settings
    image = env.course.model.image(settings.sensor, info["pose"][None])
    assert observation.dtype == np.float32
    np.testing.assert_allclose(observation[:16], image[0] / IMAGE_SCALE["1m"], rtol=1e-6)
    np.testing.assert_allclose(observation[16:], settings.wfi(image)[0], rtol=1e-6, atol=1e-9)
    # the estimates are those of the navigator's estimator: ŷ has the sign of y near the centre
    observation, *_ = env.reset(options={"start": [0.0, 0.1, 0.0]})
    assert observation[16] * 0.1 > 0


def test_the_action_is_the_turn_rate_as_a_fraction_of_the_limit(make):
    env = make("electrolocation/Tunnel-v0", turn_rate_limit=1.0).unwrapped
    env.reset(seed=0, options={"start": [0.0, 0.0, 0.0]})
    env.step(np.array([0.5], dtype=np.float32))
    dt = env.settings.control_period
    assert env.pose[2] == pytest.approx(0.5 * dt)
    env.step(np.array([5.0], dtype=np.float32))  # clipped to the limit
    assert env.pose[2] == pytest.approx(1.5 * dt)


def test_the_reward_is_progress_less_the_penalties(make):
    env = make("electrolocation/Tunnel-v0").unwrapped
    s = env.settings
    env.reset(seed=0, options={"start": [0.0, 0.0, 0.0], "half_width": 0.5})
    _, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    assert reward == pytest.approx(1.0) and not terminated and not truncated
    # heading 0.3 rad off the axis, ending 1 cm inside the margin: cos 0.3 of the progress,
    # a penalty of 1 cm / margin
    y = 0.5 - s.sensor.radius - s.clearance_margin + 0.01
    env.reset(options={"start": [0.0, y - s.speed * s.control_period * np.sin(0.3), 0.3],
                       "half_width": 0.5})
    _, reward, *_ , info = env.step(np.zeros(1, dtype=np.float32))
    expected = np.cos(0.3) - s.clearance_penalty * (1 - info["clearance"] / s.clearance_margin)
    assert info["clearance"] == pytest.approx(s.clearance_margin - 0.01)
    assert reward == pytest.approx(expected)


def test_termination_at_a_collision_the_finish_and_leaving_the_course(make):
    env = make("electrolocation/Tunnel-v0").unwrapped
    s = env.settings
    env.reset(seed=0, options={"start": [0.0, 0.5 - s.sensor.radius - 0.01, 1.2],
                               "half_width": 0.5})
    last = env._observation.copy()
    observation, reward, terminated, truncated, info = env.step(np.zeros(1, dtype=np.float32))
    assert info["collision"] and terminated and not truncated and info["clearance"] <= 0
    assert reward < -s.collision_penalty + 1
    np.testing.assert_array_equal(observation, last)  # no image inside a wall
    env.reset(options={"start": [3.99, 0.0, 0.0]})
    *_, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert terminated and info["finished"] and not info["collision"]
    env.reset(options={"start": [-0.39, 0.0, np.pi]})
    _, reward, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
    assert terminated and info["left_course"] and reward < -s.collision_penalty


def test_truncation_at_the_time_limit(make):
    env = make("electrolocation/Tunnel-v0", time_limit=1.0, control_period=0.1).unwrapped
    env.reset(seed=0, options={"start": [0.0, 0.0, 0.0]})
    flags = [env.step(np.zeros(1, dtype=np.float32))[2:4] for _ in range(10)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_render_draws_the_course_and_the_trajectory(make):
    env = make("electrolocation/Field-v0", render_mode="rgb_array")
    env.reset(seed=2)
    start = env.render()
    assert start.shape == (320, 640, 3) and start.dtype == np.uint8
    for _ in range(20):
        env.step(np.ones(1, dtype=np.float32))
    moved = env.render()
    assert (moved != start).any(axis=-1).sum() > 100
    plain = make("electrolocation/Tunnel-v0")
    plain.reset(seed=0)
    assert plain.render() is None


def test_options_are_checked_at_the_boundary(make, libraries):
    with pytest.raises(ParameterError) as error:
        FieldEnv(scale="tank", library=libraries["field"])
    assert error.value.parameter == "scale"
    with pytest.raises(ParameterError) as error:
        CorridorEnv(scale="tank")
    assert error.value.parameter == "scale"
    with pytest.raises(ParameterError, match="materials"):
        TunnelEnv(materials="copper")
    with pytest.raises(ParameterError, match="scene_options"):
        FieldEnv(scene_options={"seed": 3})
    with pytest.raises(ParameterError, match="speed"):
        TunnelEnv(speed=-1.0)
    env = TunnelEnv()
    with pytest.raises(ParameterError, match="options"):
        env.reset(options={"radius": 1.0})
    with pytest.raises(ParameterError, match="reset"):
        env.step(np.zeros(1))


def test_the_tank_tunnel_uses_the_tank_scenario(make):
    env = make("electrolocation/Tunnel-v0", scale="tank").unwrapped
    assert env.settings.scenario == "tank-tunnel-conductive"
    assert env.settings.sensor.radius == pytest.approx(0.0375)
    observation, _ = env.reset(seed=0)
    assert 0.1 <= env.course.half_width <= 0.13 and np.all(np.abs(observation) < 100)


def test_the_wfi_policy_drives_the_tunnel_to_the_finish(make):
    env = make("electrolocation/Tunnel-v0")
    policy = wfi_policy(env)
    finished = 0
    for seed in range(3):
        observation, _ = env.reset(seed=seed)
        policy.reset()
        done = False
        while not done:
            observation, _, terminated, truncated, info = env.step(policy(observation))
            done = terminated or truncated
        finished += info["finished"]
    assert finished == 3


def test_the_policy_is_the_navigators_command_over_the_limit(make):
    env = make("electrolocation/Field-v0", turn_rate_limit=2.0).unwrapped
    policy = wfi_policy(env)
    observation, _ = env.reset(seed=4)
    navigator = policy.navigator
    navigator.reset(1)
    command = navigator.step(observation[None].astype(float) * IMAGE_SCALE["1m"],
                             env.settings.control_period)
    action = policy(observation)
    assert action.shape == (1,) and action.dtype == np.float32
    assert action[0] == pytest.approx(np.clip(command[0] / 2.0, -1, 1), rel=1e-6)
    actions, state = policy.predict(np.stack([observation] * 3), episode_start=np.ones(3))
    assert actions.shape == (3, 1) and state is None
    np.testing.assert_allclose(actions[:, 0], action[0], rtol=1e-6)


def test_a_field_counts_contact_within_the_gap_its_tables_resolve(make, libraries):
    library = libraries["field"]
    env = make("electrolocation/Field-v0").unwrapped
    s = env.settings
    # the coarse library: 4 cm panels, tables down to one panel from an obstacle
    assert s.contact_distance == pytest.approx(library.clearance * 0.04)
    assert make("electrolocation/Tunnel-v0").unwrapped.settings.contact_distance == 0.0
    # start 1 cm outside the contact distance from the lower barricade (y = −0.95 m, no
    # cylinder before x = 0.4 m), heading 0.6 rad towards it: the step ends inside it
    y = -0.95 + s.sensor.radius + s.contact_distance + 0.01
    env.reset(seed=0, options={"start": [0.0, y, -0.6]})
    last = env._observation.copy()
    calls = []
    batch = env._batch
    original = batch.image
    batch.image = lambda *a, **k: calls.append(a) or original(*a, **k)
    try:
        observation, reward, terminated, _, info = env.step(np.zeros(1, dtype=np.float32))
    finally:
        batch.image = original
    assert 0.0 < info["clearance"] <= s.contact_distance
    assert info["collision"] and terminated and reward < -s.collision_penalty + 1
    assert not calls  # no image computed closer than the tables resolve
    np.testing.assert_array_equal(observation, last)
    with pytest.raises(ParameterError) as error:
        env.reset(options={"start": [0.0, -0.95 + s.sensor.radius + 0.5 * s.contact_distance,
                                     0.0]})
    assert error.value.parameter == "options['start']"
    with pytest.raises(ParameterError) as error:
        make("electrolocation/Field-v0", contact_distance=-0.01)
    assert error.value.parameter == "contact_distance"
    closer = make("electrolocation/Field-v0", contact_distance=0.0).unwrapped
    assert closer.settings.contact_distance == 0.0
