"""Benchmark: the boundary-element solver on a corridor of about 1,000 panels, and the FEM baseline.

Scene: the shipped ``cluttered-corridor`` (walls 2.4 m long, a block, a wedge, two cylinders;
1,028 panels at 1 cm). Reports, each as the median of repeated runs in one process:

* set-up time (assembly and factorisation for every wavenumber) in ``2.5d`` and ``2d``;
* images per second for a batch of random poses (seeded; every sensor disc at least 2 cm from
  the obstacles), ``2.5d`` with the ring sensor and ``2d`` with the dipole electrodes;
* the time of one call with the few poses of a navigation step (1 and 6), with single-threaded
  BLAS for small batches (the default, ``bem.model.SERIAL_BLAS_BELOW``) and with threaded BLAS,
  alternating in one run;
* the same 2D image from the finite-element reference at matched accuracy: both are compared
  with a converged BEM solution (2.5 mm panels, checked against a fine FEM solution), the FEM
  mesh is refined until its error is at most 1 % of the image's peak-to-peak variation, and its
  time per pose (meshing, assembly, solve) is compared with the BEM's. For ``2.5d`` the FEM would
  need one such solve per wavenumber (29 here), which is reported as an estimate.

Usage::

    python benchmarks/bench_bem.py [--poses 400] [--repeats 5] [--json results.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
import warnings

import numpy as np


def machine() -> str:
    import numba

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}, numba {numba.__version__} "
            f"({numba.get_num_threads()} threads), load average {load:.2f} at start")


def median_time(function, repeats: int) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), result


def make_poses(model, sensor, count: int, seed: int):
    from electrolocation import Pose

    rng = np.random.default_rng(seed)
    poses = Pose(rng.uniform(-1.0, 1.0, 4 * count), rng.uniform(-0.2, 0.2, 4 * count),
                 rng.uniform(-np.pi, np.pi, 4 * count))
    keep = np.flatnonzero(model.clearance(poses, sensor.radius) >= 0.02)[:count]
    return poses[keep]


def p2p_error(value, reference) -> float:
    return float(np.max(np.abs(value - reference)) / np.ptp(np.real(reference)))


def fem_matched(scene, sensor, poses, reference, tolerance: float):
    """Coarsest FEM mesh (h_min) with error ≤ tolerance on every pose; its time per pose."""
    from electrolocation.field.bem.electrodes import electrode_set
    from electrolocation.field.fem import FemReference

    sources, currents = electrode_set(sensor, poses, "dipole")
    receptors = sensor.receptor_positions(poses)
    for h_min in (0.016, 0.008, 0.004, 0.002):
        fem = FemReference(scene, h_min=h_min, grading=0.2)
        values, times = [], []
        for i in range(poses.shape[0]):
            start = time.perf_counter()
            values.append(fem.modal_potential(sources[i], currents, receptors[i], 0.0))
            times.append(time.perf_counter() - start)
        errors = [p2p_error(v, r) for v, r in zip(values, reference, strict=True)]
        if max(errors) <= tolerance:
            return h_min, max(errors), float(np.median(times)), fem.last_dofs
    return h_min, max(errors), float(np.median(times)), fem.last_dofs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=400)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--fem-poses", type=int, default=3)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--json", help="also write the numbers to this JSON file")
    args = parser.parse_args()

    from electrolocation import RingSensor
    from electrolocation.field.bem import BemModel
    from electrolocation.scene import load_scene

    warnings.simplefilter("ignore")
    results: dict[str, object] = {"machine": machine()}
    print(f"machine: {results['machine']}")
    scene = load_scene("cluttered-corridor")
    sensor = RingSensor()
    BemModel(scene, panel_size=0.05).image(sensor, [0.0, 0.0, 0.0])  # compile / load caches
    setup, model = median_time(lambda: BemModel(scene), max(1, args.repeats // 2))
    print(f"scene: {scene.name}, {model.panels.count} panels, {model.rule.description}, "
          f"{model.nbytes / 1e6:.0f} MB of factors")
    results.update(panels=model.panels.count, wavenumbers=model.rule.size, setup_2_5d_s=setup)
    poses = make_poses(model, sensor, args.poses, args.seed)
    count = poses.shape[0]
    model.image(sensor, poses[:4])
    seconds, _ = median_time(lambda: model.image(sensor, poses), args.repeats)
    results.update(poses=count, poses_per_s_2_5d=count / seconds)
    print(f"2.5d: set-up {setup:.2f} s (median of {max(1, args.repeats // 2)}); "
          f"{count} poses in {seconds:.3f} s → {count / seconds:,.0f} poses/s "
          f"(median of {args.repeats})")

    from electrolocation.field.bem import model as bem_model

    default_limit = bem_model.SERIAL_BLAS_BELOW
    for size in (1, 6):
        few = poses[:size]
        timings = {"serial BLAS": [], "threaded BLAS": []}
        for _ in range(3 * args.repeats):
            for label, limit in (("serial BLAS", default_limit), ("threaded BLAS", 0)):
                bem_model.SERIAL_BLAS_BELOW = limit
                start = time.perf_counter()
                model.image(sensor, few)
                timings[label].append(time.perf_counter() - start)
        bem_model.SERIAL_BLAS_BELOW = default_limit
        serial, threaded = (float(np.median(timings[k])) for k in timings)
        results[f"call_{size}_poses_s"] = {"serial_blas": serial, "threaded_blas": threaded}
        print(f"2.5d, {size} pose(s) per call: {1e3 * serial:.1f} ms with serial BLAS, "
              f"{1e3 * threaded:.1f} ms with threaded BLAS ({threaded / serial:.2f}x; medians "
              f"of {3 * args.repeats}, alternating)")

    setup2, planar = median_time(lambda: BemModel(scene, dimension="2d", electrodes="dipole"),
                                 args.repeats)
    planar.image(sensor, poses[:4])
    seconds2, _ = median_time(lambda: planar.image(sensor, poses), args.repeats)
    results.update(setup_2d_s=setup2, poses_per_s_2d=count / seconds2)
    print(f"2d (dipole): set-up {setup2:.3f} s; {count / seconds2:,.0f} poses/s")

    # matched accuracy against a converged BEM solution (2.5 mm panels)
    few = poses[: args.fem_poses]
    fem_count = few.shape[0]
    fine = BemModel(scene, dimension="2d", electrodes="dipole", panel_size=0.0025)
    reference = fine.complex_image(sensor, few)
    for size in (0.01, 0.0075, 0.005):  # coarsest BEM within 1 %
        matched = BemModel(scene, dimension="2d", electrodes="dipole", panel_size=size)
        bem_error = max(p2p_error(a, b) for a, b in zip(matched.complex_image(sensor, few),
                                                        reference, strict=True))
        if bem_error <= 0.01:
            break
    matched.image(sensor, poses[:4])
    seconds3, _ = median_time(lambda: matched.image(sensor, poses), args.repeats)
    bem_per_pose = seconds3 / count
    h_min, fem_error, fem_seconds, dofs = fem_matched(scene, sensor, few, reference, 0.01)
    results.update(bem_2d_panel_size=size, bem_2d_error=bem_error, fem_h_min=h_min,
                   fem_error=fem_error, fem_seconds_per_pose=fem_seconds, fem_dofs=dofs,
                   bem_2d_matched_ms_per_pose=1e3 * bem_per_pose,
                   ratio_2d=fem_seconds / bem_per_pose,
                   ratio_2_5d_estimate=fem_seconds * model.rule.size / (seconds / count))
    print(f"accuracy vs BEM at 2.5 mm: BEM ({1e3 * size:g} mm panels) {100 * bem_error:.2f} %, "
          f"FEM (P2, h_min "
          f"{1e3 * h_min:g} mm, {dofs} dofs) {100 * fem_error:.2f} % of p2p")
    print(f"FEM {fem_seconds:.2f} s per pose (mesh + assembly + solve, median of "
          f"{fem_count}) vs BEM {1e3 * bem_per_pose:.3f} ms: {fem_seconds / bem_per_pose:,.0f}× "
          "in 2d")
    print(f"2.5d estimate: FEM needs {model.rule.size} modal solves per pose, "
          f"≈ {fem_seconds * model.rule.size:.0f} s, vs BEM {1e3 * seconds / count:.1f} ms: "
          f"{results['ratio_2_5d_estimate']:,.0f}×")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(results, handle, indent=2, default=float)


if __name__ == "__main__":
    main()
