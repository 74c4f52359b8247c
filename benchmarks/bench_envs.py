"""Benchmark: steps per second of ``electrolocation/Field-v0``, single and vectorised.

One :class:`~electrolocation.field.fast.superposed.SceneLibrary` (the ``field-*`` scenarios'
settings) is built and warmed up first — the frame's strip and every cylinder kind the fields
draw — outside the timing, and so are the first resets and numba's compilation. Then, for the
single environment (``gymnasium.make``) and the native vector environment of ``--num-envs``
copies (``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``), the median over
``--repeats`` runs of the environment steps per second, autoresets included (a new random field
per reset), counting only the time inside ``step`` (the policy's time is not counted). The
actions come from ``--policy``: ``wfi`` (the ``field-conductive-wfi`` WFI navigator, batched:
episodes mostly end at the finish line), ``random`` (uniform actions: mostly collisions) or
``straight`` (zero turn rate). ``--scene-seeds N`` draws the fields from N fixed seeds (their
scenes kept: no drawing at a reset) instead of a fresh field per reset. ``--contact-distance D``
overrides the environments' contact distance (m; default: one panel, the gap the tables resolve;
0 lets vehicles touch, and the poses within a panel are solved by the direct BEM). Usage::

    python benchmarks/bench_envs.py [--num-envs 64] [--steps 300] [--single-steps 2000]
        [--repeats 3] [--policy wfi] [--scene-seeds 0] [--materials conductive]
        [--contact-distance D]
"""

from __future__ import annotations

import argparse
import os
import pickle
import platform
import time
import warnings

import gymnasium as gym
import numpy as np

import electrolocation  # noqa: F401  (registers the environments)
from electrolocation.envs import IMAGE_SCALE, scene_library
from electrolocation.envs.policies import scenario_navigator
from electrolocation.errors import AccuracyWarning


def _policy(kind: str, count: int, materials: str, limit: float, dt: float, seed: int):
    rng = np.random.default_rng(seed)
    if kind == "random":
        return lambda obs: rng.uniform(-1, 1, (count, 1)).astype(np.float32)
    if kind == "straight":
        return lambda obs: np.zeros((count, 1), dtype=np.float32)
    navigator = scenario_navigator(f"field-{materials}")  # memoryless: one for all rows
    navigator.reset(count)

    def act(obs):
        images = np.asarray(obs, dtype=float).reshape(count, -1)[:, :16] * IMAGE_SCALE["1m"]
        return (navigator.step(images, dt) / limit).astype(np.float32).reshape(count, 1)

    return act


def _run(env, act, steps: int, count: int, obs) -> tuple[float, object, np.ndarray]:
    """Steps per second inside ``step`` and how the episodes ended."""
    spent = 0.0
    ends = np.zeros(4)
    for _ in range(steps):
        action = act(obs)
        if count == 1:
            action = action[0]
        start = time.perf_counter()
        obs, _, terminated, truncated, info = env.step(action)
        spent += time.perf_counter() - start
        done = np.atleast_1d(np.logical_or(terminated, truncated))
        ends += [np.sum(np.atleast_1d(info["collision"]) & done),
                 np.sum(np.atleast_1d(info["finished"]) & done),
                 np.sum(np.atleast_1d(info["left_course"]) & done),
                 np.sum(np.atleast_1d(truncated))]
        if count == 1 and done[0]:
            obs, _ = env.reset()
    return steps * count / spent, obs, ends


def main() -> None:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, default=64)
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--single-steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--policy", choices=("wfi", "random", "straight"), default="wfi")
    parser.add_argument("--scene-seeds", type=int, default=0)
    parser.add_argument("--materials", default="conductive")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--contact-distance", type=float, default=None)
    parser.add_argument("--library-pickle", default=None,
                        help="a pickled SceneLibrary to use (and write, if missing)")
    args = parser.parse_args()
    warnings.simplefilter("ignore", AccuracyWarning)

    start = time.perf_counter()
    library = None
    if args.library_pickle and os.path.exists(args.library_pickle):
        with open(args.library_pickle, "rb") as file:
            library = pickle.load(file)
    if library is None:
        library = scene_library("field")
    options = {"library": library, "materials": args.materials}
    if args.scene_seeds:
        options["scene_seeds"] = range(1000, 1000 + args.scene_seeds)
    if args.contact_distance is not None:
        options["contact_distance"] = args.contact_distance
    n = args.num_envs
    envs = gym.make_vec("electrolocation/Field-v0", num_envs=n,
                        vectorization_mode="vector_entry_point", **options)
    settings = envs.unwrapped.settings
    act = _policy(args.policy, n, args.materials, settings.turn_rate_limit,
                  settings.control_period, args.seed)
    obs, _ = envs.reset(seed=args.seed)
    _, obs, _ = _run(envs, act, 100, n, obs)  # warm-up: kinds, compilation, first resets
    warm = time.perf_counter() - start
    if args.library_pickle and not os.path.exists(args.library_pickle):
        with open(args.library_pickle, "wb") as file:
            pickle.dump(library, file)
    vector, ends = [], np.zeros(4)
    for _ in range(args.repeats):
        rate, obs, e = _run(envs, act, args.steps, n, obs)
        vector.append(rate)
        ends += e

    env = gym.make("electrolocation/Field-v0", **options)
    single_act = _policy(args.policy, 1, args.materials, settings.turn_rate_limit,
                         settings.control_period, args.seed)
    obs1, _ = env.reset(seed=args.seed)
    _, obs1, _ = _run(env, single_act, 50, 1, obs1[None])
    single, single_ends = [], np.zeros(4)
    for _ in range(args.repeats):
        rate, obs1, e = _run(env, single_act, args.single_steps, 1, obs1)
        single.append(rate)
        single_ends += e

    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.processor() or '?'}"
          f", Python {platform.python_version()}; load average {os.getloadavg()[0]:.1f} at the "
          f"end; NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', 'unset')}")
    print(f"Field-v0, {args.materials}, policy {args.policy}, "
          f"{'fresh field per reset' if not args.scene_seeds else f'{args.scene_seeds} seeds'}; "
          f"contact distance {settings.contact_distance:g} m; "
          f"library {library.kinds} kinds, built and warmed up in {warm:.0f} s (not counted)\n")
    print("| environment | steps/s (median) | runs | episodes ended: collision / finish / "
          "left / time |\n|---|---|---|---|")
    print(f"| single (gymnasium.make) | {np.median(single):,.0f} | "
          f"{', '.join(f'{r:,.0f}' for r in single)} | "
          f"{' / '.join(str(int(v)) for v in single_ends)} |")
    print(f"| vector, {n} copies (make_vec, vector_entry_point) | {np.median(vector):,.0f} | "
          f"{', '.join(f'{r:,.0f}' for r in vector)} | "
          f"{' / '.join(str(int(v)) for v in ends)} |")


if __name__ == "__main__":
    main()
