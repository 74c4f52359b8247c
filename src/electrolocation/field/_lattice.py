"""Numerical kernel: potentials of families of image charges on lines parallel to y.

Planar method-of-images problems (a wall, a tunnel) produce images of every electrode at the same
x and at ``y' = σ·y + o + P·l`` for integer ``l`` (σ = ±1 for direct/mirrored copies, ``o`` an
offset, ``P`` the period), each family with one sign. This module sums such families at the
receptor positions.

The sum over ``l`` converges slowly (the image multipoles are neutral quadrupoles, so terms decay
like ``l⁻³`` and, for insulating walls, do not alternate). It is evaluated as a direct sum over
``|l| ≤ L`` plus the tail ``|l| > L`` in closed form by the midpoint Euler–Maclaurin formula::

    Σ_{l>L} g(l) = ∫_{L+½}^∞ g dt + g'(T)/24 − 7 g'''(T)/5760 + 31 g⁽⁵⁾(T)/967680 + …,  T = L + ½

with ``∫ h(c + P t) dt`` known exactly (a logarithm; the sum over the neutral charge set is
finite). ``L`` grows until the magnitude of the last correction term is below the requested
relative tolerance of the image; it is a conservative estimate of the remaining error.

Why numba: each pose needs a few thousand receptor–image-charge distances; in NumPy the
temporaries of shape (poses, m, m+1, images) cost more in memory traffic than the arithmetic,
and the per-pose adaptive choice of ``L`` would not vectorise. The kernel's pure-Python form
(``.py_func``) is the reference loop of the benchmark.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["image_family_sums"]

# Euler-Maclaurin midpoint coefficients.
_EM1 = 1.0 / 24.0
_EM3 = 7.0 / 5760.0
_EM5 = 31.0 / 967680.0
# Reassociation and contraction only: lets LLVM vectorise the reductions over charges; no
# assumptions about NaN or infinities (inputs are validated before they get here).
_FAST = {"reassoc", "contract", "arcp"}


@numba.njit(cache=True, fastmath=_FAST, nogil=True, inline="always")
def _fifth_derivative(u, rho2, inv11):
    """d⁵/du⁵ of (ρ² + u²)^(-1/2), given ``inv11 = (ρ² + u²)^(-11/2)``."""
    u2 = u * u
    return (-225.0 * u * rho2 * rho2 + 600.0 * u2 * u * rho2 - 120.0 * u2 * u2 * u) * inv11


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _side_tail(px, py, cx, cy, q, mirror, offset, period, start, flip, sign, out, errs, work):
    """Add one side's tail (l > L, or l < −L when ``flip`` is −1) of one family.

    ``out``, ``errs`` have shape (m,); ``work`` is scratch of shape (5, m); ``start`` is
    T = L + ½. Loops run over charges outside and receptors inside, so that the inner loop
    vectorises.
    """
    m = px.shape[0]
    nq = q.shape[0]
    shift = period * start
    p2 = period * period
    p3 = p2 * period
    p5 = p3 * p2
    common = q[nq - 1]
    integral = work[0]
    product = work[1]
    d1 = work[2]
    d3 = work[3]
    d5 = work[4]
    integral[:] = 0.0
    product[:] = 1.0
    d1[:] = 0.0
    d3[:] = 0.0
    d5[:] = 0.0
    for j in range(nq):
        qj = q[j]
        shared = qj == common
        for k in range(m):
            dx = cx[j] - px[k]
            rho2 = dx * dx
            u = flip * (mirror * cy[j] + offset - py[k]) + shift
            root = math.sqrt(rho2 + u * u)
            # Σ q_j ln w_j: the charges sharing the last charge's strength (the receptors'
            # returns) go into one logarithm of a product; logarithms dominated the time
            if shared:
                product[k] *= u + root
            else:
                integral[k] += qj * math.log(u + root)
            inv = 1.0 / root
            inv2 = inv * inv
            inv3 = inv2 * inv
            inv7 = inv3 * inv3 * inv
            inv11 = inv7 * inv3 * inv
            u2 = u * u
            d1[k] += qj * (-u * inv3)
            d3[k] += qj * (9.0 * u * rho2 - 6.0 * u2 * u) * inv7
            d5[k] += qj * _fifth_derivative(u, rho2, inv11)
    for k in range(m):
        total = integral[k] + common * math.log(product[k])
        last = _EM5 * p5 * d5[k]
        out[k] += sign * (-total / period + _EM1 * period * d1[k] - _EM3 * p3 * d3[k] + last)
        errs[k] += abs(last)


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _side_error(px, py, cx, cy, q, mirror, offset, period, start, flip, work):
    """Largest magnitude over receptors of the last Euler-Maclaurin term of one side's tail.

    The cheap first pass of the adaptive choice of ``L`` (no logarithms); ``work`` is (m,).
    """
    m = px.shape[0]
    nq = q.shape[0]
    shift = period * start
    p5 = period**5
    work[:] = 0.0
    for j in range(nq):
        qj = q[j]
        for k in range(m):
            dx = cx[j] - px[k]
            rho2 = dx * dx
            u = flip * (mirror * cy[j] + offset - py[k]) + shift
            inv = 1.0 / math.sqrt(rho2 + u * u)
            inv2 = inv * inv
            inv11 = inv2 * inv2 * inv2 * inv2 * inv2 * inv
            work[k] += qj * _fifth_derivative(u, rho2, inv11)
    worst = 0.0
    for k in range(m):
        worst = max(worst, abs(_EM5 * p5 * work[k]))
    return worst


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _copy_sum(px, py, cx, cy, q, mirror, offset, sign, out):
    """Add the potential of one image copy (all charges) at every receptor."""
    m = px.shape[0]
    nq = q.shape[0]
    for j in range(nq):
        qs = sign * q[j]
        yj = mirror * cy[j] + offset
        for k in range(m):
            dx = cx[j] - px[k]
            dy = yj - py[k]
            out[k] += qs / math.sqrt(dx * dx + dy * dy)



# --- symmetric fast paths ---------------------------------------------------------------------
# When the evaluation points are the receptors themselves (an image, not a potential elsewhere)
# and the receptors carry equal charges, receptor-receptor distances come in equal pairs:
# a mirrored copy (σ = −1) is symmetric in (receptor k, charge j), and a direct copy at offset
# +o equals the transposed copy at −o. Each pair is computed once and added to both receptors,
# which halves the work of the 16 × 16 block that dominates the cost.


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _source_copy(px, py, sx, sy, q0, mirror, offset, sign, out):
    for k in range(px.shape[0]):
        dx = sx - px[k]
        dy = mirror * sy + offset - py[k]
        out[k] += sign * q0 / math.sqrt(dx * dx + dy * dy)


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _copy_mirror_self(px, py, sx, sy, q0, qr, offset, sign, out):
    """One mirrored copy (σ = −1) at ``offset`` evaluated at its own receptors."""
    m = px.shape[0]
    _source_copy(px, py, sx, sy, q0, -1.0, offset, sign, out)
    value = sign * qr
    for k in range(m):
        acc = 0.0
        for j in range(k, m):
            dx = px[j] - px[k]
            dy = offset - py[j] - py[k]
            v = value / math.sqrt(dx * dx + dy * dy)
            acc += v
            out[j] += v
        out[k] += acc - value / abs(offset - 2.0 * py[k])  # the diagonal was added twice


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _copy_direct_pair_self(px, py, sx, sy, q0, qr, offset, sign, out):
    """Direct copies (σ = +1) at ``+offset`` and ``−offset`` evaluated at the receptors."""
    m = px.shape[0]
    _source_copy(px, py, sx, sy, q0, 1.0, offset, sign, out)
    _source_copy(px, py, sx, sy, q0, 1.0, -offset, sign, out)
    value = sign * qr
    for k in range(m):
        acc = 0.0
        for j in range(m):
            dx = px[j] - px[k]
            dy = py[j] - py[k] + offset
            v = value / math.sqrt(dx * dx + dy * dy)
            acc += v  # receptor k, charge j, copy at +offset
            out[j] += v  # receptor j, charge k, copy at -offset
        out[k] += acc


@numba.njit(cache=True, fastmath=_FAST, nogil=True, inline="always")
def _tail_terms(rho2, u):
    """(w, h′, h‴, h⁽⁵⁾) of h(u) = (ρ² + u²)^(-1/2); w = u + sqrt(ρ² + u²)."""
    root = math.sqrt(rho2 + u * u)
    inv = 1.0 / root
    inv2 = inv * inv
    inv3 = inv2 * inv
    inv7 = inv3 * inv3 * inv
    inv11 = inv7 * inv3 * inv
    u2 = u * u
    return (u + root, -u * inv3, (9.0 * u * rho2 - 6.0 * u2 * u) * inv7,
            _fifth_derivative(u, rho2, inv11))


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _source_tail(px, py, sx, sy, q0, mirror, offset, shift, flip, acc):
    """Source-electrode part of one side's tail into ``acc`` = (log-sum, d1, d3, d5) × m."""
    for k in range(px.shape[0]):
        dx = sx - px[k]
        w, h1, h3, h5 = _tail_terms(dx * dx, flip * (mirror * sy + offset - py[k]) + shift)
        acc[0, k] += q0 * math.log(w)
        acc[1, k] += q0 * h1
        acc[2, k] += q0 * h3
        acc[3, k] += q0 * h5


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _finish_tail(acc, product, qr, period, sign, out, errs):
    p3 = period**3
    p5 = p3 * period * period
    for k in range(out.shape[0]):
        total = acc[0, k] + qr * math.log(product[k])
        last = _EM5 * p5 * acc[3, k]
        out[k] += sign * (-total / period + _EM1 * period * acc[1, k] - _EM3 * p3 * acc[2, k]
                          + last)
        errs[k] += abs(last)


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _tail_mirror_self(px, py, sx, sy, q0, qr, offset, period, start, flip, sign, out, errs,
                      work):
    """One side's tail of a mirrored family at its own receptors; ``work`` is (10, m)."""
    m = px.shape[0]
    shift = period * start
    acc = work[0:4]
    product = work[4]
    acc[:, :] = 0.0
    product[:] = 1.0
    _source_tail(px, py, sx, sy, q0, -1.0, offset, shift, flip, acc)
    for k in range(m):
        for j in range(k, m):
            dx = px[j] - px[k]
            w, h1, h3, h5 = _tail_terms(dx * dx, flip * (offset - py[j] - py[k]) + shift)
            product[k] *= w
            acc[1, k] += qr * h1
            acc[2, k] += qr * h3
            acc[3, k] += qr * h5
            if j != k:
                product[j] *= w
                acc[1, j] += qr * h1
                acc[2, j] += qr * h3
                acc[3, j] += qr * h5
    _finish_tail(acc, product, qr, period, sign, out, errs)


@numba.njit(cache=True, fastmath=_FAST, nogil=True)
def _tail_direct_pair_self(px, py, sx, sy, q0, qr, period, start, sign, out, errs, work):
    """Both sides' tails of a direct family with zero offset; ``work`` is (10, m)."""
    m = px.shape[0]
    shift = period * start
    plus = work[0:4]
    minus = work[5:9]
    product = work[4]
    other = work[9]
    plus[:, :] = 0.0
    minus[:, :] = 0.0
    product[:] = 1.0
    other[:] = 1.0
    _source_tail(px, py, sx, sy, q0, 1.0, 0.0, shift, 1.0, plus)
    _source_tail(px, py, sx, sy, q0, 1.0, 0.0, shift, -1.0, minus)
    for k in range(m):
        for j in range(m):
            dx = px[j] - px[k]
            w, h1, h3, h5 = _tail_terms(dx * dx, py[j] - py[k] + shift)
            product[k] *= w  # receptor k, charge j, side +
            plus[1, k] += qr * h1
            plus[2, k] += qr * h3
            plus[3, k] += qr * h5
            other[j] *= w  # receptor j, charge k, side -
            minus[1, j] += qr * h1
            minus[2, j] += qr * h3
            minus[3, j] += qr * h5
    _finish_tail(plus, product, qr, period, sign, out, errs)
    _finish_tail(minus, other, qr, period, sign, out, errs)


@numba.njit(cache=True, nogil=True)
def _add_copies(px, py, cx, cy, q, mirror, offset, period, order, sign, self_points, out):
    """Add the copies of order ``order`` (both sides; only ``l = 0`` if ``order`` is 0)."""
    if self_points:
        if mirror < 0.0:
            if order == 0:
                _copy_mirror_self(px, py, cx[0], cy[0], q[0], q[1], offset, sign, out)
            else:
                _copy_mirror_self(px, py, cx[0], cy[0], q[0], q[1], offset + period * order,
                                  sign, out)
                _copy_mirror_self(px, py, cx[0], cy[0], q[0], q[1], offset - period * order,
                                  sign, out)
            return
        if offset == 0.0 and order > 0:
            _copy_direct_pair_self(px, py, cx[0], cy[0], q[0], q[1], period * order, sign, out)
            return
    if order == 0:
        _copy_sum(px, py, cx, cy, q, mirror, offset, sign, out)
    else:
        _copy_sum(px, py, cx, cy, q, mirror, offset + period * order, sign, out)
        _copy_sum(px, py, cx, cy, q, mirror, offset - period * order, sign, out)


@numba.njit(cache=True, nogil=True)
def _add_tails(px, py, cx, cy, q, mirror, offset, period, start, sign, self_points, out, errs,
               work):
    """Add both sides' tails of one family."""
    if self_points:
        if mirror < 0.0:
            for side in (1.0, -1.0):
                _tail_mirror_self(px, py, cx[0], cy[0], q[0], q[1], offset, period, start, side,
                                  sign, out, errs, work)
            return
        if offset == 0.0:
            _tail_direct_pair_self(px, py, cx[0], cy[0], q[0], q[1], period, start, sign, out,
                                   errs, work)
            return
    for side in (1.0, -1.0):
        _side_tail(px, py, cx, cy, q, mirror, offset, period, start, side, sign, out, errs, work)


@numba.njit(cache=True, parallel=True, nogil=True)
def image_family_sums(
    receptors, charges, q, families, rtol, min_terms, max_terms, fixed_terms, self_points
):
    """Sum image families at the receptors for a batch of poses.

    Parameters
    ----------
    receptors : ndarray, shape (N, m, 2)
        Evaluation points (receptor positions), metres.
    charges : ndarray, shape (N, J, 2)
        Positions of the real charges (electrodes), metres.
    q : ndarray, shape (J,)
        Charge strengths (electrode currents).
    families : ndarray, shape (F, 5)
        Rows ``[mirror, offset, period, sign, skip_zero]``. ``period == 0`` means a single copy
        (``l = 0`` only); ``skip_zero == 1`` omits ``l = 0`` (the real charges themselves).
    rtol : float
        Relative tolerance on the image (max-norm over receptors) for the adaptive ``L``.
    min_terms, max_terms : int
        Bounds on ``L`` (number of direct terms per side).
    fixed_terms : int
        If ≥ 0, use exactly this ``L`` and skip the adaptive test.
    self_points : bool
        The evaluation points are the receptor charges ``charges[:, 1:]`` and those carry equal
        strengths: enables the symmetric fast paths.

    Returns
    -------
    image : ndarray, shape (N, m)
        ``Σ sign · q / distance`` (multiply by ``1/(4πσ)`` for volts).
    terms : ndarray of int64, shape (N,)
        ``L`` used per pose.
    error : ndarray, shape (N,)
        Estimated relative truncation error per pose (max-norm).
    """
    n_poses = receptors.shape[0]
    m = receptors.shape[1]
    n_fam = families.shape[0]
    image = np.zeros((n_poses, m))
    terms = np.zeros(n_poses, dtype=np.int64)
    error = np.zeros(n_poses)
    lattice = False
    for f in range(n_fam):
        if families[f, 2] > 0.0:
            lattice = True
    for n in numba.prange(n_poses):
        # contiguous copies: the inner loops run over receptors
        px = receptors[n, :, 0].copy()
        py = receptors[n, :, 1].copy()
        cx = charges[n, :, 0].copy()
        cy = charges[n, :, 1].copy()
        work = np.empty((10, m))
        near = np.zeros(m)
        tail = np.zeros(m)
        errs = np.zeros(m)
        for f in range(n_fam):
            if families[f, 4] == 0.0:
                _add_copies(px, py, cx, cy, q, families[f, 0], families[f, 1], families[f, 2], 0,
                            families[f, 3], self_points, near)
        if not lattice:
            image[n, :] = near
            continue
        top = max_terms if fixed_terms < 0 else fixed_terms
        # order 1 first: it holds the image across the second wall, which sets the image scale
        big_l = 1
        for f in range(n_fam):
            if families[f, 2] > 0.0:
                _add_copies(px, py, cx, cy, q, families[f, 0], families[f, 1], families[f, 2], 1,
                            families[f, 3], self_points, near)
        target = top
        if fixed_terms < 0:
            # Cheap first pass at L = min_terms: the size of the last Euler-Maclaurin term
            # (which scales like T**-8 for neutral quadrupolar image multipoles) predicts the
            # order that meets the tolerance. The image scale is taken from orders |l| <= 1.
            # Only one side of the first lattice family is probed (the sides are of the same
            # size), scaled by the number of sides: the prediction only picks where to start,
            # the tolerance is then checked on the full estimate (and L raised if needed).
            probe = 0.0
            sides = 0
            for f in range(n_fam):
                if families[f, 2] > 0.0:
                    sides += 2
            for f in range(n_fam):
                period = families[f, 2]
                if period > 0.0:
                    probe = sides * _side_error(px, py, cx, cy, q, families[f, 0],
                                                families[f, 1], period, min_terms + 0.5, 1.0,
                                                work[0])
                    break
            scale0 = 0.0
            for k in range(m):
                scale0 = max(scale0, abs(near[k]))
            target = min_terms
            if probe > rtol * scale0:
                ratio = (probe / (rtol * scale0)) ** 0.125
                target = max(min_terms, math.ceil((min_terms + 0.5) * ratio - 0.5))
            target = min(top, target)
        while True:
            while big_l < target:
                big_l += 1
                for f in range(n_fam):
                    if families[f, 2] > 0.0:
                        _add_copies(px, py, cx, cy, q, families[f, 0], families[f, 1],
                                    families[f, 2], big_l, families[f, 3], self_points, near)
            tail[:] = 0.0
            errs[:] = 0.0
            for f in range(n_fam):
                if families[f, 2] > 0.0:
                    _add_tails(px, py, cx, cy, q, families[f, 0], families[f, 1], families[f, 2],
                               big_l + 0.5, families[f, 3], self_points, tail, errs, work)
            scale = 0.0
            worst = 0.0
            for k in range(m):
                scale = max(scale, abs(near[k] + tail[k]))
                worst = max(worst, errs[k])
            if fixed_terms >= 0 or worst <= rtol * scale or big_l >= top:
                break
            # the last Euler-Maclaurin term scales like T**-8: jump to the predicted order
            ratio = (worst / (rtol * scale)) ** 0.125
            target = min(top, max(big_l + 1, math.ceil((big_l + 0.5) * ratio - 0.5)))
        for k in range(m):
            image[n, k] = near[k] + tail[k]
        terms[n] = big_l
        error[n] = worst / scale if scale > 0.0 else 0.0
    return image, terms, error
