"""``"ukf"``: an unscented Kalman filter on the relative states, the field model measuring.

State ``x = (y, θ)`` per trajectory; process: the unicycle about a straight reference with the
commanded turn rate held over the period (:func:`~.model.relative_step`, exact for the nominal
motion), plus white turn-rate and lateral noise (densities ``process_noise``,
``lateral_process_noise``; the process noise is added to the propagated covariance with the
linearised unicycle's ``Q``, as in :class:`~.kalman.WfiKalman`); measurement: ``Φ = h(x) + v``,
``h`` the design model's image map (:class:`~.model.ImageMap`), ``v ~ N(0, σ² I)`` with
``σ² = measurement_noise² + model_noise²`` per receptor. Sigma points: the symmetric set of
Julier and Uhlmann, ``2n + 1 = 5`` points with ``κ = 3 − n = 1`` (weights 1/3 and 1/6),
propagated through both the process and the measurement.

The first reading of a trajectory initialises it: the mean is the least-squares inversion of
that reading (:class:`~.nonlinear.NonlinearEstimator`), the covariance its Gauss–Newton
covariance plus ``diag(initial_std²)``. This keeps the filter out of the
linearisation trouble a far-off prior would give near the walls.

Assumptions: those of the image map and the unicycle (straight reference, known speed, the
commanded turn rate executed); Gaussian posterior.

Cost: 5 image-map evaluations and one ``m × m`` solve per trajectory and period (``m = 16``),
plus the nonlinear estimate at a trajectory's first reading.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_finite_array, check_nonnegative, check_positive
from ..errors import ParameterError
from ._base import BatchedEstimator
from .model import ImageMap, relative_step
from .nonlinear import NonlinearEstimator

__all__ = ["UnscentedKalman"]

_KAPPA = 1.0
_N = 2
_W0 = _KAPPA / (_N + _KAPPA)
_WI = 0.5 / (_N + _KAPPA)
_WEIGHTS = np.array([_W0, _WI, _WI, _WI, _WI])


def _sigma_points(mean: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """``(K, 2)``, ``(K, 2, 2)`` → sigma points ``(K, 5, 2)``."""
    scaled = (_N + _KAPPA) * covariance
    # a tiny jitter keeps the Cholesky factor of a (near-)singular covariance defined
    root = np.linalg.cholesky(scaled + 1e-18 * np.eye(2))
    offsets = np.swapaxes(root, 1, 2)  # rows: columns of the factor
    return np.concatenate([mean[:, None], mean[:, None] + offsets, mean[:, None] - offsets],
                          axis=1)


class UnscentedKalman(BatchedEstimator):
    """Unscented Kalman filter on ``(y, θ)`` with the image map as measurement (module notes).

    Parameters
    ----------
    initialiser : NonlinearEstimator
        Inverts a trajectory's first reading (and supplies the image map).
    speed : float
        Forward speed ``U``, m/s.
    measurement_noise : float, default 0
        White image noise per receptor, V RMS.
    model_noise : float, default 1e-6
        Error of the model and its interpolation, V RMS per receptor.
    process_noise : float, default 0.02
        Turn-rate noise density, rad·s^-1/2 (small: in simulation the commanded turn rate
        is executed exactly; raise it where the vehicle's motion is less certain, e.g. a
        stage with latency).
    lateral_process_noise : float, default 3e-4
        Lateral noise density, m·s^-1/2.
    initial_std : tuple of float, default ``(2e-3, 0.05)``
        Standard deviations added to the initial ``(y, θ)`` covariance, m and rad.

    Attributes
    ----------
    covariance : ndarray, shape ``(N, 2, 2)``
        Posterior covariance of every trajectory.
    """

    def __init__(self, initialiser: NonlinearEstimator, speed: float, *,
                 measurement_noise: float = 0.0, model_noise: float = 1e-6,
                 process_noise: float = 0.02, lateral_process_noise: float = 3e-4,
                 initial_std: tuple[float, float] = (2e-3, 0.05)) -> None:
        if not isinstance(initialiser, NonlinearEstimator):
            raise ParameterError("initialiser", type(initialiser).__name__,
                                 "must be a NonlinearEstimator")
        self.initialiser = initialiser
        self.image_map: ImageMap = initialiser.image_map
        self.receptors = self.image_map.receptors
        self.speed = check_positive("speed", speed)
        self.measurement_noise = check_nonnegative("measurement_noise", measurement_noise)
        self.model_noise = check_positive("model_noise", model_noise)
        self.variance = self.measurement_noise**2 + self.model_noise**2
        self.process_noise = check_nonnegative("process_noise", process_noise)
        self.lateral_process_noise = check_nonnegative("lateral_process_noise",
                                                       lateral_process_noise)
        prior = as_finite_array("initial_std", initial_std).reshape(-1)
        if prior.shape != (2,) or np.any(prior <= 0):
            raise ParameterError("initial_std", initial_std, "must be two positive standard "
                                 "deviations (m, rad)")
        self.initial_std = prior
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

    def _process_covariance(self, dt: float) -> np.ndarray:
        U, q = self.speed, self.process_noise**2
        Q = q * np.array([[U * U * dt**3 / 3.0, 0.5 * U * dt * dt], [0.5 * U * dt * dt, dt]])
        Q[0, 0] += self.lateral_process_noise**2 * dt
        return Q

    def _start(self, images: np.ndarray, rows: np.ndarray) -> np.ndarray:
        states, covariance = self.initialiser.solve(images)
        floor = np.diag(self.initial_std**2)
        self._mean[rows] = states
        self._covariance[rows] = covariance + floor
        self._started[rows] = True
        return states

    def _estimate(self, images: np.ndarray, dt: float, index: np.ndarray,
                  previous_commands: np.ndarray) -> np.ndarray:
        out = np.empty((index.size, 2))
        new = ~self._started[index]
        if new.any():
            out[new] = self._start(images[new], index[new])
        old = ~new
        if not old.any():
            return out
        rows = index[old]
        mean, cov = self._mean[rows], self._covariance[rows]
        # predict through the unicycle
        points = relative_step(_sigma_points(mean, cov), previous_commands[old][:, None],
                               self.speed, dt)
        mean = np.einsum("s,ksi->ki", _WEIGHTS, points)
        d = points - mean[:, None]
        cov = np.einsum("s,ksi,ksj->kij", _WEIGHTS, d, d) + self._process_covariance(dt)
        # update with the image
        points = _sigma_points(mean, cov)
        predicted = self.image_map.images(points)  # (K, 5, m)
        z = np.einsum("s,ksm->km", _WEIGHTS, predicted)
        dz = predicted - z[:, None]
        dx = points - mean[:, None]
        S = np.einsum("s,ksm,ksn->kmn", _WEIGHTS, dz, dz) + self.variance * np.eye(
            self.receptors)
        Pxz = np.einsum("s,ksi,ksm->kim", _WEIGHTS, dx, dz)
        gain = np.swapaxes(np.linalg.solve(S, np.swapaxes(Pxz, 1, 2)), 1, 2)  # (K, 2, m)
        mean = mean + np.einsum("kim,km->ki", gain, images[old] - z)
        cov = cov - gain @ S @ np.swapaxes(gain, 1, 2)
        cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
        mean = self.image_map.clip(mean)
        self._mean[rows] = mean
        self._covariance[rows] = cov
        out[old] = mean
        return out

    def __repr__(self) -> str:
        return (f"UnscentedKalman(U={self.speed:g}, measurement_noise="
                f"{self.measurement_noise:g}, process_noise={self.process_noise:g})")
