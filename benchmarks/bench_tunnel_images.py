"""Benchmark: analytic tunnel images for 10,000 random poses.

Setup (issue #2): m = 16 receptors, half-width a = 0.15 m, the whole sensor at least 1 cm from
the walls, |θ| ≤ 45°, relative truncation tolerance 1e-6.

Reports the median throughput of the compiled kernel (numba, all cores) over repeated runs and
the throughput of a plain per-pose Python loop over the *same* formula: the identical kernel
source run by the interpreter (``NUMBA_DISABLE_JIT=1``, in a subprocess) one pose at a time, on
a subset of the poses. Usage::

    python benchmarks/bench_tunnel_images.py [--poses 10000] [--repeats 15] [--loop-poses 200]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time

import numpy as np


def make_poses(count: int, seed: int):
    from electrolocation import Pose, RingSensor

    sensor = RingSensor()
    rng = np.random.default_rng(seed)
    reach = 0.15 - sensor.radius - 0.01
    lateral = rng.uniform(-reach, reach, count)
    heading = rng.uniform(-np.pi / 4, np.pi / 4, count)
    return sensor, Pose(np.zeros(count), lateral, heading)


def loop_rate(count: int, seed: int) -> dict:
    """Per-pose Python loop; run with NUMBA_DISABLE_JIT=1 so the kernel is interpreted."""
    from electrolocation.field import Tunnel

    sensor, poses = make_poses(count, seed)
    model = Tunnel(0.15, rtol=1e-6)
    start = time.perf_counter()
    for i in range(count):
        model.image(sensor, poses[i])
    elapsed = time.perf_counter() - start
    return {"poses": count, "seconds": elapsed, "poses_per_second": count / elapsed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--loop-poses", type=int, default=200)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--loop-only", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.loop_only:
        print(json.dumps(loop_rate(args.loop_poses, args.seed)))
        return

    import numba

    from electrolocation.field import Tunnel

    sensor, poses = make_poses(args.poses, args.seed)
    model = Tunnel(0.15, rtol=1e-6)
    model.image(sensor, poses[:8])  # compile (or load the cache) outside the timing
    times = []
    for _ in range(args.repeats):
        start = time.perf_counter()
        result = model.evaluate(sensor, poses)
        times.append(time.perf_counter() - start)
    median = float(np.median(times))
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    loop = json.loads(
        subprocess.run(
            [sys.executable, __file__, "--loop-only", "--loop-poses", str(args.loop_poses),
             "--seed", str(args.seed)],
            check=True, capture_output=True, text=True, env=env,
        ).stdout
    )
    vectorised = args.poses / median
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"numba threads {numba.get_num_threads()}, Python {platform.python_version()}")
    print(f"poses: {args.poses}, repeats: {args.repeats}, rtol 1e-6")
    print(f"compiled kernel: median {1e3 * median:.1f} ms per batch -> {vectorised:,.0f} poses/s"
          f" (best {args.poses / min(times):,.0f})")
    orders, counts = np.unique(result.terms, return_counts=True)
    used = {int(o): int(c) for o, c in zip(orders, counts, strict=True)}
    print(f"image orders per side used (order: poses): {used}"
          f", max estimated relative error {result.error_estimate.max():.1e}")
    print(f"plain per-pose Python loop ({loop['poses']} poses): "
          f"{loop['poses_per_second']:,.1f} poses/s")
    print(f"ratio compiled / loop: {vectorised / loop['poses_per_second']:,.0f}x")


if __name__ == "__main__":
    main()
