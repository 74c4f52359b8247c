"""The estimators: the protocol contract, exactness without noise, filters' algebra."""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.errors import ParameterError
from electrolocation.estimation import (
    ESTIMATOR_KINDS,
    NonlinearEstimator,
    ParticleFilter,
    UnscentedKalman,
    WfiKalman,
    make_estimator,
    systematic_resample,
)
from electrolocation.navigate import Navigator, SimulatedWorld, drive
from electrolocation.testing import check_estimator


def _tunnel_images(tunnel, steps: int = 5) -> np.ndarray:
    """Images of three vehicles drifting across the tunnel, shape (steps, 3, m)."""
    start = np.array([[0.0, 0.02, 0.1], [0.0, -0.05, -0.2], [0.0, 0.08, 0.3]])
    poses = np.array([start + np.array([0.0075, 0.001, 0.01]) * k for k in range(steps)])
    return tunnel.model.image(tunnel.sensor, poses.reshape(-1, 3)).reshape(steps, 3, -1)


@pytest.mark.parametrize("kind", [k for k in ESTIMATOR_KINDS if k != "wfi"])
def test_every_kind_meets_the_estimator_contract(kind, tunnel, image_map):
    estimator = make_estimator(kind, tunnel.estimator, speed=0.15, image_map=image_map,
                               measurement_noise=3e-6, particles=32, seed=1)
    check_estimator(estimator, images=_tunnel_images(tunnel))


def test_nonlinear_inverts_the_model_up_to_the_walls(tunnel, image_map, rng):
    # truth from the analytic model itself, not from the map; states up to 3 mm from a wall
    states = np.column_stack([rng.uniform(-0.109, 0.109, 60), rng.uniform(-1.0, 1.0, 60)])
    images = tunnel.model.image(tunnel.sensor,
                                np.column_stack([np.zeros(60), states]))
    estimator = NonlinearEstimator(image_map, tunnel.estimator)
    estimates, covariance = estimator.solve(images)
    np.testing.assert_allclose(estimates[:, 0], states[:, 0], atol=2e-6)
    np.testing.assert_allclose(estimates[:, 1], states[:, 1], atol=2e-4)
    assert covariance.shape == (60, 2, 2)
    # WFI, its start, is far off there (the reason for it)
    assert np.max(np.abs(tunnel.estimator(images)[:, 1] - states[:, 1])) > 1.0


def test_near_the_wall_the_nonlinear_heading_stays_bounded(tunnel, image_map):
    # the claim: from [0, 0.10, 0] in the 0.30 m tunnel, |θ̂| ≤ 2|θ| + 2° throughout
    def run(estimator):
        navigator = Navigator(estimator, tunnel.controller, tunnel.vehicle)
        world = SimulatedWorld(tunnel.model, tunnel.sensor, tunnel.vehicle,
                               np.array([[0.0, 0.10, 0.0]]))
        recording = drive(navigator, world, steps=160, dt=0.05, record_images=False)
        return recording.poses[:, 0, 2], recording.estimates[:, 0, 1], recording.collided

    theta, theta_hat, collided = run(NonlinearEstimator(image_map, tunnel.estimator))
    assert not collided.any()
    assert np.all(np.abs(theta_hat) <= 2 * np.abs(theta) + np.radians(2.0))
    # and the check can fail: static WFI breaks it by hundreds of degrees
    theta, theta_hat, _ = run(tunnel.estimator)
    assert np.max(np.abs(theta_hat) - 2 * np.abs(theta)) > np.radians(100.0)


def test_kalman_averages_a_repeated_measurement_like_the_information_filter(tunnel):
    # U → 0 and no process noise: A = I, so after n equal measurements z the posterior mean
    # is (P0⁻¹·0 + n R⁻¹ z) / (P0⁻¹ + n R⁻¹)
    filt = WfiKalman(tunnel.estimator, 1e-12, measurement_noise=2e-6, process_noise=0.0,
                     lateral_process_noise=0.0, initial_std=(0.01, 0.1))
    images = tunnel.model.image(tunnel.sensor, np.array([[0.0, 0.01, 0.05]]))
    z = tunnel.estimator(images)[0]
    filt.reset(1)
    for _ in range(6):
        mean = filt.estimate(images, dt=0.05, index=np.array([0]),
                             previous_commands=np.zeros(1))[0]
    R_inv = np.linalg.inv(filt.measurement_covariance)
    P0_inv = np.diag(1.0 / np.array([0.01, 0.1]) ** 2)
    information = P0_inv + 6 * R_inv
    np.testing.assert_allclose(mean, np.linalg.solve(information, 6 * R_inv @ z), rtol=1e-9)
    np.testing.assert_allclose(filt.covariance[0], np.linalg.inv(information), rtol=1e-9,
                               atol=1e-15)


def test_ukf_tracks_a_known_motion_without_noise(tunnel, image_map):
    # the filter's motion model is the vehicle's: it follows a turning vehicle
    ukf = UnscentedKalman(NonlinearEstimator(image_map, tunnel.estimator), 0.15)
    ukf.reset(1)
    pose = np.array([[0.0, 0.04, -0.2]])
    command = 0.0
    for _ in range(40):
        images = tunnel.model.image(tunnel.sensor, pose)
        estimate = ukf.estimate(images, dt=0.05, index=np.array([0]),
                                previous_commands=np.array([command]))[0]
        assert np.all(np.linalg.eigvalsh(ukf.covariance[0]) > 0.0)
        read = pose[0, 1:].copy()
        command = 0.3
        pose = tunnel.vehicle.step(pose, np.array([command]), 0.05)
    np.testing.assert_allclose(estimate, read, atol=1e-5)


def test_systematic_resampling_keeps_floor_or_ceiling_copies(rng):
    weights = rng.random(50)
    weights /= weights.sum()
    chosen = systematic_resample(weights, float(rng.random()))
    copies = np.bincount(chosen, minlength=50)
    assert copies.sum() == 50
    assert np.all(copies >= np.floor(50 * weights)) and np.all(copies <= np.ceil(50 * weights))


def test_particle_filter_replays_its_seed(tunnel, image_map):
    images = _tunnel_images(tunnel, steps=3)

    def run(seed):
        pf = ParticleFilter(image_map, 0.15, rng=np.random.default_rng(seed), particles=64,
                            measurement_noise=3e-6)
        pf.reset(3)
        return np.array([pf.estimate(images[k], dt=0.05, index=np.arange(3),
                                     previous_commands=np.zeros(3)) for k in range(3)])

    np.testing.assert_array_equal(run(5), run(5))
    assert not np.allclose(run(5), run(6))


def test_bad_inputs_raise(tunnel, image_map):
    with pytest.raises(ParameterError):
        make_estimator("kalman", tunnel.estimator, speed=0.15)
    with pytest.raises(ParameterError):
        make_estimator("wfi", tunnel.estimator, speed=0.15)  # the navigator's wrapper
    with pytest.raises(ParameterError):
        make_estimator("ukf", tunnel.estimator, speed=0.15)  # no image map
    with pytest.raises(ParameterError):
        ParticleFilter(image_map, 0.15, rng=0)
    estimator = make_estimator("nonlinear", tunnel.estimator, speed=0.15, image_map=image_map)
    with pytest.raises(ParameterError):
        estimator.estimate(np.zeros((1, 16)), dt=0.05, index=np.array([0]),
                           previous_commands=np.zeros(1))  # not reset
    estimator.reset(2)
    with pytest.raises(ParameterError):
        estimator.estimate(np.zeros((1, 15)), dt=0.05, index=np.array([0]),
                           previous_commands=np.zeros(1))
