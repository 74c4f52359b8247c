"""stable-baselines3's PPO trains on the environments (runs when the ``rl`` extra is there)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("gymnasium")
sb3 = pytest.importorskip("stable_baselines3")
torch = pytest.importorskip("torch")

from stable_baselines3.common.env_checker import check_env  # noqa: E402


def test_ppo_learns_a_few_hundred_steps_on_the_tunnel(make):
    env = make("electrolocation/Tunnel-v0", time_limit=4.0)
    check_env(env.unwrapped, warn=False)
    torch.manual_seed(0)
    model = sb3.PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=2, seed=0,
                    device="cpu", verbose=0)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(total_timesteps=384)
    assert model.num_timesteps >= 384
    changed = [not torch.equal(a, b) for a, b in zip(before, model.policy.parameters(),
                                                      strict=True)]
    assert any(changed)
    observation, _ = env.reset(seed=0)
    action, _ = model.predict(observation, deterministic=True)
    assert action.shape == (1,) and np.all(np.abs(action) <= 1.0)


def test_ppo_steps_the_field(make):
    env = make("electrolocation/Field-v0", time_limit=2.0)
    model = sb3.PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0,
                    device="cpu", verbose=0)
    model.learn(total_timesteps=128)
    assert model.num_timesteps >= 128
