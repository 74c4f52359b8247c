"""Benchmark: the rig's signal chain (issue #5).

1. Speed — one 16-channel reading of 781 samples (5 cycles of 100 Hz at 15.625 kS/s, with the
   multiplexer's 4 µs channel skew) through low-pass, sine fit and image: median seconds per
   reading over many repeats, for the three- and the four-parameter fit. Goal ≤ 1 ms.
2. Accuracy — amplitude error of the fit at 20 dB SNR over 5 cycles (781 samples, random
   phase), Monte Carlo, against the Cramér–Rao bound: the fit alone (three- and four-parameter)
   and the whole chain (filter, transient dropped, fit, filter gain divided out). Goal: within
   10 % of the bound.

Usage::

    python benchmarks/bench_signal.py [--repeats 2000] [--trials 20000] [--seed 5]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np


def reading(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    fs, n = 15625.0, 781
    skew = np.arange(16) * 4e-6
    t = np.arange(n) / fs + skew[:, None]
    rms = 0.625 + 3e-4 * np.cos(np.arange(16) * 2 * np.pi / 16)
    x = np.sqrt(2) * rms[:, None] * np.cos(2 * np.pi * 100.0 * t + 0.7) + 0.01
    return x + 1e-4 * rng.standard_normal(x.shape), skew


def speed(repeats: int, seed: int) -> dict:
    from electrolocation.hardware.signal import Calibration, SignalChain

    rng = np.random.default_rng(seed)
    x, skew = reading(rng)
    results = {}
    for fit in ("three", "four"):
        chain = SignalChain(15625.0, 781, fit=fit, time_offsets=skew)
        calibration = Calibration.from_readings(np.full((2, 16), 0.625), chain.metadata())
        for _ in range(20):
            chain.process(x, calibration)
        times = np.empty(repeats)
        for i in range(repeats):
            start = time.perf_counter()
            chain.process(x, calibration)
            times[i] = time.perf_counter() - start
        results[fit] = {"median_s": float(np.median(times)),
                        "p90_s": float(np.percentile(times, 90)), "repeats": repeats}
    return results


def accuracy(trials: int, seed: int) -> dict:
    from electrolocation.hardware.signal import (
        SignalChain,
        amplitude_crb,
        fit_sine,
        lowpass_response,
    )

    fs, n, f, amplitude = 15625.0, 781, 100.0, 1.0
    sigma = np.sqrt(amplitude**2 / 2 / 10 ** (20 / 10))  # 20 dB SNR
    rng = np.random.default_rng(seed)
    phases = rng.uniform(-np.pi, np.pi, trials)
    t = np.arange(n) / fs
    x = amplitude * np.cos(2 * np.pi * f * t + phases[:, None])
    x = x + sigma * rng.standard_normal(x.shape)
    out = {"snr_db": 20.0, "samples": n, "cycles": n * f / fs, "trials": trials,
           "noise_std_V": float(sigma)}
    for name, known in (("three_parameter", True), ("four_parameter", False)):
        fit = fit_sine(x, fs, f if known else None, initial_frequency=None if known else f)
        error = fit.amplitude - amplitude
        bound = amplitude_crb(amplitude, sigma, n, fs, f, known_frequency=known)
        rmse = float(np.sqrt(np.mean(error**2)))
        out[name] = {"rmse_V": rmse, "bias_V": float(error.mean()), "crb_V": bound,
                     "ratio_to_crb": rmse / bound,
                     "converged": float(np.mean(fit.converged))}
    chain = SignalChain(fs, n)
    reading_ = chain.measure(x[:, None, :])
    error = reading_.fit.amplitude[:, 0] - amplitude
    bound = amplitude_crb(amplitude, sigma, n, fs, f)
    rmse = float(np.sqrt(np.mean(error**2)))
    out["chain_three_parameter"] = {
        "rmse_V": rmse, "bias_V": float(error.mean()), "crb_V": bound,
        "ratio_to_crb": rmse / bound, "samples_fitted": chain.kept,
        "filter_gain_at_100Hz": float(abs(lowpass_response(f, fs, 500.0))),
    }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=2000)
    parser.add_argument("--trials", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=5)
    args = parser.parse_args()
    result = {
        "machine": {"platform": platform.platform(), "processor": platform.machine(),
                    "cpus": os.cpu_count(), "python": platform.python_version(),
                    "numpy": np.__version__},
        "speed": speed(args.repeats, args.seed),
        "accuracy": accuracy(args.trials, args.seed),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
