"""Numerical kernels of the boundary-element method: panel integrals, right-hand sides, potentials.

Panels carry a constant density and are collocated at their midpoints. They are straight
segments (polygon edges: the exact geometry) or arcs of a circle or an ellipse (exact geometry,
described by Gauss points and weights that include the arc-length Jacobian). For ``k ≥ 0`` the 2D
fundamental solution of ``−Δ + k²`` is ``G_k(r) = K₀(k r) / 2π`` (``−ln r / 2π`` for ``k = 0``)::

    ∂G_k/∂n_x(x − y) = −(1/2π) · (x − y)·n_x / r² · F(k r),    F(z) = z K₁(z),  F(0) = 1.

Panel integrals are chosen by the distance ``r`` from the target to the panel midpoint relative
to the panel length ``h``:

* ``r ≥ 12 h``: the midpoint rule (relative error ≈ (h/r)²/24);
* ``4 h ≤ r < 12 h``: three-point Gauss–Legendre (error ≈ (h/2r)⁶);
* ``r < 4 h``, straight panel: the Laplace part in closed form — ``∫ ln|x − y| ds`` and
  ``∫ (x − y)/|x − y|² ds`` over a segment are a logarithm and the subtended angle — plus
  eight-point Gauss–Legendre on the bounded remainder ``K₀(kr) + ln r`` or
  ``(F(kr) − 1)·(x − y)·n/r²``;
* ``r < 4 h``, arc: eight-point Gauss–Legendre of the whole kernel. On a smooth curve the
  adjoint double-layer kernel is smooth (it tends to ``−curvature/4π``), so this also holds on the
  panel itself; the logarithm of the single layer on its own arc is integrated once per scene
  (``self_log``, :mod:`.panels`) and only the smooth remainder here.

A straight panel's own midpoint sees no normal component (``(x − y)·n = 0``), so its adjoint
double-layer self term is zero; the jump terms are the ``λ`` of the formulation. Contributions
with ``k·(r − h/2) > 40`` (below e⁻⁴⁰ of a near one) are skipped.

Why numba: a pose needs ``N·(m + J)`` Bessel evaluations per wavenumber and the scene ``N²``;
NumPy temporaries of that size are memory-bound and cannot branch per pair on the quadrature.
The compiled loops run over poses (or matrix rows) in parallel and allocate nothing.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ._bessel import k0, k0_plus_log, k0_xk1, x_k1

__all__ = [
    "FAR_MIDPOINT",
    "NEAR",
    "gauss_rule",
    "incident",
    "nearest_panel",
    "single_layer",
    "single_layer_matrix",
    "system_matrix",
]

#: Midpoint rule beyond this many panel lengths.
FAR_MIDPOINT = 12.0
#: Closed-form Laplace part (straight) or 8-point Gauss (arcs) within this many panel lengths.
NEAR = 4.0
_CUT = 40.0
_INV_2PI = 1.0 / (2.0 * math.pi)


def gauss_rule(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [0, 1] (read-only)."""
    nodes, weights = np.polynomial.legendre.leggauss(n)
    nodes = np.ascontiguousarray(0.5 * (nodes + 1.0))
    weights = np.ascontiguousarray(0.5 * weights)
    nodes.flags.writeable = False
    weights.flags.writeable = False
    return nodes, weights


_G8X, _G8W = gauss_rule(8)


@numba.njit(cache=True, inline="always")
def _segment(x, y, ax, ay, tx, ty, h):
    """(ξ, η, ln|x−a|², ln|x−b|², Θ) of the segment from a along t, length h, seen from x.

    η is the coordinate along the normal (t_y, −t_x); Θ = ∫₀ʰ η / ((ξ − s)² + η²) ds.
    """
    px = x - ax
    py = y - ay
    xi = px * tx + py * ty
    eta = px * ty - py * tx
    da2 = xi * xi + eta * eta
    db2 = (xi - h) * (xi - h) + eta * eta
    theta = math.atan2(eta * h, xi * xi - xi * h + eta * eta)
    la = math.log(da2) if da2 > 0.0 else 0.0
    lb = math.log(db2) if db2 > 0.0 else 0.0
    return xi, eta, la, lb, theta


@numba.njit(cache=True)
def _adl(x, y, nx, ny, j, own, pan, k):
    """∫ over panel j of ∂G_k/∂n_x(x − y) ds_y; ``own`` when x is panel j's midpoint."""
    start, tangent, length, mid, curved, g3p, g3w, g8p, g8w, _ = pan
    h = length[j]
    if own and not curved[j]:
        return 0.0
    dx = x - mid[j, 0]
    dy = y - mid[j, 1]
    r = math.sqrt(dx * dx + dy * dy)
    if k > 0.0 and k * (r - 0.5 * h) > _CUT:
        return 0.0
    if r >= FAR_MIDPOINT * h:
        f = x_k1(k * r) if k > 0.0 else 1.0
        return -_INV_2PI * h * (dx * nx + dy * ny) / (r * r) * f
    if r >= NEAR * h or curved[j]:
        points, weights = (g3p, g3w) if r >= NEAR * h else (g8p, g8w)
        total = 0.0
        for g in range(weights.shape[1]):
            gx = x - points[j, g, 0]
            gy = y - points[j, g, 1]
            g2 = gx * gx + gy * gy
            f = x_k1(k * math.sqrt(g2)) if k > 0.0 else 1.0
            total += weights[j, g] * (gx * nx + gy * ny) / g2 * f
        return -_INV_2PI * total
    tx = tangent[j, 0]
    ty = tangent[j, 1]
    _, _, la, lb, theta = _segment(x, y, start[j, 0], start[j, 1], tx, ty, h)
    along = 0.5 * (la - lb)
    # ∫ (x − y)/r² ds = t·T + n_panel·Θ with n_panel = (t_y, −t_x)
    total = (tx * along + ty * theta) * nx + (ty * along - tx * theta) * ny
    if k > 0.0:
        rest = 0.0
        for g in range(8):
            gx = x - g8p[j, g, 0]
            gy = y - g8p[j, g, 1]
            g2 = gx * gx + gy * gy
            rest += g8w[j, g] * (gx * nx + gy * ny) / g2 * (x_k1(k * math.sqrt(g2)) - 1.0)
        total += rest
    return -_INV_2PI * total


@numba.njit(cache=True)
def _slp(x, y, j, own, pan, k, log_k):
    """∫ over panel j of G_k(x − y) ds_y; ``own`` when x is panel j's midpoint."""
    start, tangent, length, mid, curved, g3p, g3w, g8p, g8w, self_log = pan
    h = length[j]
    dx = x - mid[j, 0]
    dy = y - mid[j, 1]
    r = math.sqrt(dx * dx + dy * dy)
    if k > 0.0 and k * (r - 0.5 * h) > _CUT:
        return 0.0
    if r >= FAR_MIDPOINT * h:
        if k > 0.0:
            return _INV_2PI * h * k0(k * r)
        return -_INV_2PI * h * math.log(r)
    if r >= NEAR * h or (curved[j] and not own):
        points, weights = (g3p, g3w) if r >= NEAR * h else (g8p, g8w)
        total = 0.0
        for g in range(weights.shape[1]):
            gx = x - points[j, g, 0]
            gy = y - points[j, g, 1]
            g2 = gx * gx + gy * gy
            if k > 0.0:
                total += weights[j, g] * k0(k * math.sqrt(g2))
            else:
                total -= weights[j, g] * 0.5 * math.log(g2)
        return _INV_2PI * total
    if own:
        log_part = self_log[j]
    else:
        xi, eta, la, lb, theta = _segment(x, y, start[j, 0], start[j, 1], tangent[j, 0],
                                          tangent[j, 1], h)
        # ∫ ln r ds = ξ ln|x−a| − (ξ − h) ln|x−b| − h + η Θ
        log_part = 0.5 * (xi * la - (xi - h) * lb) - h + eta * theta
    total = -log_part
    if k > 0.0:
        rest = 0.0
        for g in range(8):
            gx = x - g8p[j, g, 0]
            gy = y - g8p[j, g, 1]
            rest += g8w[j, g] * k0_plus_log(k * math.sqrt(gx * gx + gy * gy))
        total += rest - h * log_k
    return _INV_2PI * total


@numba.njit(cache=True, inline="always")
def _entry(i, j, pan, normal, robin, k, log_k):
    x = pan[3][i, 0]
    y = pan[3][i, 1]
    value = _adl(x, y, normal[i, 0], normal[i, 1], j, i == j, pan, k)
    if robin[i] != 0.0:
        value += robin[i] * _slp(x, y, j, i == j, pan, k, log_k)
    return value


@numba.njit(cache=True)
def _pair(i, j, pan, normal, robin, k, log_k, out):
    """Fill out[i, j] and out[j, i]; far pairs share one Bessel evaluation."""
    length = pan[2]
    mid = pan[3]
    dx = mid[i, 0] - mid[j, 0]
    dy = mid[i, 1] - mid[j, 1]
    r2 = dx * dx + dy * dy
    r = math.sqrt(r2)
    if r < FAR_MIDPOINT * max(length[i], length[j]):
        out[i, j] = _entry(i, j, pan, normal, robin, k, log_k)
        out[j, i] = _entry(j, i, pan, normal, robin, k, log_k)
        return
    if k > 0.0:
        if k * (r - 0.5 * max(length[i], length[j])) > _CUT:
            out[i, j] = 0.0
            out[j, i] = 0.0
            return
        g, f = k0_xk1(k * r)
    else:
        g = -math.log(r)
        f = 1.0
    # ∂G/∂n_x h and G h for the midpoint rule, both directions (x − y = ±(dx, dy))
    flux = -_INV_2PI * f / r2
    out[i, j] = length[j] * (flux * (dx * normal[i, 0] + dy * normal[i, 1])
                             + robin[i] * _INV_2PI * g)
    out[j, i] = length[i] * (-flux * (dx * normal[j, 0] + dy * normal[j, 1])
                             + robin[j] * _INV_2PI * g)


@numba.njit(cache=True, parallel=True)
def system_matrix(pan, normal, robin, k, out):
    """Collocation matrix without the λ terms, shape (N, N): ``K_k* + η S_k``.

    Row i holds the adjoint double layer ``K_k*`` at midpoint i plus ``robin[i] = η_i`` times
    the single layer ``S_k`` (η = 0 on dielectrics; the combined condition on conductors).
    Rows are taken in pairs (i, N − 1 − i) so that the two threads share the triangle evenly.
    """
    n = pan[3].shape[0]
    log_k = math.log(k) if k > 0.0 else 0.0
    for half in numba.prange((n + 1) // 2):
        other = n - 1 - half
        _row(half, n, pan, normal, robin, k, log_k, out)
        if other != half:
            _row(other, n, pan, normal, robin, k, log_k, out)


@numba.njit(cache=True)
def _row(i, n, pan, normal, robin, k, log_k, out):
    out[i, i] = _entry(i, i, pan, normal, robin, k, log_k)
    for j in range(i + 1, n):
        _pair(i, j, pan, normal, robin, k, log_k, out)


@numba.njit(cache=True, inline="always")
def direct_incident(i, p, mid, normal, robin, electrodes, currents, k):
    """One right-hand-side entry summed directly over the electrodes (see :func:`incident`)."""
    total = 0.0
    eta = robin[i]
    for j in range(electrodes.shape[1]):
        dx = mid[i, 0] - electrodes[p, j, 0]
        dy = mid[i, 1] - electrodes[p, j, 1]
        r2 = dx * dx + dy * dy
        r = math.sqrt(r2)
        if k > 0.0 and k * r > _CUT:
            continue
        f = x_k1(k * r) if k > 0.0 else 1.0
        total += currents[j] * f * (dx * normal[i, 0] + dy * normal[i, 1]) / r2
        if eta != 0.0:
            total -= eta * currents[j] * (k0(k * r) if k > 0.0 else -math.log(r))
    return _INV_2PI * total


@numba.njit(cache=True, parallel=True)
def incident(mid, normal, robin, electrodes, currents, k, out):
    """Right-hand sides times γ_water: ``−∂ũ₀/∂n − η ũ₀`` (η = ``robin``, 0 on dielectrics).

    ``ũ₀ = Σ_j I_j G_k(x − c_j)``; electrodes (P, J, 2), currents (J,), out (P, N).
    """
    n_poses = electrodes.shape[0]
    n = mid.shape[0]
    for p in numba.prange(n_poses):
        for i in range(n):
            out[p, i] = direct_incident(i, p, mid, normal, robin, electrodes, currents, k)


@numba.njit(cache=True, parallel=True)
def single_layer(points, pan, k, density, out):
    """``out[p, q] = Σ_l density[p, l] ∫_l G_k(x_pq − y) ds`` for points (P, M, 2).

    density (P, N), real or complex; out (P, M) of the density's type.
    """
    n_poses = points.shape[0]
    n_points = points.shape[1]
    n = pan[2].shape[0]
    log_k = math.log(k) if k > 0.0 else 0.0
    for p in numba.prange(n_poses):
        for q in range(n_points):
            x = points[p, q, 0]
            y = points[p, q, 1]
            total = density[p, 0] * 0.0
            for j in range(n):
                total += _slp(x, y, j, False, pan, k, log_k) * density[p, j]
            out[p, q] = total


@numba.njit(cache=True, parallel=True)
def single_layer_matrix(points, pan, k, out):
    """``out[q, l] = ∫_l G_k(x_q − y) ds_y`` for points (M, 2); out (M, N)."""
    log_k = math.log(k) if k > 0.0 else 0.0
    for q in numba.prange(points.shape[0]):
        for j in range(pan[2].shape[0]):
            out[q, j] = _slp(points[q, 0], points[q, 1], j, False, pan, k, log_k)


@numba.njit(cache=True, parallel=True)
def nearest_panel(points, start, tangent, length, distance, index):
    """Distance (m) from each point (P, M, 2) to the nearest panel chord, and its index."""
    for p in numba.prange(points.shape[0]):
        for q in range(points.shape[1]):
            best = np.inf
            which = -1
            for j in range(start.shape[0]):
                px = points[p, q, 0] - start[j, 0]
                py = points[p, q, 1] - start[j, 1]
                s = px * tangent[j, 0] + py * tangent[j, 1]
                s = min(max(s, 0.0), length[j])
                ex = px - s * tangent[j, 0]
                ey = py - s * tangent[j, 1]
                d = ex * ex + ey * ey
                if d < best:
                    best = d
                    which = j
            distance[p, q] = math.sqrt(best)
            index[p, q] = which
