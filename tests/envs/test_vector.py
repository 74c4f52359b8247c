"""The native vector environments equal the single environments stepped in turn."""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.vector import AutoresetMode  # noqa: E402

from electrolocation.envs import FieldVectorEnv, TunnelVectorEnv  # noqa: E402
from electrolocation.envs.field import CorridorVectorEnv  # noqa: E402

VECTORS = {"electrolocation/Tunnel-v0": TunnelVectorEnv,
           "electrolocation/Corridor-v0": CorridorVectorEnv,
           "electrolocation/Field-v0": FieldVectorEnv}


@pytest.mark.parametrize("env_id", list(VECTORS))
def test_make_vec_gives_the_native_vector_environment(make, env_id):
    envs = make(env_id, vector=2)
    assert type(envs) is VECTORS[env_id]
    assert envs.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert envs.observation_space.shape == (2, 16) and envs.action_space.shape == (2, 1)
    envs.close()


@pytest.mark.parametrize("env_id", list(VECTORS))
def test_the_vector_environment_equals_the_single_ones_in_turn(make, env_id, rng):
    count, steps = 3, 45
    options = {"noise": 1e-6, "time_limit": 0.6}  # 12 steps: every copy autoresets
    envs = make(env_id, vector=count, **options)
    singles = [make(env_id, **options) for _ in range(count)]
    observations, info = envs.reset(seed=11)
    ended = np.zeros(count, dtype=bool)
    for i, env in enumerate(singles):
        single, single_info = env.reset(seed=11 + i)
        np.testing.assert_array_equal(observations[i], single)
        assert info["scene_seed"][i] == single_info["scene_seed"]
    resets = 0
    for _ in range(steps):
        actions = rng.uniform(-1, 1, (count, 1)).astype(np.float32)
        observations, rewards, terminated, truncated, info = envs.step(actions)
        for i, env in enumerate(singles):
            if ended[i]:  # next-step autoreset: the action is ignored, the episode starts
                single, single_info = env.reset()
                reward, term, trunc = 0.0, False, False
                resets += 1
            else:
                single, reward, term, trunc, single_info = env.step(actions[i])
            scale = max(1.0, float(np.abs(single).max()))
            np.testing.assert_allclose(observations[i], single, rtol=0, atol=1e-5 * scale)
            assert rewards[i] == pytest.approx(reward, rel=1e-9, abs=1e-9)
            assert (terminated[i], truncated[i]) == (term, trunc)
            np.testing.assert_allclose(info["pose"][i], single_info["pose"], atol=1e-12)
            for key in ("collision", "finished", "left_course", "scene_seed", "steps"):
                assert info[key][i] == single_info[key], key
            ended[i] = term or trunc
    assert resets >= count


def test_a_masked_reset_resets_only_those_copies(make):
    envs = make("electrolocation/Tunnel-v0", vector=3)
    envs.reset(seed=1)
    for _ in range(3):
        envs.step(np.zeros((3, 1), dtype=np.float32))
    moved, _ = envs.step(np.zeros((3, 1), dtype=np.float32))[:2]
    again, info = envs.reset(seed=[None, 2, None],
                             options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(again[[0, 2]], moved[[0, 2]])
    assert info["steps"].tolist() == [4, 0, 4]


def test_the_vector_environment_renders_every_copy(make):
    envs = make("electrolocation/Tunnel-v0", vector=2, render_mode="rgb_array")
    envs.reset(seed=0)
    envs.step(np.ones((2, 1), dtype=np.float32))
    frames = envs.render()
    assert len(frames) == 2 and all(f.shape == (320, 640, 3) for f in frames)
