"""Benchmark: batched closed-loop navigation in the analytic tunnel.

1,000 trajectories × 1,500 control steps (issue #3) of the built-in ``tunnel`` scenario's loop
(0.30 m conducting tunnel, series tolerance 1e-6, designed estimator, U = 0.15 m/s, 20 Hz),
from seeded random initial conditions. A vehicle-step is one image + estimate + command +
integration for one trajectory. Usage::

    python benchmarks/bench_navigation.py [--trajectories 1000] [--steps 1500] [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from electrolocation.assembly import assemble
from electrolocation.scenario import load_scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectories", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()

    scenario = load_scenario("tunnel")
    assembly = assemble(scenario)
    loop = assembly.loop
    rng = np.random.default_rng(args.seed)
    reach = 0.15 - assembly.sensor.radius - 0.02
    starts = np.stack([
        np.zeros(args.trajectories),
        rng.uniform(-reach, reach, args.trajectories),
        rng.uniform(-0.4, 0.4, args.trajectories),
    ], axis=-1)
    duration = args.steps * loop.control_period
    loop.simulate(starts[:4], 2 * loop.control_period)  # compile outside the timing
    times, result = [], None
    for _ in range(args.repeats):
        start = time.perf_counter()
        result = loop.simulate(starts, duration, record_images=False)
        times.append(time.perf_counter() - start)
    median = float(np.median(times))
    vehicle_steps = args.trajectories * args.steps
    collided = int(result.collided.sum())
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
          f"{platform.python_version()}")
    print(f"{args.trajectories} trajectories x {args.steps} steps, {args.repeats} repeats")
    print(f"median {median:.2f} s -> {vehicle_steps / median:,.0f} vehicle-steps/s "
          f"(best {vehicle_steps / min(times):,.0f}); collisions: {collided}")


if __name__ == "__main__":
    main()
