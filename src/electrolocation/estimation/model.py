"""The measurement model of the model-based estimators: a tabulated image map ``h(y, θ)``.

The nonlinear, unscented and particle estimators compare readings with the field model's image
at candidate relative states. Calling the model for every candidate (hundreds of particles per
trajectory per period) would cost milliseconds per call, so :class:`ImageMap` tabulates the
model once on a grid of relative states about the operating point and interpolates it with a
tensor-product cubic B-spline: values and exact derivatives of the interpolant, for any batch
of states, in one vectorised gather.

Assumptions: the environment is invariant along the operating heading (a straight tunnel, a
plane wall), so the image depends on the relative states ``(y, θ)`` only (``y`` to the left of
the operating pose, m; ``θ`` the heading offset, rad — :func:`electrolocation.wfi.
relative_poses`). The heading axis is periodic (the whole circle is tabulated); the lateral
axis spans the poses whose sensor disc keeps at least ``margin`` from every boundary, on a grid
that is uniform in ``u = arcsin(y / Y)`` (denser near the walls, where the image is steep).
Lateral states outside it are clamped to it.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import spline_filter1d

from .._validation import as_finite_array, check_int_at_least, check_positive
from ..errors import DesignError, ParameterError
from ..field.base import FieldModel
from ..geometry import Pose, as_pose
from ..sensor import RingSensor
from ..wfi import relative_poses

__all__ = ["ImageMap", "relative_step"]


def relative_step(states: np.ndarray, turn_rates: np.ndarray, speed: float,
                  dt: float) -> np.ndarray:
    """Advance relative states of a unicycle along a straight reference over ``dt``.

    Exact for a turn rate held over the period: ``θ⁺ = θ + u dt`` and
    ``y⁺ = y + (U/u)(cos θ − cos θ⁺)`` (``y + U dt sin θ`` as ``u → 0``).

    Parameters
    ----------
    states : ndarray, shape ``(..., 2)``
        ``(y, θ)``, m and rad.
    turn_rates : ndarray, shape ``(...)``
        Turn rate held over the period, rad/s (broadcast against the states' batch).
    speed : float
        Forward speed ``U``, m/s.
    dt : float
        Period, s.

    Returns
    -------
    ndarray, shape ``(..., 2)``
        The states after ``dt``.
    """
    states = np.asarray(states, dtype=float)
    u = np.broadcast_to(np.asarray(turn_rates, dtype=float), states.shape[:-1])
    theta = states[..., 1]
    turn = u * dt
    # (cos θ − cos(θ + φ)) / φ = sin(θ + φ/2) · sinc(φ/2), with sinc(x) = sin x / x
    half = 0.5 * turn
    lateral = speed * dt * np.sin(theta + half) * np.sinc(half / np.pi)
    return np.stack([states[..., 0] + lateral, theta + turn], axis=-1)


def _lateral_limit(model: FieldModel, sensor: RingSensor, point: Pose, sign: float,
                   margin: float, cap: float) -> float:
    """Largest ``|y|`` on one side with clearance ≥ ``margin`` (bisection, assumes monotone)."""

    def gap(y: float) -> float:
        pose = relative_poses(point, np.array([sign * y, 0.0]))
        return float(model.clearance(pose.as_array(), sensor.radius))

    if gap(0.0) <= margin:
        raise DesignError(f"the operating point has a clearance below margin = {margin:g} m")
    low, high = 0.0, cap
    if gap(high) >= margin:
        return high
    for _ in range(60):
        middle = 0.5 * (low + high)
        if gap(middle) >= margin:
            low = middle
        else:
            high = middle
    return low


class ImageMap:
    """Field-model images at relative states, tabulated and interpolated (see module notes).

    Parameters
    ----------
    model : FieldModel
        The model the estimators believe in (the design model).
    sensor : RingSensor
        The sensor.
    operating_point : Pose or array_like ``(x, y, θ)``, default ``(0, 0, 0)``
        The pose the relative states are measured from.
    margin : float, default 2e-3
        Smallest clearance (m) of the tabulated poses.
    lateral_cap : float, default 0.5
        Largest ``|y|`` tabulated on a side with no boundary (a single wall), m.
    lateral_points : int, default 101
        Grid points across ``y``.
    heading_points : int, default 180
        Grid points around the circle of ``θ``.

    Attributes
    ----------
    lateral_range : tuple of float
        ``(y_min, y_max)`` tabulated, m.
    receptors : int
        ``m``.
    """

    def __init__(self, model: FieldModel, sensor: RingSensor,
                 operating_point: Pose | object = (0.0, 0.0, 0.0), *, margin: float = 2e-3,
                 lateral_cap: float = 0.5, lateral_points: int = 101,
                 heading_points: int = 180) -> None:
        if not isinstance(model, FieldModel):
            raise ParameterError("model", type(model).__name__, "must be a FieldModel")
        if not isinstance(sensor, RingSensor):
            raise ParameterError("sensor", type(sensor).__name__, "must be a RingSensor")
        point = as_pose(operating_point, parameter="operating_point")
        if point.shape != ():
            raise ParameterError("operating_point", point.as_array().tolist(), "must be one pose")
        margin = check_positive("margin", margin)
        cap = check_positive("lateral_cap", lateral_cap)
        ny = check_int_at_least("lateral_points", lateral_points, 8)
        nt = check_int_at_least("heading_points", heading_points, 8)
        self.model = model
        self.sensor = sensor
        self.operating_point = point
        self.receptors = sensor.receptors
        low = -_lateral_limit(model, sensor, point, -1.0, margin, cap)
        high = _lateral_limit(model, sensor, point, 1.0, margin, cap)
        self.lateral_range = (low, high)
        # y = c + h sin(u), u uniform on [-π/2, π/2]
        self._centre = 0.5 * (low + high)
        self._half = 0.5 * (high - low)
        self._du = np.pi / (ny - 1)
        self._dt = 2.0 * np.pi / nt
        u = -0.5 * np.pi + self._du * np.arange(ny)
        ys = self._centre + self._half * np.sin(u)
        ts = self._dt * np.arange(nt)
        grid = np.stack(np.meshgrid(ys, ts, indexing="ij"), axis=-1).reshape(-1, 2)
        images = np.asarray(model.image(sensor, relative_poses(point, grid).as_array()))
        table = images.reshape(ny, nt, self.receptors)
        coefficients = spline_filter1d(table, order=3, axis=0, mode="mirror")
        coefficients = spline_filter1d(coefficients, order=3, axis=1, mode="grid-wrap")
        padded = np.pad(coefficients, ((1, 2), (0, 0), (0, 0)), mode="reflect")
        self._coefficients = np.pad(padded, ((0, 0), (1, 2), (0, 0)), mode="wrap")
        self._flat = self._coefficients.reshape(-1, self.receptors)
        width = self._coefficients.shape[1]
        self._offsets = (np.arange(4)[:, None] * width + np.arange(4)[None, :]).ravel()
        self._shape = (ny, nt)

    def clip(self, states: np.ndarray) -> np.ndarray:
        """States with ``y`` clamped to :attr:`lateral_range`.

        Parameters
        ----------
        states : ndarray, shape ``(..., 2)``
            ``(y, θ)``, m and rad.

        Returns
        -------
        ndarray, shape ``(..., 2)``
        """
        states = np.array(states, dtype=float)
        states[..., 0] = np.clip(states[..., 0], *self.lateral_range)
        return states

    def _weights(self, states: np.ndarray, derivatives: bool):
        y = np.clip(states[..., 0], *self.lateral_range)
        s = np.clip((y - self._centre) / self._half, -1.0, 1.0)
        u = (np.arcsin(s) + 0.5 * np.pi) / self._du
        ny, nt = self._shape
        iy = np.clip(np.floor(u).astype(int), 0, ny - 2)
        fy = u - iy
        v = np.mod(states[..., 1], 2.0 * np.pi) / self._dt
        it = np.floor(v).astype(int) % nt
        ft = v - np.floor(v)
        wy = _basis(fy)
        wt = _basis(ft)
        if not derivatives:
            return iy, it, wy, wt, None, None
        # du/dy = 1 / (h cos u); at the clamped ends the derivative of the clamp is kept as
        # the interpolant's (no zero slope: the estimators still see the image's gradient)
        cos_u = np.sqrt(np.maximum(1.0 - s * s, 1e-12))
        dy = _basis_derivative(fy) / (self._du * self._half * cos_u)[..., None]
        dt = _basis_derivative(ft) / self._dt
        return iy, it, wy, wt, dy, dt

    def _gather(self, iy: np.ndarray, it: np.ndarray) -> np.ndarray:
        width = self._coefficients.shape[1]
        flat = (iy * width + it)[..., None] + self._offsets  # (..., 16)
        return self._flat[flat]  # (..., 16, m)

    @staticmethod
    def _combine(wa: np.ndarray, wb: np.ndarray, c: np.ndarray) -> np.ndarray:
        w = (wa[..., :, None] * wb[..., None, :]).reshape(*wa.shape[:-1], 1, 16)
        return (w @ c)[..., 0, :]

    def images(self, states: np.ndarray) -> np.ndarray:
        """Interpolated images at relative states.

        Parameters
        ----------
        states : array_like, shape ``(..., 2)``
            ``(y, θ)``, m and rad.

        Returns
        -------
        ndarray, shape ``(..., m)``
            Images, V.
        """
        states = as_finite_array("states", states, last_dim=2)
        iy, it, wy, wt, _, _ = self._weights(states, False)
        return self._combine(wy, wt, self._gather(iy, it))

    def linearise(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Images and their Jacobian at relative states.

        Parameters
        ----------
        states : array_like, shape ``(..., 2)``
            ``(y, θ)``, m and rad.

        Returns
        -------
        images : ndarray, shape ``(..., m)``
            V.
        jacobian : ndarray, shape ``(..., m, 2)``
            ``∂Φ/∂(y, θ)``, V/m and V/rad.
        """
        states = as_finite_array("states", states, last_dim=2)
        iy, it, wy, wt, dy, dt = self._weights(states, True)
        c = self._gather(iy, it)
        values = self._combine(wy, wt, c)
        d_y = self._combine(dy, wt, c)
        d_t = self._combine(wy, dt, c)
        return values, np.stack([d_y, d_t], axis=-1)

    def __repr__(self) -> str:
        low, high = self.lateral_range
        return (f"ImageMap({type(self.model).__name__}, y in [{low:.4g}, {high:.4g}] m, "
                f"grid {self._shape[0]}×{self._shape[1]})")


def _basis(t: np.ndarray) -> np.ndarray:
    """Cubic B-spline weights of the four coefficients around ``t ∈ [0, 1)``, ``(..., 4)``."""
    t2, t3 = t * t, t * t * t
    return np.stack([(1.0 - t) ** 3, 3.0 * t3 - 6.0 * t2 + 4.0,
                     -3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0, t3], axis=-1) / 6.0


def _basis_derivative(t: np.ndarray) -> np.ndarray:
    """Derivatives of :func:`_basis` with respect to ``t``, ``(..., 4)``."""
    t2 = t * t
    return np.stack([-(1.0 - t) ** 2, 3.0 * t2 - 4.0 * t,
                     -3.0 * t2 + 2.0 * t + 1.0, t2], axis=-1) / 2.0
