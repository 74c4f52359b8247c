"""What every estimator of this package shares: argument checks and per-trajectory state."""

from __future__ import annotations

import numpy as np

from .._validation import check_positive
from ..errors import ParameterError


class BatchedEstimator:
    """Base of the stateful estimators: ``reset(count)`` and the checks of ``estimate``.

    Subclasses set :attr:`receptors` and implement ``_reset(count)`` and ``_estimate(images,
    dt, index, previous_commands) -> (K, 2)``.
    """

    receptors: int
    _count: int = 0

    @property
    def count(self) -> int:
        """Number of trajectories since the last :meth:`reset` (0 before any)."""
        return self._count

    @property
    def uncertainty(self) -> np.ndarray:
        """Standard deviations of each trajectory's estimate ``(N, 2)``: ``σ_y`` (m), ``σ_θ`` (rad).

        The square roots of the diagonal of the subclass's ``covariance`` ``(N, 2, 2)`` (the
        filter's posterior, or the least-squares covariance of the last estimate); NaN where a
        trajectory has none.
        """
        covariance = np.asarray(self.covariance, dtype=float)  # type: ignore[attr-defined]
        variances = np.diagonal(covariance, axis1=1, axis2=2)
        return np.sqrt(np.clip(variances, 0.0, None))

    def reset(self, count: int) -> None:
        """Forget all state and prepare for ``count`` trajectories.

        Parameters
        ----------
        count : int
            Number of trajectories stepped together.
        """
        if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
            raise ParameterError("count", count, "must be a positive integer")
        self._count = int(count)
        self._reset(self._count)

    def _reset(self, count: int) -> None:  # pragma: no cover - overridden
        raise NotImplementedError

    def _estimate(self, images: np.ndarray, dt: float, index: np.ndarray,
                  previous_commands: np.ndarray) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def estimate(self, images: np.ndarray, *, dt: float, index: np.ndarray,
                 previous_commands: np.ndarray) -> np.ndarray:
        """Estimate the relative states of the trajectories ``index`` and advance their state.

        Parameters
        ----------
        images : ndarray, shape ``(K, m)``
            Electric images, V.
        dt : float
            Control period, s.
        index : ndarray of int, shape ``(K,)``
            Which trajectories the rows belong to.
        previous_commands : ndarray, shape ``(K,)``
            Limited turn rate applied over the last period, rad/s (0 at the first step).

        Returns
        -------
        ndarray, shape ``(K, 2)``
            ``[ŷ (m), θ̂ (rad)]``.
        """
        if self._count == 0:
            raise ParameterError("estimator", "not reset", "call reset(count) before estimate()")
        images = np.asarray(images, dtype=float)
        if images.ndim != 2 or images.shape[1] != self.receptors:
            raise ParameterError("images", f"array of shape {images.shape}",
                                 f"must have shape (K, {self.receptors})")
        if not np.all(np.isfinite(images)):
            raise ParameterError("images", f"array of shape {images.shape}",
                                 "contains NaN or infinite values")
        index = np.asarray(index)
        if index.ndim != 1 or index.dtype.kind not in "iu" or index.shape[0] != images.shape[0]:
            raise ParameterError("index", f"array of shape {index.shape}",
                                 "must be one integer trajectory number per image")
        if index.size and (index.min() < 0 or index.max() >= self._count):
            raise ParameterError("index", index.tolist(), f"must lie in 0 … {self._count - 1}")
        commands = np.asarray(previous_commands, dtype=float).reshape(index.shape)
        dt = check_positive("dt", dt)
        if index.size == 0:
            return np.zeros((0, 2))
        return self._estimate(images, dt, index, commands)
