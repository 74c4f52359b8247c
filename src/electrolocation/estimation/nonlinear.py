"""``"nonlinear"``: least squares on the field model's image map, started from WFI.

For each reading ``Φ`` the estimate is

    q̂ = argmin_q ‖Φ − h(q)‖²,   q = (y, θ),

with ``h`` the design model's image at the relative state ``q`` (an :class:`ImageMap`), solved
by Levenberg–Marquardt (Gauss–Newton steps ``(JᵀJ + λ diag JᵀJ) δ = Jᵀ r`` with the damping
``λ`` divided by 3 after a step that lowers the residual and multiplied by 4 after one that does
not). Because the image map is inverted rather than linearised, the estimate stays right up to
the walls, where WFI's linear estimate runs away (θ̂ of hundreds of degrees for a true 8°).

Starts: the WFI estimate (clamped to the tabulated lateral range and to ``|θ| ≤ π/2``), the
previous estimate of the trajectory (``warm_start``), and the nearest point of a coarse grid of
tabulated images (a tabulated inverse); the converged solution with the smallest residual wins.
The estimate is memoryless apart from the warm start.

Assumptions: those of :class:`ImageMap` (an environment invariant along the operating heading,
the design model right) and white, equal image noise on every receptor (unweighted least
squares). ``covariance`` is the Gauss–Newton ``σ² (JᵀJ)⁻¹`` at the solution, with ``σ`` the
image noise (or ``model_noise`` without any).

Cost: per reading, ``3 × iterations`` interpolations of ``h`` and its Jacobian (tens of µs per
trajectory for batches; dominated by NumPy call overhead for one trajectory).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_int_at_least, check_nonnegative, check_positive
from ..errors import ParameterError
from ..wfi import Estimator as WfiEstimator
from ._base import BatchedEstimator
from .model import ImageMap

__all__ = ["NonlinearEstimator", "least_squares_states"]


def _solve2(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve the 2×2 systems ``A x = b`` batched: ``A (..., 2, 2)``, ``b (..., 2)``."""
    det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    det = np.where(np.abs(det) > 0.0, det, np.finfo(float).tiny)
    x0 = (A[..., 1, 1] * b[..., 0] - A[..., 0, 1] * b[..., 1]) / det
    x1 = (A[..., 0, 0] * b[..., 1] - A[..., 1, 0] * b[..., 0]) / det
    return np.stack([x0, x1], axis=-1)


def least_squares_states(image_map: ImageMap, images: np.ndarray, starts: np.ndarray, *,
                         iterations: int = 12, tolerance: float = 1e-6
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Levenberg–Marquardt fits of ``h(q)`` to images, from several starts each.

    Parameters
    ----------
    image_map : ImageMap
        The measurement function ``h``.
    images : ndarray, shape ``(K, m)``
        Readings, V.
    starts : ndarray, shape ``(K, S, 2)``
        Starting states ``(y, θ)`` per reading, m and rad.
    iterations : int, default 12
        Damped Gauss–Newton steps.
    tolerance : float, default 1e-6
        Steps stop once every reading's last accepted step lowered the cost by less than this
        fraction (or its damping has grown past 10⁴ with steps rejected).

    Returns
    -------
    states : ndarray, shape ``(K, 2)``
        The best solution of each reading (θ wrapped to ``(−π, π]``).
    cost : ndarray, shape ``(K,)``
        Its residual ``‖Φ − h(q̂)‖²``, V².
    jacobian : ndarray, shape ``(K, m, 2)``
        ``∂h/∂q`` there.
    """
    images = np.asarray(images, dtype=float)
    starts = np.asarray(starts, dtype=float)
    k, s = starts.shape[:2]
    q = image_map.clip(starts.reshape(k * s, 2))
    target = np.repeat(images, s, axis=0)
    h, J = image_map.linearise(q)
    r = target - h
    cost = np.einsum("nm,nm->n", r, r)
    damping = np.full(k * s, 1e-3)
    for _ in range(check_int_at_least("iterations", iterations, 0)):
        JTJ = np.einsum("nmi,nmj->nij", J, J)
        g = np.einsum("nmi,nm->ni", J, r)
        A = JTJ.copy()
        A[:, 0, 0] += damping * JTJ[:, 0, 0] + 1e-30
        A[:, 1, 1] += damping * JTJ[:, 1, 1] + 1e-30
        trial = image_map.clip(q + _solve2(A, g))
        h_new, J_new = image_map.linearise(trial)
        r_new = target - h_new
        cost_new = np.einsum("nm,nm->n", r_new, r_new)
        better = cost_new < cost
        gain = np.where(better, (cost - cost_new) / np.maximum(cost, 1e-300), 0.0)
        q = np.where(better[:, None], trial, q)
        r = np.where(better[:, None], r_new, r)
        J = np.where(better[:, None, None], J_new, J)
        cost = np.where(better, cost_new, cost)
        damping = np.where(better, damping / 3.0, damping * 4.0)
        # done: an accepted step that hardly helped, or a rejected one at heavy damping
        if np.all(np.where(better, gain < tolerance, damping > 1e4)):
            break
    cost = cost.reshape(k, s)
    best = np.argmin(cost, axis=1)
    rows = np.arange(k) * s + best
    states = q[rows]
    states[:, 1] = np.angle(np.exp(1j * states[:, 1]))
    return states, cost[np.arange(k), best], J[rows]


class NonlinearEstimator(BatchedEstimator):
    """Least-squares inversion of the image map, started from WFI (see the module notes).

    Parameters
    ----------
    image_map : ImageMap
        The design model's tabulated images about the operating point.
    wfi : electrolocation.wfi.Estimator
        The static estimator giving the first start (same receptors).
    iterations : int, default 12
        Levenberg–Marquardt steps per reading.
    warm_start : bool, default True
        Also start from the trajectory's previous estimate.
    coarse : tuple of int, default ``(21, 13)``
        Points of the coarse start grid across ``y`` (spaced like the map's grid, denser near
        the walls) and over ``|θ| ≤ π/2`` (``(0, 0)``: none).
    measurement_noise : float, default 0
        White image noise per receptor, V RMS (for :attr:`covariance` only).
    model_noise : float, default 1e-6
        Image error of the model and its interpolation, V RMS (added to it).

    Attributes
    ----------
    covariance : ndarray, shape ``(N, 2, 2)``
        Gauss–Newton covariance of each trajectory's last estimate.
    """

    def __init__(self, image_map: ImageMap, wfi: WfiEstimator, *, iterations: int = 12,
                 warm_start: bool = True, coarse: tuple[int, int] = (21, 13),
                 measurement_noise: float = 0.0, model_noise: float = 1e-6) -> None:
        if not isinstance(image_map, ImageMap):
            raise ParameterError("image_map", type(image_map).__name__, "must be an ImageMap")
        if not isinstance(wfi, WfiEstimator):
            raise ParameterError("wfi", type(wfi).__name__,
                                 "must be an electrolocation.wfi.Estimator")
        if wfi.receptors != image_map.receptors:
            raise ParameterError("wfi", wfi.receptors,
                                 f"must expect the map's {image_map.receptors} receptors")
        self.image_map = image_map
        self.wfi = wfi
        self.receptors = image_map.receptors
        self.iterations = check_int_at_least("iterations", iterations, 1)
        self.warm_start = bool(warm_start)
        ny, nt = (int(c) for c in coarse)
        if (ny, nt) != (0, 0) and (ny < 2 or nt < 2):
            raise ParameterError("coarse", coarse, "must be (0, 0) or at least 2 points each")
        if ny:
            low, high = image_map.lateral_range
            # denser near the walls, where the images change fastest (as the map's own grid)
            lateral = 0.5 * (low + high) + 0.5 * (high - low) * np.sin(
                np.linspace(-0.5 * np.pi, 0.5 * np.pi, ny))
            grid = np.stack(np.meshgrid(lateral,
                                        np.linspace(-0.5 * np.pi, 0.5 * np.pi, nt),
                                        indexing="ij"), axis=-1).reshape(-1, 2)
            self._grid = grid
            self._grid_images = image_map.images(grid)
        else:
            self._grid = np.zeros((0, 2))
            self._grid_images = np.zeros((0, self.receptors))
        sigma = np.hypot(check_nonnegative("measurement_noise", measurement_noise),
                         check_positive("model_noise", model_noise))
        self.noise = float(sigma)
        self._last = np.zeros((0, 2))
        self._covariance = np.zeros((0, 2, 2))

    @property
    def covariance(self) -> np.ndarray:
        """Gauss–Newton covariance of every trajectory's last estimate, ``(N, 2, 2)``."""
        return self._covariance.copy()

    def _reset(self, count: int) -> None:
        self._last = np.full((count, 2), np.nan)
        self._covariance = np.full((count, 2, 2), np.nan)

    def starts(self, images: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
        """The starting states of each reading.

        Parameters
        ----------
        images : ndarray, shape ``(K, m)``
            Readings, V.
        previous : ndarray, shape ``(K, 2)``, optional
            Previous estimates (NaN rows: none).

        Returns
        -------
        ndarray, shape ``(K, S, 2)``
            WFI (clamped), the coarse-grid point, and the previous estimate where there is one
            (else WFI again).
        """
        wfi = self.image_map.clip(self.wfi(images))
        wfi[:, 1] = np.clip(wfi[:, 1], -0.5 * np.pi, 0.5 * np.pi)
        starts = [wfi]
        if self._grid.shape[0]:
            distance = (np.einsum("km,km->k", images, images)[:, None]
                        - 2.0 * images @ self._grid_images.T
                        + np.einsum("gm,gm->g", self._grid_images, self._grid_images)[None, :])
            starts.append(self._grid[np.argmin(distance, axis=1)])
        if previous is not None and self.warm_start:
            starts.append(np.where(np.isfinite(previous), previous, wfi))
        return np.stack(starts, axis=1)

    def solve(self, images: np.ndarray, previous: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
        """Memoryless estimates and their covariance (no state touched).

        Parameters
        ----------
        images : ndarray, shape ``(K, m)``
            Readings, V.
        previous : ndarray, shape ``(K, 2)``, optional
            Extra starts (NaN rows: none).

        Returns
        -------
        states : ndarray, shape ``(K, 2)``
            ``[ŷ (m), θ̂ (rad)]``.
        covariance : ndarray, shape ``(K, 2, 2)``
            ``σ² (JᵀJ)⁻¹``.
        """
        images = np.asarray(images, dtype=float)
        states, _, J = least_squares_states(self.image_map, images,
                                            self.starts(images, previous),
                                            iterations=self.iterations)
        JTJ = np.einsum("kmi,kmj->kij", J, J) + 1e-30 * np.eye(2)
        return states, self.noise**2 * np.linalg.inv(JTJ)

    def _estimate(self, images: np.ndarray, dt: float, index: np.ndarray,
                  previous_commands: np.ndarray) -> np.ndarray:
        states, covariance = self.solve(images, self._last[index])
        self._last[index] = states
        self._covariance[index] = covariance
        return states.copy()

    def __repr__(self) -> str:
        return (f"NonlinearEstimator({self.image_map!r}, iterations={self.iterations}, "
                f"warm_start={self.warm_start})")
