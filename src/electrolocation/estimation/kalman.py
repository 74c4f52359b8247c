"""``"wfi-kalman"``: static WFI followed by a linear Kalman filter on the linearised unicycle.

Assumptions. The relative states of a unicycle about a straight reference obey ``ẏ = U θ``,
``θ̇ = u`` (Eq. 3.7) with ``u`` the turn rate the navigator commanded (held over the period,
:class:`~electrolocation.navigate.Navigator`'s ``previous_commands``). Discretised exactly with
a zero-order hold,

    x⁺ = A x + B u,   A = [[1, U dt], [0, 1]],   B = [U dt²/2, dt],

driven by white turn-rate noise of spectral density ``process_noise²`` (what the commanded turn
rate does not explain: the vehicle's own error, and the model's) and a white lateral one,
``lateral_process_noise²``. The measurement is the WFI estimate ``z = W (Φ − Φ₀)``, taken as
``z = x + v`` with ``v ~ N(0, R)``, ``R = σ² W Wᵀ + diag(floor²)`` for white image noise ``σ``
per receptor (``measurement_noise``). This is exact only where WFI is linear (near the
operating point); away from it the WFI estimate's bias passes into the filter (e.g. ŷ is
about 1.85 y at y = 5 cm in the 0.30 m tunnel).

Cost: two 2×2 matrix updates per trajectory and period, a few µs on top of the WFI product.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_finite_array, check_nonnegative, check_positive
from ..errors import ParameterError
from ..wfi import Estimator as WfiEstimator
from ._base import BatchedEstimator

__all__ = ["WfiKalman"]


class WfiKalman(BatchedEstimator):
    """WFI + Kalman filter on ``ẏ = Uθ, θ̇ = u`` (see the module notes).

    Parameters
    ----------
    wfi : electrolocation.wfi.Estimator
        The static estimator whose output is the measurement.
    speed : float
        Forward speed ``U``, m/s.
    measurement_noise : float, default 0
        White noise of one image value, V RMS (e.g. ``SensorNoise.image_noise``).
    measurement_floor : tuple of float, default ``(2e-4, 5e-3)``
        Standard deviations added to the measurement noise, m and rad (model error of WFI; keeps
        ``R`` positive definite without image noise).
    process_noise : float, default 0.5
        Turn-rate noise density, rad/s per √Hz (rad·s^-1/2).
    lateral_process_noise : float, default 0.01
        Lateral noise density, m per √s.
    initial_std : tuple of float, default ``(0.05, 0.5)``
        Prior standard deviations of ``(y, θ)`` at reset, m and rad (prior mean 0).

    Attributes
    ----------
    covariance : ndarray, shape ``(N, 2, 2)``
        Posterior covariance of every trajectory (m², m·rad, rad²).
    """

    def __init__(self, wfi: WfiEstimator, speed: float, *, measurement_noise: float = 0.0,
                 measurement_floor: tuple[float, float] = (2e-4, 5e-3),
                 process_noise: float = 0.5, lateral_process_noise: float = 0.01,
                 initial_std: tuple[float, float] = (0.05, 0.5)) -> None:
        if not isinstance(wfi, WfiEstimator):
            raise ParameterError("wfi", type(wfi).__name__, "must be an electrolocation.wfi."
                                 "Estimator")
        self.wfi = wfi
        self.receptors = wfi.receptors
        self.speed = check_positive("speed", speed)
        self.measurement_noise = check_nonnegative("measurement_noise", measurement_noise)
        floor = as_finite_array("measurement_floor", measurement_floor).reshape(-1)
        prior = as_finite_array("initial_std", initial_std).reshape(-1)
        if floor.shape != (2,) or np.any(floor <= 0):
            raise ParameterError("measurement_floor", measurement_floor, "must be two positive "
                                 "standard deviations (m, rad)")
        if prior.shape != (2,) or np.any(prior <= 0):
            raise ParameterError("initial_std", initial_std, "must be two positive standard "
                                 "deviations (m, rad)")
        self.measurement_floor = floor
        self.initial_std = prior
        self.process_noise = check_nonnegative("process_noise", process_noise)
        self.lateral_process_noise = check_nonnegative("lateral_process_noise",
                                                       lateral_process_noise)
        weights = wfi.weights
        self.measurement_covariance = (self.measurement_noise**2 * weights @ weights.T
                                       + np.diag(floor**2))
        self._mean = np.zeros((0, 2))
        self._covariance = np.zeros((0, 2, 2))
        self._started = np.zeros(0, dtype=bool)

    @property
    def covariance(self) -> np.ndarray:
        """Posterior covariance of every trajectory, shape ``(N, 2, 2)``."""
        return self._covariance.copy()

    def _reset(self, count: int) -> None:
        self._mean = np.zeros((count, 2))
        self._covariance = np.repeat(np.diag(self.initial_std**2)[None], count, axis=0)
        self._started = np.zeros(count, dtype=bool)

    def transition(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The discrete model over ``dt``.

        Parameters
        ----------
        dt : float
            Period, s.

        Returns
        -------
        A : ndarray, shape ``(2, 2)``
        B : ndarray, shape ``(2,)``
        Q : ndarray, shape ``(2, 2)``
            Process-noise covariance (m², m·rad, rad²).
        """
        U = self.speed
        A = np.array([[1.0, U * dt], [0.0, 1.0]])
        B = np.array([0.5 * U * dt * dt, dt])
        q = self.process_noise**2
        Q = q * np.array([[U * U * dt**3 / 3.0, 0.5 * U * dt * dt], [0.5 * U * dt * dt, dt]])
        Q[0, 0] += self.lateral_process_noise**2 * dt
        return A, B, Q

    def _estimate(self, images: np.ndarray, dt: float, index: np.ndarray,
                  previous_commands: np.ndarray) -> np.ndarray:
        z = self.wfi(images)
        mean = self._mean[index]
        cov = self._covariance[index]
        A, B, Q = self.transition(dt)
        moving = self._started[index]
        # predict only where a previous period exists
        predicted = mean @ A.T + previous_commands[:, None] * B
        mean = np.where(moving[:, None], predicted, mean)
        cov = np.where(moving[:, None, None], A @ cov @ A.T + Q, cov)
        S = cov + self.measurement_covariance
        gain = cov @ np.linalg.inv(S)
        mean = mean + np.einsum("kij,kj->ki", gain, z - mean)
        identity = np.eye(2)
        I_K = identity - gain
        # Joseph form: symmetric and positive definite to rounding
        cov = I_K @ cov @ np.transpose(I_K, (0, 2, 1)) + gain @ self.measurement_covariance @ \
            np.transpose(gain, (0, 2, 1))
        self._mean[index] = mean
        self._covariance[index] = cov
        self._started[index] = True
        return mean.copy()

    def __repr__(self) -> str:
        return (f"WfiKalman(U={self.speed:g}, measurement_noise={self.measurement_noise:g}, "
                f"process_noise={self.process_noise:g})")
