"""Benchmark: closed-loop navigation in a boundary-element scene, fast model vs direct BEM.

The loop of a built-in scene scenario (default ``field-conductive-wfi``: ``obstacle-field``, 2 cm
panels, 2.5d, 75 mm ring) with ``--trajectories`` seeded random starts, run once on the fast
scene model (:mod:`electrolocation.field.fast`, loaded from the cache or built first) and once
on the direct BEM, in one process. A vehicle-step is one image + estimate + command +
integration for one trajectory; the rates are marginal (model built or loaded, outside the
timing). Also reported: build time, cache file size, cache load time, table memory, and the
image error of the fast model against the direct BEM on the poses of the direct run. Usage::

    python benchmarks/bench_scene_world.py [--scenario field-conductive-wfi] [--trajectories 100]
        [--steps 20] [--direct-steps 2] [--bounds XMIN,YMIN,XMAX,YMAX] [--cache-dir DIR]

``--bounds`` tabulates only part of the scene (the starts are drawn inside it and the run is
kept short enough to stay there); the physics is that of the whole scene either way.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time
import warnings

import numpy as np

from electrolocation.assembly import assemble
from electrolocation.errors import AccuracyWarning
from electrolocation.field.bem import BemModel
from electrolocation.field.fast import scene_model
from electrolocation.field.fast.cache import cache_path
from electrolocation.scenario import load_scenario
from electrolocation.scene.files import load_scene


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split(","))


def _rate(loop, starts, steps: int) -> tuple[float, object]:
    start = time.perf_counter()
    result = loop.simulate(starts, steps * loop.control_period, record_images=False)
    return len(starts) * steps / (time.perf_counter() - start), result


def main() -> None:
    """Run the benchmark and print its table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="field-conductive-wfi")
    parser.add_argument("--trajectories", type=int, default=100)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--direct-steps", type=int, default=2)
    parser.add_argument("--bounds", type=_floats, default=None)
    parser.add_argument("--cache-dir", default=None)
    parser.add_argument("--start-x", type=float, default=0.0, help="x of the starts (m)")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()

    scenario = load_scenario(args.scenario)
    env = scenario.environment
    # the estimator and controller are designed on the analytic design environment: assemble
    # on it (cheap), then run the same navigation objects in the scene
    design_env = scenario.estimator.design
    assembly = assemble(scenario.model_copy(update={"environment": design_env}))
    sensor = assembly.sensor
    scene = load_scene(env.scene, roles=env.roles)
    options = dict(dimension=env.dimension, panel_size=env.panel_size, depth=env.depth,
                   bounds=args.bounds, cache_dir=args.cache_dir)
    start = time.perf_counter()
    first_model = scene_model(scene, sensor, progress=True, **options)
    first = time.perf_counter() - start
    built = first_model.direct_built
    start = time.perf_counter()
    fast = scene_model(scene, sensor, **options)  # from the cache
    load = time.perf_counter() - start
    path = cache_path(fast.key, args.cache_dir)
    start = time.perf_counter()
    # the reference: the build's direct model if this process built the table, else a new one
    # in double precision (the fast model's own fallback, first_model.direct, would be single)
    direct = first_model.direct if built else BemModel(
        scene, dimension=env.dimension, panel_size=env.panel_size, depth=env.depth)
    direct_setup = time.perf_counter() - start

    rng = np.random.default_rng(args.seed)
    starts = np.stack([
        np.full(args.trajectories, args.start_x),
        rng.uniform(-0.3, 0.3, args.trajectories),
        rng.uniform(-0.3, 0.3, args.trajectories),
    ], axis=-1)
    fast_loop = dataclasses.replace(assembly.loop, model=fast)
    direct_loop = dataclasses.replace(assembly.loop, model=direct)
    fast_loop.simulate(starts[:4], 2 * fast_loop.control_period)  # compile outside the timing
    rates = [_rate(fast_loop, starts, args.steps)[0] for _ in range(3)]
    fast_rate = float(np.median(rates))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        direct_rate, result = _rate(direct_loop, starts, args.direct_steps)
        poses = result.poses.reshape(-1, 3)
        reference = direct.image(sensor, poses)
    served = fast.resolved(poses)
    fast_served = fast.resolved(_rate(fast_loop, starts, args.steps)[1].poses).mean()
    images = fast.image(sensor, poses)
    p2p = reference.max(axis=-1) - reference.min(axis=-1)
    error = np.abs(images - reference).max(axis=-1) / p2p
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; load average {os.getloadavg()[0]:.1f} at the end")
    print(f"scenario {args.scenario}: scene {scene.name!r}, {env.dimension}, panels "
          f"{env.panel_size:g} m, sensor R = {sensor.radius:g} m, region "
          f"{np.round(fast.table.tree.bounds, 3).tolist()} m")
    print("| quantity | value |\n|---|---|")
    print(f"| {'build' if built else 'first call (cached)'} | {first:.1f} s "
          f"({fast.table.solves} direct poses, {len(fast.table.leaf_lo)} cells, "
          f"{len(fast.table.node_values)} nodes) |")
    print(f"| cache file | {path.stat().st_size / 1e6:.2f} MB |")
    print(f"| cache load | {load:.3f} s |")
    setup = f"set-up {direct_setup:.1f} s" if not built else "kept from the build"
    print(f"| table memory | {fast.nbytes / 1e6:.2f} MB (direct model {direct.nbytes / 1e6:.0f}"
          f" MB, {setup}) |")
    print(f"| fast, {args.trajectories} trajectories x {args.steps} steps | "
          f"{fast_rate:,.0f} vehicle-steps/s ({fast_served:.0%} of the poses from the table) |")
    print(f"| direct BEM, {args.trajectories} trajectories x {args.direct_steps} steps | "
          f"{direct_rate:,.1f} vehicle-steps/s |")
    print(f"| ratio | {fast_rate / direct_rate:,.0f}x |")
    print(f"| fast vs direct on the {len(poses)} poses of the direct run "
          f"({served.mean():.0%} served by the table) | max {error.max():.2e}, RMS "
          f"{np.sqrt(np.mean(error ** 2)):.2e} of p2p |")


if __name__ == "__main__":
    main()
