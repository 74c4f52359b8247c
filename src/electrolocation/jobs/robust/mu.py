"""Structured singular value μ: the D-scaling upper bound and a phase lower bound.

For a complex matrix ``M`` (n×n) and the set of block-diagonal perturbations
``Δ = diag(Δ₁, …, Δ_K)`` with full complex blocks ``Δ_k`` of sizes ``n_k`` (scalar blocks when
``n_k = 1``),

    μ(M) = 1 / min{ σ_max(Δ) : det(I − MΔ) = 0 },

and for every positive ``D = diag(d_k I_{n_k})`` (which commutes with every such Δ)

    μ(M) ≤ σ_max(D M D⁻¹).

:func:`mu_upper_bound` minimises the right-hand side over ``x = log d``. By Sezginer & Overton
(1990) ``σ_max(e^X M e^{−X})`` is convex in ``X`` over commuting (here diagonal) ``X``, so this is
a convex problem — but non-smooth where the largest singular value is repeated, which is
typical at the optimum. It is solved by a smoothing continuation: minimise
``(1/t)·log Σ σ_i^t`` (a log Schatten norm, smooth, an upper bound of ``log σ_max`` within
``log(n)/t``) for increasing ``t`` with L-BFGS-B, then ``log σ_max`` itself from there. A stage
is skipped while the largest singular value is well separated from the next (``σ₂ < σ₁/2``),
where ``log σ_max`` is smooth already — always the case for rank-one ``M``. The
gradient of both is closed-form from one SVD ``DMD⁻¹ = UΣVᴴ``:

    ∂ log σ_i / ∂x_k = Σ_{j ∈ block k} (|U_ji|² − |V_ji|²).

The optimiser starts from the Perron scaling of the matrix of block norms (Safonov's classical
choice, exact for rank one), or from a given scaling if that is better. Whatever the optimiser
does, the value returned is ``σ_max(DMD⁻¹)`` at the best ``D`` found, so
it is always a valid upper bound. ``x`` is kept within ±``spread`` (ratios of ``d`` up to
``e^{2·spread}``), which reducible (block-triangular) matrices need, since their optimal ``D``
lies at infinity.

The bound is exact (equals μ) for ``K ≤ 3`` full blocks (Doyle 1982), in particular for rank-one
``M = u vᵀ`` with scalar blocks, where ``μ = Σ |u_i v_i|`` — the case of a single-input loop
(:mod:`.margins`). Known closed forms: one full block, ``μ = σ_max(M)``; diagonal ``M`` with
scalar blocks, ``μ = max |m_ii|``.

:func:`mu_lower_bound` (scalar blocks): ``μ(M) = max_Q ρ(QM)`` over diagonal unitary ``Q``; any
``Q`` gives a lower bound, and a local maximisation over the phases gives a good one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from ..._validation import check_int_at_least, check_positive
from ...errors import ParameterError

__all__ = ["MuBound", "mu_lower_bound", "mu_upper_bound"]

_STAGES = (4.0, 32.0, 256.0, 2048.0)
_SEPARATED = 0.5


@dataclass(frozen=True)
class MuBound:
    """A D-scaling upper bound of μ.

    Parameters
    ----------
    value : float
        ``σ_max(D M D⁻¹)`` at the best scaling found (≥ μ).
    scaling : ndarray, shape ``(K,)``
        Positive ``d_k`` per block (normalised so that ``d₀ = 1``).
    unscaled : float
        ``σ_max(M)`` (the bound for ``D = I``; equals μ for one full block).
    """

    value: float
    scaling: np.ndarray
    unscaled: float


def _as_square(matrix: object) -> np.ndarray:
    try:
        m = np.asarray(matrix, dtype=complex)
    except (TypeError, ValueError):
        raise ParameterError("matrix", matrix, "must be a complex array") from None
    if m.ndim != 2 or m.shape[0] != m.shape[1] or m.shape[0] == 0:
        raise ParameterError("matrix", f"array of shape {m.shape}", "must be square, non-empty")
    if not np.all(np.isfinite(m)):
        raise ParameterError("matrix", f"array of shape {m.shape}", "must be finite")
    return m


def _block_index(n: int, blocks: Sequence[int] | None) -> np.ndarray:
    if blocks is None:
        return np.arange(n)
    sizes = [check_int_at_least("blocks", int(b) if isinstance(b, np.integer) else b, 1)
             for b in blocks]
    if sum(sizes) != n:
        raise ParameterError("blocks", list(blocks), f"block sizes must add up to {n}")
    return np.repeat(np.arange(len(sizes)), sizes)


def _perron_log_scaling(m: np.ndarray, index: np.ndarray, count: int) -> np.ndarray:
    """``log d`` (free part, ``d₀ = 1``) of the Perron scaling of the block-norm matrix.

    With ``P_kl = ‖M_kl‖₂`` (made irreducible by a tiny positive floor) and its right and left
    Perron vectors ``x``, ``y``, ``d_k = √(y_k / x_k)`` makes ``σ_max(DMD⁻¹)`` close to optimal
    (exactly optimal for rank-one ``M`` with scalar blocks), so the optimiser starts near the
    answer.
    """
    p = np.zeros((count, count))
    for k in range(count):
        for j in range(count):
            block = m[np.ix_(index == k, index == j)]
            p[k, j] = np.linalg.norm(block, 2)
    p += 1e-14 * max(float(p.max()), 1e-300)
    values, right = np.linalg.eig(p)
    x = np.abs(right[:, np.argmax(values.real)].real)
    values, left = np.linalg.eig(p.T)
    y = np.abs(left[:, np.argmax(values.real)].real)
    logs = 0.5 * (np.log(np.maximum(y, 1e-300)) - np.log(np.maximum(x, 1e-300)))
    return logs[1:] - logs[0]


def mu_upper_bound(
    matrix: np.ndarray,
    blocks: Sequence[int] | None = None,
    *,
    initial_scaling: np.ndarray | None = None,
    spread: float = 12.0,
) -> MuBound:
    """D-scaling upper bound of μ for full complex blocks (see the module notes).

    Parameters
    ----------
    matrix : array_like, shape ``(n, n)``
        Complex matrix ``M`` (any units: μ scales with ``M``).
    blocks : sequence of int, optional
        Sizes of the full complex blocks of Δ along the diagonal (adding up to ``n``). Default:
        ``n`` independent complex scalars.
    initial_scaling : array_like, shape ``(K,)``, optional
        Starting ``d_k`` (e.g. from a neighbouring frequency).
    spread : float, default 12
        Bound on ``|log d_k|``.

    Returns
    -------
    MuBound
    """
    m = _as_square(matrix)
    spread = check_positive("spread", spread)
    index = _block_index(m.shape[0], blocks)
    count = int(index.max()) + 1
    unscaled = float(np.linalg.norm(m, 2))
    if count == 1 or unscaled == 0.0:
        return MuBound(value=unscaled, scaling=np.ones(count), unscaled=unscaled)
    norm = m / unscaled
    indicator = np.zeros((count, m.shape[0]))
    indicator[index, np.arange(m.shape[0])] = 1.0

    def scaled(x_free: np.ndarray) -> np.ndarray:
        x = np.concatenate([[0.0], x_free])[index]
        return np.exp(x)[:, None] * norm * np.exp(-x)[None, :]

    def smooth(x_free: np.ndarray, t: float) -> tuple[float, np.ndarray]:
        u, s, vh = np.linalg.svd(scaled(x_free))
        logs = np.log(np.maximum(s, 1e-300))
        if np.isinf(t):
            weights = np.zeros_like(s)
            weights[0] = 1.0
            value = logs[0]
        else:
            z = t * (logs - logs[0])
            e = np.exp(z)
            value = logs[0] + np.log(e.sum()) / t
            weights = e / e.sum()
        # ∂ log σ_i/∂x_j = |U_ji|² − |V_ji|²  (V = vhᴴ)
        per_entry = (np.abs(u) ** 2 - np.abs(vh.conj().T) ** 2) @ weights
        return float(value), (indicator @ per_entry)[1:]

    starts = [np.clip(_perron_log_scaling(norm, index, count), -spread, spread)]
    if initial_scaling is not None:
        d = np.asarray(initial_scaling, dtype=float)
        if d.shape != (count,) or np.any(~np.isfinite(d)) or np.any(d <= 0.0):
            raise ParameterError("initial_scaling", d.tolist(), f"must be {count} positive values")
        starts.append(np.clip(np.log(d[1:] / d[0]), -spread, spread))
    values = [float(np.linalg.norm(scaled(x), 2)) for x in starts]
    x_free = starts[int(np.argmin(values))]
    bounds = [(-spread, spread)] * (count - 1)
    best_x = x_free
    best = min(values)
    for t in (*_STAGES, np.inf):
        if np.isfinite(t):
            s = np.linalg.svd(scaled(x_free), compute_uv=False)
            if s[1] < _SEPARATED * s[0]:
                continue  # σ_max simple and well separated: log σ_max is smooth here
        result = optimize.minimize(
            smooth, x_free, args=(t,), jac=True, method="L-BFGS-B", bounds=bounds,
            options={"maxiter": 500, "ftol": 1e-15, "gtol": 1e-12},
        )
        x_free = result.x
        value = float(np.linalg.norm(scaled(x_free), 2))
        if value < best:
            best, best_x = value, x_free
    scaling = np.exp(np.concatenate([[0.0], best_x]))
    return MuBound(value=best * unscaled, scaling=scaling, unscaled=unscaled)


def mu_lower_bound(matrix: np.ndarray, *, starts: int = 8, seed: int = 0) -> float:
    """Lower bound ``max_Q ρ(QM)`` over diagonal unitary ``Q`` (scalar complex blocks).

    A local maximisation over the ``n − 1`` free phases (Nelder–Mead) from the identity, the
    phases that align a rank-one ``M``, and ``starts`` random phase vectors drawn from
    ``numpy.random.default_rng(seed)``.

    Parameters
    ----------
    matrix : array_like, shape ``(n, n)``
        Complex matrix ``M``.
    starts : int, default 8
        Random starting points.
    seed : int, default 0
        Seed of the starting points.

    Returns
    -------
    float
        A value ``≤ μ(M)``.
    """
    m = _as_square(matrix)
    n = m.shape[0]
    starts = check_int_at_least("starts", starts, 0)
    if n == 1:
        return float(abs(m[0, 0]))

    def radius(phases: np.ndarray) -> float:
        q = np.exp(1j * np.concatenate([[0.0], phases]))
        return float(np.max(np.abs(np.linalg.eigvals(q[:, None] * m))))

    rng = np.random.default_rng(seed)
    u, _, vh = np.linalg.svd(m)
    aligned = -np.angle(u[:, 0] * vh[0, :])  # makes Σ q_i u_i v_i real for rank one
    candidates = [np.zeros(n - 1), aligned[1:] - aligned[0]]
    candidates += [rng.uniform(-np.pi, np.pi, n - 1) for _ in range(starts)]
    best = max(radius(c) for c in candidates)
    for start in candidates:
        result = optimize.minimize(lambda p: -radius(p), start, method="Nelder-Mead",
                                   options={"xatol": 1e-10, "fatol": 1e-14, "maxiter": 4000})
        best = max(best, -float(result.fun))
    return best
