"""Benchmark: random fields on the superposed model, side by side with the direct BEM.

For ``--fields`` seeded random fields of one material case — 1 m scale
(``scene generate field --radius-step 0.01``, the ``field-*`` scenarios) or, with
``--scale tank``, the tank scale (``scene generate field --scale tank``: 15 cm cylinders
between two barricade plates in the glass tank, the ``tank-field-*`` scenarios) — in one
process and one :class:`~electrolocation.field.fast.superposed.SceneLibrary`: the set-up time
of each field's model (the first field builds the frame's table — a strip for straight
barricades, the tank's plane table, or its load from the disk cache — and new cylinder kinds,
later ones reuse them), the closed-loop rate of the scenario's navigator with
``--trajectories`` seeded starts on the superposed model and on the direct BEM of the same
field, and the image error of the superposed model against the direct BEM on seeded random
poses of the course's water with the sensor disc at least one panel from every obstacle
(mean-free, as the navigators that use it read it; and whole). A vehicle-step is one image +
estimate + command + integration for one trajectory. ``--cache-dir`` names the disk cache of
the tank's frame table (default: the fast model's). Usage::

    python benchmarks/bench_superposed.py [--scale 1m|tank] [--fields 5]
        [--materials conductive] [--trajectories 100] [--steps 20] [--direct-steps 2]
        [--poses 200] [--cache-dir DIR]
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
from electrolocation.field.fast.superposed import PlaneTable, SceneLibrary, SuperposedSceneModel
from electrolocation.scenario import load_scenario
from electrolocation.scene.files import load_scene
from electrolocation.scene.generate import generate_scene


def _rate(loop, starts, steps: int) -> float:
    start = time.perf_counter()
    loop.simulate(starts, steps * loop.control_period, record_images=False)
    return len(starts) * steps / (time.perf_counter() - start)


#: Per scale: the scenario family, the generator's radius step, the starts' x and lateral
#: spread (m), and the water the error poses are drawn in, (xmin, ymin, xmax, ymax), m.
_SCALES = {
    "1m": ("field", 0.01, 0.0, 0.3, (-0.3, -0.9, 4.3, 0.9)),
    "tank": ("tank-field", None, -0.5, 0.15, (-0.6, -0.47, 0.6, 0.47)),
}


def _free_poses(model, count: int, rng, radius: float, water, gap: float) -> np.ndarray:
    out = []
    while len(out) < count:
        p = [rng.uniform(water[0], water[2]), rng.uniform(water[1], water[3]),
             rng.uniform(-np.pi, np.pi)]
        if model.clearance(np.array(p), radius) >= gap:  # one panel, as the fast model
            out.append(p)
    return np.array(out)


def main() -> None:
    """Run the benchmark and print its tables."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", choices=sorted(_SCALES), default="1m")
    parser.add_argument("--fields", type=int, default=5)
    parser.add_argument("--materials", default="conductive")
    parser.add_argument("--trajectories", type=int, default=100)
    parser.add_argument("--steps", type=int, default=20)
    parser.add_argument("--direct-steps", type=int, default=2)
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cache-dir", default=None)
    args = parser.parse_args()

    family, radius_step, start_x, spread, water = _SCALES[args.scale]
    scenario = load_scenario(f"{family}-{args.materials}")
    assembly = assemble(scenario.model_copy(update={"environment": scenario.estimator.design}))
    sensor, env = assembly.sensor, scenario.environment
    bem = {"dimension": env.dimension, "panel_size": env.panel_size, "depth": env.depth}
    rng = np.random.default_rng(args.seed)
    starts = np.stack([np.full(args.trajectories, start_x),
                       rng.uniform(-spread, spread, args.trajectories),
                       rng.uniform(-0.3, 0.3, args.trajectories)], axis=-1)
    library = None
    rows, errors, served = [], [], []
    with tempfile.TemporaryDirectory() as folder, warnings.catch_warnings():
        warnings.simplefilter("ignore", AccuracyWarning)
        for seed in range(args.seed, args.seed + args.fields):
            drawn = generate_scene("field", seed=seed, scale=args.scale,
                                   materials=args.materials, radius_step=radius_step)
            path = Path(folder) / f"field-{seed}.toml"
            path.write_text(drawn.toml(), encoding="utf-8")
            scene = load_scene(path)
            if library is None:
                library = SceneLibrary(sensor, bem, scene_size=scene.size,
                                       reach=2.0 * scene.size, cache_dir=args.cache_dir)
            kinds, solves = library.kinds, library.solves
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
            poses = _free_poses(model, args.poses, np.random.default_rng(seed), sensor.radius,
                                water, env.panel_size)
            got, reference = model.image(sensor, poses), direct.image(sensor, poses)
            errors.append((got, reference))
            served.append(model._strip.covers(poses[:, 1], poses[:, 0]))
            rows.append((seed, drawn.count, library.kinds - kinds, library.solves - solves,
                         setup, direct_setup, rate, direct_rate))
    table = model._strip
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}; load average {os.getloadavg()[0]:.1f} at the end")
    what = ("plane table (fast model of the frame alone over "
            f"{[round(v, 4) for v in table.region]} m, "
            + ("built here" if table.solves else "loaded from the disk cache") + ")"
            if isinstance(table, PlaneTable) else "strip table")
    print(f"random {args.scale} fields, {args.materials}, radius step {radius_step} m; "
          f"{env.dimension}, panels {env.panel_size:g} m, sensor R = {sensor.radius:g} m; frame: "
          f"{what}; {args.trajectories} trajectories x {args.steps} steps (superposed, median "
          f"of 3) and x {args.direct_steps} (direct)\n")
    print("| seed | cylinders | new kinds | direct poses solved for tables | set-up (s) | "
          "direct set-up (s) | superposed (vehicle-steps/s) | direct | ratio |\n"
          "|---|---|---|---|---|---|---|---|---|")
    for seed, count, new, solved, setup, dsetup, rate, drate in rows:
        print(f"| {seed} | {count} | {new} | {solved:,} | {setup:.1f} | {dsetup:.1f} | "
              f"{rate:,.0f} | {drate:,.1f} | {rate / drate:,.0f}x |")
    print(f"\ncylinders beyond the reach ({library.reach:.3g} m) left out: each below "
          f"{float(np.max(model._far, initial=0.0)) * sensor.current * 1e6:.2g} µV at "
          f"{sensor.current * 1e3:g} mA (last field: {model.far_bound * sensor.current * 1e6:.2g}"
          " µV for all its cylinders)")
    got = np.concatenate([g for g, _ in errors])
    ref = np.concatenate([r for _, r in errors])
    p2p = np.ptp(ref, axis=1)
    free = np.abs((got - got.mean(1, keepdims=True)) - (ref - ref.mean(1, keepdims=True)))
    whole = np.abs(got - ref)
    print(f"\nimages on {len(ref)} random poses >= 1 panel from the obstacles "
          f"({args.poses} per field; {np.concatenate(served).mean():.1%} from the frame's table, "
          "the rest from the frame's direct BEM), against the direct BEM:\n")
    largest = np.repeat([np.ptp(r, axis=1).max() for _, r in errors], args.poses)
    print("| error | max | 95th percentile | median |\n|---|---|---|---|")
    for label, err in (("mean-free, µV", free.max(1) * 1e6), ("whole, µV", whole.max(1) * 1e6),
                       ("mean-free / the pose's p2p", free.max(1) / p2p),
                       ("mean-free / largest p2p of the field's poses", free.max(1) / largest),
                       ("whole / largest p2p of the field's poses", whole.max(1) / largest)):
        print(f"| {label} | {err.max():.3g} | {np.percentile(err, 95):.3g} | "
              f"{np.median(err):.3g} |")


if __name__ == "__main__":
    main()
