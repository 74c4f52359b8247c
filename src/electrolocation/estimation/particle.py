"""``"particle"``: a bootstrap particle filter on the relative states with the image map.

Each trajectory carries ``particles`` weighted states ``(y, θ)``. Every period they move by the
commanded turn rate (:func:`~.model.relative_step`) plus white turn-rate and lateral noise drawn
per particle (the filter's only proposal: the motion model), are weighted by the Gaussian
likelihood of the reading ``exp(−‖Φ − h(x)‖² / 2σ²)`` with ``σ² = measurement_noise² +
model_noise²`` per receptor, and are resampled with **systematic** resampling (one uniform draw
per trajectory) whenever the effective sample size ``1 / Σ w²`` falls below
``resample_threshold × particles``. The estimate is the weighted mean, and ``covariance`` the
weighted covariance.

Initialisation: the first reading of a trajectory is inverted by least squares
(:class:`~.nonlinear.NonlinearEstimator`) and the particles drawn around it from a Gaussian
with its Gauss–Newton covariance plus ``diag(initial_std²)``; with ``initialiser=None`` they
are drawn uniformly over the tabulated lateral range and ``|θ| ≤ π/2`` instead (a global, but
slow to converge, start).

Random numbers: every trajectory draws from its own generator, spawned at each :meth:`reset`
from a seed taken once from the ``rng`` given at construction, so a reset replays the same
draws and trajectories do not depend on which others are stepped with them.

Assumptions: those of the image map and the unicycle (see :mod:`.ukf`). With little image
noise the likelihood is far narrower than the particle cloud, and the accuracy is set by
``model_noise`` and the particle count rather than by the noise.

Cost: ``particles`` image-map evaluations per trajectory and period.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_finite_array, check_int_at_least, check_nonnegative, check_positive
from ..errors import ParameterError
from ._base import BatchedEstimator
from .model import ImageMap, relative_step
from .nonlinear import NonlinearEstimator

__all__ = ["ParticleFilter", "systematic_resample"]


def systematic_resample(weights: np.ndarray, offset: float) -> np.ndarray:
    """Indices of a systematic resample: ``P`` points ``(offset + i) / P`` on the weights' CDF.

    Parameters
    ----------
    weights : ndarray, shape ``(P,)``
        Normalised weights (sum 1).
    offset : float
        One uniform draw in ``[0, 1)``.

    Returns
    -------
    ndarray of int, shape ``(P,)``
        Chosen particles (sorted); particle ``i`` appears ``⌊P w_i⌋`` or ``⌈P w_i⌉`` times.
    """
    count = weights.shape[0]
    positions = (offset + np.arange(count)) / count
    cumulative = np.cumsum(weights)
    cumulative[-1] = 1.0
    return np.searchsorted(cumulative, positions, side="right").clip(0, count - 1)


class ParticleFilter(BatchedEstimator):
    """Particle filter on ``(y, θ)`` with the image map as measurement (see module notes).

    Parameters
    ----------
    image_map : ImageMap
        The measurement function.
    speed : float
        Forward speed ``U``, m/s.
    rng : numpy.random.Generator
        Source of the filter's seed (one draw, at construction).
    particles : int, default 256
        Particles per trajectory.
    initialiser : NonlinearEstimator, optional
        Inverts a trajectory's first reading (default: none, a uniform prior).
    measurement_noise : float, default 0
        White image noise per receptor, V RMS.
    model_noise : float, default 2e-6
        Error of the model and its interpolation, V RMS per receptor.
    process_noise : float, default 0.02
        Turn-rate noise density, rad·s^-1/2 (small: in simulation the commanded turn rate
        is executed exactly; raise it where the vehicle's motion is less certain, e.g. a
        stage with latency).
    lateral_process_noise : float, default 3e-4
        Lateral noise density, m·s^-1/2.
    initial_std : tuple of float, default ``(2e-3, 0.05)``
        Smallest spread of the initial particles about the first inversion, m and rad.
    resample_threshold : float, default 0.5
        Resample when the effective sample size is below this fraction of ``particles``.

    Attributes
    ----------
    covariance : ndarray, shape ``(N, 2, 2)``
        Weighted particle covariance of every trajectory.
    """

    def __init__(self, image_map: ImageMap, speed: float, *, rng: np.random.Generator,
                 particles: int = 256, initialiser: NonlinearEstimator | None = None,
                 measurement_noise: float = 0.0, model_noise: float = 2e-6,
                 process_noise: float = 0.02, lateral_process_noise: float = 3e-4,
                 initial_std: tuple[float, float] = (2e-3, 0.05),
                 resample_threshold: float = 0.5) -> None:
        if not isinstance(image_map, ImageMap):
            raise ParameterError("image_map", type(image_map).__name__, "must be an ImageMap")
        if not isinstance(rng, np.random.Generator):
            raise ParameterError("rng", type(rng).__name__, "must be a numpy.random.Generator")
        if initialiser is not None and not isinstance(initialiser, NonlinearEstimator):
            raise ParameterError("initialiser", type(initialiser).__name__,
                                 "must be a NonlinearEstimator or None")
        self.image_map = image_map
        self.receptors = image_map.receptors
        self.speed = check_positive("speed", speed)
        self.particles = check_int_at_least("particles", particles, 2)
        self.initialiser = initialiser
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
        threshold = check_nonnegative("resample_threshold", resample_threshold)
        if threshold > 1.0:
            raise ParameterError("resample_threshold", resample_threshold, "must be in [0, 1]")
        self.resample_threshold = threshold
        self.seed = int(rng.integers(0, 2**63 - 1))
        self._states = np.zeros((0, self.particles, 2))
        self._log_weights = np.zeros((0, self.particles))
        self._started = np.zeros(0, dtype=bool)
        self._rngs: list[np.random.Generator] = []
        self._covariance = np.zeros((0, 2, 2))

    @property
    def covariance(self) -> np.ndarray:
        """Weighted particle covariance of every trajectory, shape ``(N, 2, 2)``."""
        return self._covariance.copy()

    def _reset(self, count: int) -> None:
        children = np.random.SeedSequence(self.seed).spawn(count)
        self._rngs = [np.random.default_rng(child) for child in children]
        self._states = np.zeros((count, self.particles, 2))
        self._log_weights = np.full((count, self.particles), -np.log(self.particles))
        self._started = np.zeros(count, dtype=bool)
        self._covariance = np.full((count, 2, 2), np.nan)

    def _draw(self, rows: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
        return np.array([self._rngs[i].standard_normal(shape) for i in rows])

    def _initial(self, images: np.ndarray, rows: np.ndarray) -> np.ndarray:
        if self.initialiser is not None:
            centre, covariance = self.initialiser.solve(images)
            root = np.linalg.cholesky(covariance + np.diag(self.initial_std**2))
            unit = self._draw(rows, (self.particles, 2))
            return centre[:, None, :] + np.einsum("kij,kpj->kpi", root, unit)
        low, high = self.image_map.lateral_range
        unit = np.array([self._rngs[i].random((self.particles, 2)) for i in rows])
        return np.stack([low + (high - low) * unit[..., 0],
                         np.pi * (unit[..., 1] - 0.5)], axis=-1)

    def _estimate(self, images: np.ndarray, dt: float, index: np.ndarray,
                  previous_commands: np.ndarray) -> np.ndarray:
        started = self._started[index]
        states = self._states[index]
        log_w = self._log_weights[index]
        new = ~started
        if new.any():
            states[new] = self._initial(images[new], index[new])
            log_w[new] = -np.log(self.particles)
        if started.any():
            moved = index[started]
            noise = self._draw(moved, (self.particles, 2))
            turn = (previous_commands[started][:, None]
                    + self.process_noise / np.sqrt(dt) * noise[..., 1])
            stepped = relative_step(states[started], turn, self.speed, dt)
            stepped[..., 0] += self.lateral_process_noise * np.sqrt(dt) * noise[..., 0]
            states[started] = stepped
        states = self.image_map.clip(states)
        residual = images[:, None, :] - self.image_map.images(states)
        log_w = log_w - 0.5 * np.einsum("kpm,kpm->kp", residual, residual) / self.variance
        log_w -= log_w.max(axis=1, keepdims=True)
        weights = np.exp(log_w)
        weights /= weights.sum(axis=1, keepdims=True)
        mean = np.einsum("kp,kpi->ki", weights, states)
        d = states - mean[:, None]
        self._covariance[index] = np.einsum("kp,kpi,kpj->kij", weights, d, d)
        ess = 1.0 / np.einsum("kp,kp->k", weights, weights)
        log_w = np.log(np.maximum(weights, 1e-300))
        for row in np.flatnonzero(ess < self.resample_threshold * self.particles):
            chosen = systematic_resample(weights[row], float(self._rngs[index[row]].random()))
            states[row] = states[row, chosen]
            log_w[row] = -np.log(self.particles)
        self._states[index] = states
        self._log_weights[index] = log_w
        self._started[index] = True
        return mean

    def __repr__(self) -> str:
        return (f"ParticleFilter(particles={self.particles}, resampling='systematic', "
                f"measurement_noise={self.measurement_noise:g})")
