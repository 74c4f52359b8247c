"""Train a PPO policy (stable-baselines3) on an electrolocation environment, then compare it
with the WFI navigator on the same seeded episodes.

Needs the ``rl`` extra (``pip install -e '.[rl]'``; install torch's CPU wheel first where a GPU
build is not wanted). One scene library is built and shared by all training copies (the first
minutes of a Field-v0 run); ``--library-pickle`` keeps it in a file for the next run. Usage::

    python examples/train_ppo.py [--env electrolocation/Field-v0] [--minutes 10]
        [--timesteps 1000000] [--n-envs 8] [--eval-episodes 20] [--out ppo-field.zip]

The success rate is the fraction of evaluation episodes (``reset(seed=10_000 + k)``: fields and
starts the training never drew from those seeds) that reach the finish line without a collision.
"""

from __future__ import annotations

import argparse
import os
import pickle
import time
import warnings

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import DummyVecEnv

import electrolocation  # noqa: F401  (registers the environments)
from electrolocation.envs import scene_library, wfi_policy
from electrolocation.errors import AccuracyWarning


class _WallClock(BaseCallback):
    """Stop training after a wall-clock budget."""

    def __init__(self, seconds: float) -> None:
        super().__init__()
        self.seconds = seconds
        self.start = time.perf_counter()

    def _on_step(self) -> bool:
        return time.perf_counter() - self.start < self.seconds


def evaluate(env, policy, episodes: int, *, reset_policy=None, fields: int = 0) -> dict:
    """Success rate (finished), collisions and mean return over seeded episodes.

    With ``fields``, episode ``k`` runs on the field of generator seed ``k % fields``: the fields
    of ``electrolocation evaluate --seed 0 --fields N`` (its starts are drawn by the env).
    """
    finished = collided = 0
    returns = []
    for k in range(episodes):
        options = {"scene_seed": k % fields} if fields else None
        observation, _ = env.reset(seed=10_000 + k, options=options)
        if reset_policy is not None:
            reset_policy()
        total, done = 0.0, False
        while not done:
            action, _ = policy.predict(observation, deterministic=True)
            observation, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        finished += bool(info["finished"])
        collided += bool(info["collision"])
        returns.append(total)
    return {"success": finished / episodes, "collision": collided / episodes,
            "return": float(np.mean(returns))}


def _clutter_policy(env, materials: str):
    """The evaluation's ``clutter`` navigator (the field scenario with its course governor)."""
    from electrolocation.assembly import assemble
    from electrolocation.envs.policies import NavigatorPolicy
    from electrolocation.jobs.evaluation import navigator_scenario

    scenario = navigator_scenario(materials, "clutter")
    design = scenario.model_copy(update={"environment": scenario.estimator.design})
    return NavigatorPolicy.for_env(env, assemble(design).navigator)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="electrolocation/Field-v0")
    parser.add_argument("--materials", default="conductive")
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--timesteps", type=int, default=1_000_000)
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--eval-fields", type=int, default=0,
                        help="evaluate on the fields of seeds 0 … N-1 (electrolocation "
                             "evaluate's), one episode each in turn (default: fields drawn "
                             "from the episode seeds)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None)
    parser.add_argument("--library-pickle", default=None)
    args = parser.parse_args()
    warnings.simplefilter("ignore", AccuracyWarning)

    options = {"materials": args.materials}
    course = args.env.split("/")[1].split("-")[0].lower()
    if course in ("field", "corridor"):
        library = None
        if args.library_pickle and os.path.exists(args.library_pickle):
            with open(args.library_pickle, "rb") as file:
                library = pickle.load(file)
        if library is None:
            library = scene_library(course)
        options["library"] = library
    start = time.perf_counter()
    train = DummyVecEnv([lambda: gym.make(args.env, **options)] * args.n_envs)
    train.seed(args.seed)
    model = PPO("MlpPolicy", train, n_steps=256, batch_size=256, learning_rate=3e-4,
                gamma=0.99, seed=args.seed, device="cpu", verbose=0)
    model.learn(total_timesteps=args.timesteps, callback=_WallClock(60 * args.minutes))
    trained = time.perf_counter() - start
    if args.library_pickle and "library" in options and not os.path.exists(args.library_pickle):
        with open(args.library_pickle, "wb") as file:
            pickle.dump(options["library"], file)
    if args.out:
        model.save(args.out)

    env = gym.make(args.env, **options)
    wfi = wfi_policy(env)
    clutter = _clutter_policy(env, args.materials) if course in ("field", "corridor") else None
    fields = args.eval_fields
    rows = [("WFI navigator (scenario's)", evaluate(env, wfi, args.eval_episodes,
                                                    reset_policy=wfi.reset, fields=fields))]
    if clutter is not None:
        rows.append(("clutter navigator (WFI + course governor)",
                     evaluate(env, clutter, args.eval_episodes, reset_policy=clutter.reset,
                              fields=fields)))
    rows.append((f"PPO, {model.num_timesteps:,} steps in {trained / 60:.1f} min",
                 evaluate(env, model, args.eval_episodes, fields=fields)))
    where = (f"fields of seeds 0-{fields - 1}" if fields
             else f"seeds 10000-{10_000 + args.eval_episodes - 1}")
    print(f"{args.env}, {args.materials}: {args.eval_episodes} evaluation episodes "
          f"({where}), {os.cpu_count()} cores\n")
    print("| policy | success | collision | mean return |\n|---|---|---|---|")
    for name, r in rows:
        print(f"| {name} | {r['success']:.0%} | {r['collision']:.0%} | {r['return']:.1f} |")


if __name__ == "__main__":
    main()
