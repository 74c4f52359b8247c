"""Benchmark: random fields on the superposed model, side by side with the direct BEM.

For ``--fields`` seeded random 1 m fields (``scene generate field --radius-step 0.01``, one
material case), in one process and one :class:`~electrolocation.field.fast.superposed.
SceneLibrary`: the set-up time of each field's model (the first fields build the frame's strip
and new cylinder kinds, later ones reuse them), the closed-loop rate of the ``field-*``
scenario's navigator with ``--trajectories`` seeded starts on the superposed model and on the
direct BEM of the same field, and the image error of the superposed model against the direct
BEM on seeded random poses (mean-free, as the navigators that use it read it; and whole).
A vehicle-step is one image + estimate + command + integration for one trajectory. Usage::

    python benchmarks/bench_superposed.py [--fields 5] [--materials conductive]
        [--trajectories 100] [--steps 20] [--direct-steps 2] [--poses 200]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from electrolocation.assembly import assemble
from electrolocation.errors import AccuracyWarning
from electrolocation.field.bem import BemModel
from electrolocation.field.fast.superposed import SceneLibrary, SuperposedSceneModel
from electrolocation.scenario import load_scenario
from electrolocation.scene.files import load_scene
from electrolocation.scene.generate import generate_scene


def _rate(loop, starts, steps: int) -> float:
    start = time.perf_counter()
    loop.simulate(starts, steps * loop.control_period, record_images=False)
    return len(starts) * steps / (time.perf_counter() - start)


def _free_poses(model, count: int, rng, radius: float) -> np.ndarray:
    out = []
    while len(out) < count:
        p = [rng.uniform(-0.3, 4.3), rng.uniform(-0.9, 0.9), rng.uniform(-np.pi, np.pi)]
        if model.clearance(np.array(p), radius) >= 0.02:  # one panel, as the fast model
            out.append(p)
    return np.array(out)


def main() -> None:
    """Run the benchmark and print its tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fields", type=int, default=5)
    parser.add_argument("--materials", default="conductive")
    parser.add_argument("--trajectories", type=int, default=100)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--direct-steps", type=int, default=2)
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    scenario = load_scenario(f"field-{args.materials}")
    assembly = assemble(scenario.model_copy(update={"environment": scenario.estimator.design}))
    sensor, env = assembly.sensor, scenario.environment
    bem = {"dimension": env.dimension, "panel_size": env.panel_size, "depth": env.depth}
    rng = np.random.default_rng(args.seed)
    starts = np.stack([np.zeros(args.trajectories), rng.uniform(-0.3, 0.3, args.trajectories),
                       rng.uniform(-0.3, 0.3, args.trajectories)], axis=-1)
    library = None
    rows, errors = [], []
    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        for seed in range(args.seed, args.seed + args.fields):
            drawn = generate_scene("field", seed=seed, materials=args.materials,
                                   radius_step=0.01)
            path = Path(folder) / f"field-{seed}.toml"
            path.write_text(drawn.toml(), encoding="utf-8")
            scene = load_scene(path)
            if library is None:
                library = SceneLibrary(sensor, bem, scene_size=scene.size,
                                       reach=2.0 * scene.size)
            kinds = library.kinds
            start = time.perf_counter()
            model = SuperposedSceneModel.from_scene(scene, library)
            setup = time.perf_counter() - start
            start = time.perf_counter()
            direct = BemModel(scene, scene_size=scene.size, **bem)
            direct_setup = time.perf_counter() - start
            loop = dataclasses.replace(assembly.loop, model=model)
            loop.simulate(starts[:4], 2 * loop.control_period)  # compile outside the timing
            rate = float(np.median([_rate(loop, starts, args.steps) for _ in range(3)]))
            direct_rate = _rate(dataclasses.replace(assembly.loop, model=direct), starts,
                                args.direct_steps)
            poses = _free_poses(model, args.poses, np.random.default_rng(seed), sensor.radius)
            got, reference = model.image(sensor, poses), direct.image(sensor, poses)
            errors.append((got, reference))
            rows.append((seed, drawn.count, library.kinds - kinds, setup, direct_setup, rate,
                         direct_rate))
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; load average {os.getloadavg()[0]:.1f} at the end")
    print(f"random 1 m fields, {args.materials}, radius step 0.01 m; {env.dimension}, panels "
          f"{env.panel_size:g} m, sensor R = {sensor.radius:g} m; {args.trajectories} "
          f"trajectories x {args.steps} steps (superposed, median of 3) and x "
          f"{args.direct_steps} (direct)\n")
    print("| seed | cylinders | new kinds | set-up (s) | direct set-up (s) | superposed "
          "(vehicle-steps/s) | direct | ratio |\n|---|---|---|---|---|---|---|---|")
    for seed, count, new, setup, dsetup, rate, drate in rows:
        print(f"| {seed} | {count} | {new} | {setup:.1f} | {dsetup:.1f} | {rate:,.0f} | "
              f"{drate:,.1f} | {rate / drate:,.0f}x |")
    got = np.concatenate([g for g, _ in errors])
    ref = np.concatenate([r for _, r in errors])
    p2p = np.ptp(ref, axis=1)
    free = np.abs((got - got.mean(1, keepdims=True)) - (ref - ref.mean(1, keepdims=True)))
    whole = np.abs(got - ref)
    print(f"\nimages on {len(ref)} random poses >= 1 panel from the obstacles "
          f"({args.poses} per field), against the direct BEM:\n")
    print("| error | max | 95th percentile | median |\n|---|---|---|---|")
    for label, err in (("mean-free, µV", free.max(1) * 1e6), ("whole, µV", whole.max(1) * 1e6),
                       ("mean-free / the pose's p2p", free.max(1) / p2p),
                       ("mean-free / largest p2p of the field's poses", free.max(1)
                        / np.repeat([np.ptp(r, axis=1).max() for _, r in errors], args.poses))):
        print(f"| {label} | {err.max():.3g} | {np.percentile(err, 95):.3g} | "
              f"{np.median(err):.3g} |")


if __name__ == "__main__":
    main()
