"""Tensor Chebyshev interpolation on rectangular cells (the positional part of the fast model).

Each cell carries ``p × p`` Chebyshev points of the second kind (``x_j = −cos(πj/(p−1))`` on
``[−1, 1]``, end points included, so that neighbouring cells of one size share their edge nodes).
Values are interpolated with the barycentric formula, which is exact for polynomials of degree
``p − 1`` in each coordinate and numerically stable. The trailing Chebyshev coefficients of the
node values estimate the interpolation error (the rule chebfun uses to stop refining).
"""

from __future__ import annotations

import numpy as np

from ..._validation import check_int_at_least

__all__ = ["barycentric_weights", "chebyshev_points", "lagrange_basis", "trailing_coefficients"]


def chebyshev_points(count: int) -> np.ndarray:
    """Chebyshev points of the second kind on ``[−1, 1]``, ascending.

    Parameters
    ----------
    count : int
        Number of points ``p`` (at least 2).

    Returns
    -------
    numpy.ndarray, shape ``(p,)``
        ``−cos(πj/(p−1))`` for ``j = 0 … p−1`` (dimensionless).
    """
    count = check_int_at_least("count", count, 2)
    points = -np.cos(np.pi * np.arange(count) / (count - 1))
    points[0], points[-1] = -1.0, 1.0
    if count % 2:
        points[count // 2] = 0.0
    return points


def barycentric_weights(count: int) -> np.ndarray:
    """Barycentric weights of :func:`chebyshev_points`: ``(−1)^j``, halved at the ends.

    Parameters
    ----------
    count : int
        Number of points ``p``.

    Returns
    -------
    numpy.ndarray, shape ``(p,)``
    """
    weights = (-1.0) ** np.arange(check_int_at_least("count", count, 2))
    weights[0] *= 0.5
    weights[-1] *= 0.5
    return weights


def lagrange_basis(u: np.ndarray, points: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Values of the Lagrange polynomials of ``points`` at ``u`` (barycentric formula).

    Parameters
    ----------
    u : numpy.ndarray, shape ``(P,)``
        Local coordinates in ``[−1, 1]``.
    points, weights : numpy.ndarray, shape ``(p,)``
        Nodes and their barycentric weights.

    Returns
    -------
    numpy.ndarray, shape ``(P, p)``
        ``ℓ_j(u_i)``; rows sum to one, and a row is a unit vector where ``u`` is a node.
    """
    diff = np.asarray(u, dtype=float)[:, None] - points[None, :]
    exact = diff == 0.0
    diff[exact] = 1.0
    terms = weights[None, :] / diff
    hit = exact.any(axis=1)
    terms[hit] = exact[hit].astype(float)
    return terms / terms.sum(axis=1, keepdims=True)


def trailing_coefficients(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Error estimates of tensor Chebyshev interpolants from their two highest coefficients.

    Parameters
    ----------
    values : numpy.ndarray, shape ``(C, p, p, H)``
        Node values of ``C`` cells (``[cell, x node, y node, component]``).

    Returns
    -------
    along_x, along_y : numpy.ndarray, shape ``(C,)``
        ``max_j Σ_h |c_{p−2, j, h}| + |c_{p−1, j, h}|`` and the same with the axes swapped: a
        bound-like estimate (same units as ``values``) of the error that the degree in x
        (resp. y) leaves, summed over components, since each component enters an image with a
        factor of modulus ≤ 1.
    """
    count = values.shape[1]
    nodes = chebyshev_points(count)
    vandermonde = np.cos(np.arange(count)[None, :] * np.arccos(np.clip(nodes, -1, 1))[:, None])
    inverse = np.linalg.inv(vandermonde)
    coefficients = np.einsum("ai,cijh,bj->cabh", inverse, values, inverse, optimize=True)
    tail = np.abs(coefficients)
    along_x = (tail[:, -1] + tail[:, -2]).sum(axis=-1).max(axis=-1)
    along_y = (tail[:, :, -1] + tail[:, :, -2]).sum(axis=-1).max(axis=-1)
    return along_x, along_y
