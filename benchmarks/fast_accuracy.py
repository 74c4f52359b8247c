"""Accuracy of the fast scene model against the direct BEM, per shipped scene.

For each scene: a square window of the free space next to an obstacle (its centre a seeded
random point where the sensor disc is 3–6 cm from the nearest obstacle), the fast model of that
window with the default settings, and seeded random poses in the window at least one panel
length (of each obstacle) from every obstacle. Prints one JSON line per scene: max and RMS
error relative to the direct image's peak-to-peak, share of poses served by the table, build
time, direct poses solved, cache size and load time. Usage::

    python benchmarks/fast_accuracy.py [--scenes a,b] [--window 0.16] [--poses 200]
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np
import shapely

from electrolocation import RingSensor
from electrolocation.errors import AccuracyWarning
from electrolocation.field.fast import scene_model
from electrolocation.field.fast.cache import cache_path
from electrolocation.scene import load_scene, shipped_scenes


def _window_centre(scene, sensor, rng) -> np.ndarray:
    xmin, ymin, xmax, ymax = scene.bounds
    for _ in range(20000):
        point = rng.uniform([xmin - 0.1, ymin - 0.1], [xmax + 0.1, ymax + 0.1])
        gap = scene.clearance(np.array([*point, 0.0]), sensor.radius)
        if 0.03 <= gap <= 0.06:
            return point
    raise RuntimeError(f"no free point near an obstacle in {scene.name}")


def main() -> None:
    """Measure and print one JSON line per scene."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", default=None)
    parser.add_argument("--window", type=float, default=0.16)
    parser.add_argument("--poses", type=int, default=200)
    parser.add_argument("--panel-size", type=float, default=0.01)
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args()
    sensor = RingSensor()
    names = args.scenes.split(",") if args.scenes else shipped_scenes()
    for name in names:
        scene = load_scene(name)
        rng = np.random.default_rng(args.seed)
        centre = _window_centre(scene, sensor, rng)
        half = 0.5 * args.window
        bounds = (centre[0] - half, centre[1] - half, centre[0] + half, centre[1] + half)
        start = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AccuracyWarning)
            model = scene_model(scene, sensor, panel_size=args.panel_size, bounds=bounds)
        build = time.perf_counter() - start
        start = time.perf_counter()
        scene_model(scene, sensor, panel_size=args.panel_size, bounds=bounds)
        load = time.perf_counter() - start
        poses = np.column_stack([rng.uniform(bounds[0], bounds[2], args.poses),
                                 rng.uniform(bounds[1], bounds[3], args.poses),
                                 rng.uniform(-np.pi, np.pi, args.poses)])
        limit = np.array([args.panel_size if o.panel_size is None else o.panel_size
                          for o in scene.obstacles])
        where = shapely.points(poses[:, :2])
        geometries = np.array([o.geometry for o in scene.obstacles], dtype=object)
        gap = shapely.distance(where[:, None], geometries[None, :]) - sensor.radius
        poses = poses[np.all(gap >= limit[None, :], axis=1)]
        served = model.resolved(poses)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AccuracyWarning)
            reference = model.direct.image(sensor, poses)
        images = model.image(sensor, poses)
        p2p = reference.max(axis=-1) - reference.min(axis=-1)
        error = np.abs(images - reference).max(axis=-1) / p2p
        table = error[served]
        print(json.dumps({
            "scene": name, "window": [round(v, 4) for v in bounds], "poses": len(poses),
            "served": round(float(served.mean()), 3),
            "max": float(table.max()) if table.size else None,
            "rms": float(np.sqrt(np.mean(table ** 2))) if table.size else None,
            "build_s": round(build, 1), "solves": model.table.solves,
            "cells": len(model.table.leaf_lo), "nodes": len(model.table.node_values),
            "cache_mb": round(cache_path(model.key).stat().st_size / 1e6, 3),
            "load_s": round(load, 3), "panels": model.direct.panels.count,
        }), flush=True)


if __name__ == "__main__":
    main()
