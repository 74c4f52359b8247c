"""The filters' uncertainty reaches the results: ``sigma_y`` and ``sigma_theta`` per step."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from electrolocation.cli import main
from electrolocation.navigate import Navigator, StaticEstimator
from electrolocation.testing import check_estimator

POSES = "simulation.initial_poses=[[0.0, 0.03, 0.0], [0.0, -0.02, 0.2]]"


def _run(tmp_path, name: str, *overrides: str) -> xr.Dataset:
    out = tmp_path / name
    argv = ["run", "tunnel", "--out", str(out), "--no-figures", "--quiet",
            "--set", "simulation.duration=8", "--set", POSES]
    for override in overrides:
        argv += ["--set", override]
    assert main(argv) in (0, 1)  # 1: not every start settled in the short run
    return xr.load_dataset(out / "trajectories.nc")


def test_a_ukf_run_writes_standard_deviations_that_match_its_errors(tmp_path):
    data = _run(tmp_path, "ukf", 'estimator.kind="ukf"', "sensor.noise.noise=0.001")
    sigma_y, sigma_theta = data["sigma_y"].values, data["sigma_theta"].values
    assert data["sigma_y"].attrs["units"] == "m" and data["sigma_theta"].attrs["units"] == "rad"
    assert sigma_y.shape == data["lateral_estimate"].shape
    assert np.all(np.isfinite(sigma_y)) and np.all(sigma_y > 0)
    assert np.all(np.isfinite(sigma_theta)) and np.all(sigma_theta > 0)
    # standard deviations (not variances): once settled, the filter's σ is of the order of its
    # actual errors against the truth
    late = data["time"].values >= 4.0
    error_y = (data["lateral_estimate"] - data["lateral"]).values[late]
    error_theta = (data["heading_estimate"] - data["heading"]).values[late]
    for error, sigma in ((error_y, sigma_y[late]), (error_theta, sigma_theta[late])):
        ratio = np.sqrt(np.mean(error**2)) / np.sqrt(np.mean(sigma**2))
        assert 0.3 < ratio < 3.0


def test_a_wfi_run_writes_nan_sigmas(tmp_path):
    data = _run(tmp_path, "wfi", "simulation.duration=1")
    assert {"sigma_y", "sigma_theta"} <= set(data.data_vars)
    assert np.all(np.isnan(data["sigma_y"].values))
    assert np.all(np.isnan(data["sigma_theta"].values))
    assert np.all(np.isfinite(data["lateral_estimate"].values))


@pytest.mark.parametrize("kind", ["wfi-kalman", "nonlinear", "ukf", "particle"])
def test_stateful_estimators_report_the_square_root_of_their_covariance(tunnel, image_map,
                                                                        kind):
    from electrolocation.estimation import make_estimator

    estimator = make_estimator(kind, tunnel.estimator, speed=0.15, image_map=image_map,
                               measurement_noise=3.6e-5, particles=64, seed=1)
    check_estimator(estimator, images=np.stack(
        [tunnel.model.image(tunnel.sensor, np.array([[0.0, 0.01 * k, 0.1], [0.0, -0.02, 0.0],
                                                     [0.0, 0.03, -0.2]]))
         for k in range(3)]))
    estimator.reset(2)
    images = tunnel.model.image(tunnel.sensor, np.array([[0.0, 0.02, 0.1], [0.0, -0.01, 0.0]]))
    estimator.estimate(images[:1], dt=0.05, index=np.array([0]), previous_commands=np.zeros(1))
    covariance = estimator.covariance
    sigma = estimator.uncertainty
    assert sigma.shape == (2, 2)
    np.testing.assert_allclose(sigma[0] ** 2, np.diag(covariance[0]), rtol=1e-12)
    assert np.all(sigma[0] > 0)


def test_the_navigator_gives_nan_without_an_estimate_or_an_uncertainty(tunnel):
    navigator = Navigator(StaticEstimator(tunnel.estimator), tunnel.controller, tunnel.vehicle)
    navigator.reset(3)
    assert navigator.uncertainty.shape == (3, 2)
    assert np.all(np.isnan(navigator.uncertainty))


def test_the_simulated_rig_writes_the_filter_uncertainty_too(tmp_path):
    out = tmp_path / "rig"
    main(["rig", "run", "--simulated", "tunnel", "--out", str(out), "--trial", "0",
          "--trial", "4", "--no-figures", "--quiet", "--set", "simulation.duration=2",
          "--set", 'estimator.kind="ukf"'])
    data = xr.load_dataset(out / "trajectories.nc")
    estimated = np.isfinite(data["lateral_estimate"].values)
    assert estimated.sum() > 10
    assert np.all(np.isfinite(data["sigma_y"].values[estimated]))
    assert np.all(data["sigma_theta"].values[estimated] > 0)
    assert np.all(np.isnan(data["sigma_y"].values[~estimated]))
