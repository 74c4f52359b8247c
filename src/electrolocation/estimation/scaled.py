"""The tunnel's half-width as a filter state: image maps over a family of widths, and a UKF.

A tunnel's width is rarely known, and C falls like ``a⁻⁵``: an estimator designed for one
width misjudges the states (and the loop its gain) in another. :class:`ScaledImageMap` stacks
one :class:`~.model.ImageMap` per half-width of a family (``a_j``, log-spaced) and interpolates
between widths with a cubic B-spline in the log of the free half-width ``a − R − margin`` (the
family is log-spaced in it), at the same relative
lateral position ``y / (a − R − margin)`` in each width (the lateral state is carried in
metres). :class:`ScaledUnscentedKalman`
is the unscented filter of :mod:`.ukf` on ``(y, θ, log a)``, with a random walk on ``log a``;
its first reading is located by a coarse search over the three states (21 × 13 per width) and
a least-squares refinement of the three nearest candidates.

Assumptions: a straight tunnel of unknown half-width (the family's model), centred on the
operating line; those of :mod:`.ukf` otherwise. Cost: 7 sigma points × 4 widths of image-map
evaluations per trajectory and period.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.ndimage import spline_filter1d

from .._validation import as_finite_array, check_nonnegative, check_positive
from ..errors import ParameterError
from ..field.base import FieldModel
from ..sensor import RingSensor
from ._base import BatchedEstimator
from .model import ImageMap, _basis, relative_step

__all__ = ["ScaledImageMap", "ScaledUnscentedKalman", "scaled_ukf"]

#: The images are interpolated across widths as ``a^p Φ`` (``p`` this), which varies far less
#: with ``a`` than ``Φ`` itself.
_EXPONENT = 3.0


#: The image maps' clearance margin (``ImageMap``'s default), m.
_MARGIN = 2e-3

#: Smallest posterior variances kept (m², rad², and of log a): the 16-receptor update with
#: microvolt noise can otherwise round the covariance to indefinite.
_FLOOR = np.array([1e-12, 1e-10, 1e-10])


def _positive(covariance: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """Covariances ``(K, n, n)`` with their eigenvalues raised to at least ``min(floor)``."""
    values, vectors = np.linalg.eigh(covariance)
    values = np.maximum(values, floor.min())
    return np.einsum("kij,kj,klj->kil", vectors, values, vectors)


class ScaledImageMap:
    """Images at ``(y, θ, a)``: one image map per half-width, interpolated across widths.

    Parameters
    ----------
    factory : callable
        ``half_width (m) -> FieldModel`` of a tunnel centred on ``y = 0`` along ``x``.
    sensor : RingSensor
        The sensor.
    half_widths : array_like, shape ``(W,)``
        The family, m: at least 4, log-spaced in the free half-width ``a − R − 2 mm``
        (as :func:`scaled_ukf` makes it).
    lateral_points, heading_points : int, default 61, 120
        Grid of each width's map.
    """

    def __init__(self, factory: Callable[[float], FieldModel], sensor: RingSensor,
                 half_widths: np.ndarray, *, lateral_points: int = 61,
                 heading_points: int = 120) -> None:
        widths = np.sort(as_finite_array("half_widths", half_widths).ravel())
        if widths.size < 4 or np.any(np.diff(widths) <= 0) or widths[0] <= sensor.radius:
            raise ParameterError("half_widths", widths.tolist(), "need at least 4 distinct "
                                 "half-widths above the sensor radius")
        self.half_widths = widths
        self.receptors = sensor.receptors
        self.maps = [ImageMap(factory(float(a)), sensor, lateral_points=lateral_points,
                              heading_points=heading_points) for a in widths]
        self._log = np.log(widths)
        self._limits = np.array([m.lateral_range[1] for m in self.maps])
        # a tunnel's free half-width is a − R − margin: affine in a (checked)
        self._gap = float(np.mean(widths - self._limits))
        if np.ptp(widths - self._limits) > 1e-6:
            raise ParameterError("factory", "models", "must be tunnels centred on y = 0 "
                                 "(free half-width a − R − margin)")
        # the family is log-spaced in the free half-width a − R − margin (steps of equal
        # relative change of what the sensor sees)
        self._free_log = np.log(widths - self._gap)
        steps = np.diff(self._free_log)
        if np.ptp(steps) > 1e-6 * steps.mean():
            raise ParameterError("half_widths", widths.tolist(), "must be log-spaced in the "
                                 "free half-width a − R − margin (see scaled_ukf)")
        self._step = float(steps.mean())
        # tables normalised by a^p (p = _EXPONENT): what is left varies slowly across widths
        stack = np.stack([m._flat * a**_EXPONENT for m, a in zip(self.maps, widths,
                                                                 strict=True)])
        # cubic B-spline coefficients across the widths (interpolating, like the maps)
        stack = spline_filter1d(stack, order=3, axis=0, mode="mirror")
        self._stack = np.pad(stack, ((1, 2), (0, 0), (0, 0)), mode="reflect")

    @property
    def log_range(self) -> tuple[float, float]:
        """``(log a_min, log a_max)`` of the family."""
        return float(self._log[0]), float(self._log[-1])

    def images(self, states: np.ndarray) -> np.ndarray:
        """Images at ``(y, θ, log a)``.

        Parameters
        ----------
        states : array_like, shape ``(..., 3)``
            ``y`` (m), ``θ`` (rad), ``log a`` (``a`` in m); ``log a`` is clamped to the family.

        Returns
        -------
        ndarray, shape ``(..., m)``
            Images, V.
        """
        states = as_finite_array("states", states, last_dim=3)
        shape = states.shape[:-1]
        flat = states.reshape(-1, 3)
        log_a = np.clip(flat[:, 2], *self.log_range)
        index = (np.log(np.exp(log_a) - self._gap) - self._free_log[0]) / self._step
        base = np.clip(np.floor(index).astype(int), 0, self._log.size - 2)
        weights = _basis(index - base)
        # the same relative lateral position in each width, y / (its free half-width): every
        # map's grid is uniform in arcsin of that, so one set of spline weights serves all
        limits = self._limits
        eta = np.clip(flat[:, 0] / (np.exp(log_a) - self._gap), -1.0, 1.0)
        first = self.maps[0]
        iy, it, wy, wt, _, _ = first._weights(np.column_stack([eta * limits[0], flat[:, 1]]),
                                              False)
        cells = (iy * first._coefficients.shape[1] + it)[:, None] + first._offsets
        spline = (wy[:, :, None] * wt[:, None, :]).reshape(-1, 1, 16)
        scale = np.exp(-_EXPONENT * log_a)[:, None]
        out = np.zeros((flat.shape[0], self.receptors))
        for offset in range(4):
            values = (spline @ self._stack[(base + offset)[:, None], cells])[:, 0, :]
            out += weights[:, offset, None] * values
        out *= scale
        return out.reshape(*shape, self.receptors)

    def clip(self, states: np.ndarray) -> np.ndarray:
        """States with ``log a`` in the family and ``y`` inside that width's tabulated range.

        Parameters
        ----------
        states : ndarray, shape ``(..., 3)``
            ``(y, θ, log a)``.

        Returns
        -------
        ndarray, shape ``(..., 3)``
        """
        states = np.array(states, dtype=float)
        states[..., 2] = np.clip(states[..., 2], *self.log_range)
        limit = np.exp(states[..., 2]) - self._gap
        states[..., 0] = np.clip(states[..., 0], -limit, limit)
        return states


class ScaledUnscentedKalman(BatchedEstimator):
    """Unscented Kalman filter on ``(y, θ, log a)`` (see the module notes).

    Parameters
    ----------
    image_map : ScaledImageMap
        The measurement function over the width family.
    speed : float
        Forward speed ``U``, m/s.
    design_half_width : float
        Prior mean of ``a``, m.
    measurement_noise : float, default 0
        White image noise per receptor, V RMS.
    model_noise : float, default 2e-6
        Error of the model and its interpolation, V RMS per receptor.
    process_noise : float, default 0.02
        Turn-rate noise density, rad·s^-1/2.
    lateral_process_noise : float, default 3e-4
        Lateral noise density, m·s^-1/2.
    scale_process_noise : float, default 0.01
        Random walk of ``log a``, s^-1/2.
    initial_std : tuple of float, default ``(5e-3, 0.1, 0.1)``
        Standard deviations of the initial ``(y, θ, log a)`` about the coarse search's point.

    Attributes
    ----------
    covariance : ndarray, shape ``(N, 2, 2)``
        Posterior covariance of ``(y, θ)``.
    half_width : ndarray, shape ``(N,)``
        Posterior mean of ``a`` of every trajectory, m.
    """

    def __init__(self, image_map: ScaledImageMap, speed: float, *, design_half_width: float,
                 measurement_noise: float = 0.0, model_noise: float = 2e-6,
                 process_noise: float = 0.02, lateral_process_noise: float = 3e-4,
                 scale_process_noise: float = 0.01,
                 initial_std: tuple[float, float, float] = (5e-3, 0.1, 0.1)) -> None:
        if not isinstance(image_map, ScaledImageMap):
            raise ParameterError("image_map", type(image_map).__name__,
                                 "must be a ScaledImageMap")
        self.image_map = image_map
        self.receptors = image_map.receptors
        self.speed = check_positive("speed", speed)
        self.design_half_width = check_positive("design_half_width", design_half_width)
        self.variance = (check_nonnegative("measurement_noise", measurement_noise) ** 2
                         + check_positive("model_noise", model_noise) ** 2)
        self.process_noise = check_nonnegative("process_noise", process_noise)
        self.lateral_process_noise = check_nonnegative("lateral_process_noise",
                                                       lateral_process_noise)
        self.scale_process_noise = check_nonnegative("scale_process_noise",
                                                     scale_process_noise)
        prior = as_finite_array("initial_std", initial_std).reshape(-1)
        if prior.shape != (3,) or np.any(prior <= 0):
            raise ParameterError("initial_std", initial_std, "must be three positive values")
        self.initial_std = prior
        family = []
        for j, a in enumerate(image_map.half_widths):
            limit = image_map.maps[j].lateral_range[1]
            ys = limit * np.sin(np.linspace(-0.5 * np.pi, 0.5 * np.pi, 21))
            grid = np.stack(np.meshgrid(ys, np.linspace(-0.5 * np.pi, 0.5 * np.pi, 13),
                                        indexing="ij"), axis=-1).reshape(-1, 2)
            family.append(np.column_stack([grid, np.full(len(grid), np.log(a))]))
        self._grid = np.concatenate(family)
        self._grid_images = image_map.images(self._grid)
        self._mean = np.zeros((0, 3))
        self._cov = np.zeros((0, 3, 3))
        self._started = np.zeros(0, dtype=bool)

    @property
    def covariance(self) -> np.ndarray:
        """Posterior covariance of ``(y, θ)`` of every trajectory, shape ``(N, 2, 2)``."""
        return self._cov[:, :2, :2].copy()

    @property
    def half_width(self) -> np.ndarray:
        """Posterior mean of the half-width of every trajectory, m, shape ``(N,)``."""
        return np.exp(self._mean[:, 2])

    def _reset(self, count: int) -> None:
        self._mean = np.tile([0.0, 0.0, np.log(self.design_half_width)], (count, 1))
        self._cov = np.repeat(np.diag(self.initial_std**2)[None], count, axis=0)
        self._started = np.zeros(count, dtype=bool)

    def _refine(self, images: np.ndarray, starts: np.ndarray, iterations: int = 15
                ) -> np.ndarray:
        """Levenberg–Marquardt on ``(y, θ, log a)`` with forward differences; best start."""
        k, count = starts.shape[:2]
        q = self.image_map.clip(starts.reshape(-1, 3))
        target = np.repeat(images, count, axis=0)
        steps = np.array([1e-5, 1e-4, 1e-4])

        def cost_of(states):
            r = target - self.image_map.images(states)
            return r, np.einsum("nm,nm->n", r, r)

        r, cost = cost_of(q)
        damping = np.full(q.shape[0], 1e-3)
        for _ in range(iterations):
            probes = self.image_map.images(q[:, None, :] + np.diag(steps)[None])
            J = (probes - (target - r)[:, None, :]) / steps[None, :, None]  # (n, 3, m)
            JTJ = np.einsum("nim,njm->nij", J, J)
            A = JTJ + damping[:, None, None] * np.einsum("nii->ni", JTJ)[:, :, None] * np.eye(3)
            delta = np.linalg.solve(A + 1e-30 * np.eye(3),
                                    np.einsum("nim,nm->ni", J, r)[..., None])[..., 0]
            trial = self.image_map.clip(q + delta)
            r_new, cost_new = cost_of(trial)
            better = cost_new < cost
            q = np.where(better[:, None], trial, q)
            r = np.where(better[:, None], r_new, r)
            cost = np.where(better, cost_new, cost)
            damping = np.where(better, damping / 3.0, damping * 4.0)
        best = np.argmin(cost.reshape(k, count), axis=1)
        return q.reshape(k, count, 3)[np.arange(k), best]

    def _sigma(self, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
        n = 3
        root = np.linalg.cholesky(n * cov + 1e-18 * np.eye(n))  # κ = 3 − n = 0
        offsets = np.swapaxes(root, 1, 2)
        return np.concatenate([mean[:, None], mean[:, None] + offsets, mean[:, None] - offsets],
                              axis=1)

    def _estimate(self, images: np.ndarray, dt: float, index: np.ndarray,
                  previous_commands: np.ndarray) -> np.ndarray:
        weights = np.array([0.0] + [1.0 / 6.0] * 6)
        new = ~self._started[index]
        if new.any():
            rows = images[new]
            distance = (np.einsum("km,km->k", rows, rows)[:, None]
                        - 2.0 * rows @ self._grid_images.T
                        + np.einsum("gm,gm->g", self._grid_images, self._grid_images)[None])
            # the three nearest tabulated states, each refined by least squares: the best wins
            nearest = np.argsort(distance, axis=1)[:, :3]
            self._mean[index[new]] = self._refine(rows, self._grid[nearest])
            self._cov[index[new]] = np.diag(self.initial_std**2)
        mean, cov = self._mean[index], self._cov[index]
        old = ~new
        if old.any():
            points = self._sigma(mean[old], cov[old])
            moved = relative_step(points[..., :2], previous_commands[old][:, None],
                                  self.speed, dt)
            points = np.concatenate([moved, points[..., 2:]], axis=-1)
            m = np.einsum("s,ksi->ki", weights, points)
            d = points - m[:, None]
            U, q = self.speed, self.process_noise**2
            Q = np.zeros((3, 3))
            Q[:2, :2] = q * np.array([[U * U * dt**3 / 3.0, 0.5 * U * dt * dt],
                                      [0.5 * U * dt * dt, dt]])
            Q[0, 0] += self.lateral_process_noise**2 * dt
            Q[2, 2] = self.scale_process_noise**2 * dt
            mean[old] = m
            cov[old] = np.einsum("s,ksi,ksj->kij", weights, d, d) + Q
        points = self.image_map.clip(self._sigma(mean, cov))
        predicted = self.image_map.images(points)
        z = np.einsum("s,ksm->km", weights, predicted)
        dz = predicted - z[:, None]
        dx = points - mean[:, None]
        S = np.einsum("s,ksm,ksn->kmn", weights, dz, dz) + self.variance * np.eye(self.receptors)
        Pxz = np.einsum("s,ksi,ksm->kim", weights, dx, dz)
        gain = np.swapaxes(np.linalg.solve(S, np.swapaxes(Pxz, 1, 2)), 1, 2)
        mean = self.image_map.clip(mean + np.einsum("kim,km->ki", gain, images - z))
        cov = cov - gain @ S @ np.swapaxes(gain, 1, 2)
        cov = _positive(0.5 * (cov + np.swapaxes(cov, 1, 2)), _FLOOR)
        self._mean[index] = mean
        self._cov[index] = cov
        self._started[index] = True
        return mean[:, :2].copy()

    def __repr__(self) -> str:
        return (f"ScaledUnscentedKalman(U={self.speed:g}, widths "
                f"{self.image_map.half_widths[0]:g}–{self.image_map.half_widths[-1]:g} m)")


def scaled_ukf(design_model: FieldModel, sensor: RingSensor, *, speed: float,
               measurement_noise: float = 0.0, operating_point=(0.0, 0.0, 0.0),
               span: tuple[float, float] = (0.5, 2.5), widths: int = 12
               ) -> ScaledUnscentedKalman:
    """The width-carrying UKF for a design tunnel: its family spans ``span`` × its half-width.

    Parameters
    ----------
    design_model : Tunnel
        The design tunnel (its other settings are kept across the family).
    sensor : RingSensor
        The sensor.
    speed : float
        Forward speed ``U``, m/s.
    measurement_noise : float, default 0
        White image noise per receptor, V RMS.
    operating_point : (float, float, float), default (0, 0, 0)
        Must be on the tunnel's centre line, heading along it.
    span : (float, float), default (0.5, 2.5)
        Smallest and largest half-width of the family, relative to the design's (log-spaced
        in the free half-width between).
    widths : int, default 12
        Number of (log-spaced) half-widths.

    Returns
    -------
    ScaledUnscentedKalman
    """
    import dataclasses

    from ..field.analytic import Tunnel
    from ..geometry import as_pose

    if not isinstance(design_model, Tunnel):
        raise ParameterError("design_model", type(design_model).__name__,
                             "the width can be a state only for a tunnel design")
    point = as_pose(operating_point, parameter="operating_point")
    if not np.allclose(point.as_array(), 0.0):
        raise ParameterError("operating_point", point.as_array().tolist(),
                             "must be the tunnel's centre line, heading 0")
    low, high = (check_positive("span", value) for value in span)
    a_m = design_model.half_width
    gap = sensor.radius + _MARGIN
    if low * a_m <= gap:
        raise ParameterError("span", span, f"the narrowest tunnel must leave the sensor room "
                             f"(half-width above {gap:g} m)")
    free = np.geomspace(low * a_m - gap, high * a_m - gap, widths)
    family = ScaledImageMap(lambda a: dataclasses.replace(design_model, half_width=a), sensor,
                            gap + free)
    return ScaledUnscentedKalman(family, speed, design_half_width=a_m,
                                 measurement_noise=measurement_noise)
