"""Numerical kernel: the sensor's field and its receptors through Graf's addition theorem.

Profiling the direct kernels (:mod:`._kernels`) showed that a pose costs, per wavenumber,
``N·(J + M)`` Bessel evaluations — every panel against every electrode (right-hand side) and
every receptor (potentials) — about 33,000 for 1,000 panels and the 16-receptor ring, several
times the cost of the triangular solve. All electrodes and receptors of a sensor lie within a
radius ``R_s`` of its centre ``c``, and for a point at ``r = |x − c| > ρ`` Graf's theorem gives

    K₀(k|x − y|) = Σ_n ε_n K_n(k r) I_n(k ρ) cos(n(φ − ψ)),   ε_0 = 1, ε_n = 2,

(``y`` at distance ρ and angle ψ from ``c``; for ``k = 0``, ``−ln|x − y| = −ln r +
Σ_{n≥1} (ρ/r)ⁿ cos(n(φ − ψ)) / n``). Panels at ``r ≥ 3 R_s`` therefore interact with the whole
sensor through ``2·(ORDER + 1)`` moments: the electrodes' multipole moments for the right-hand
side, and the panels' local-expansion coefficients for the receptor potentials. Per far panel
that is one Bessel pair and a recurrence instead of ``J + M`` Bessel evaluations. Truncation
after ``n = ORDER`` = 15 leaves a relative error below ``3^-16 ≈ 2·10⁻⁸``.

To keep every quantity of order one for all k (``K_n`` grows like ``(n−1)!(2/kr)ⁿ``), the
kernels use scaled functions with ``a = k R_s / 2``::

    K̃_n = aⁿ K_n(k r):   K̃_0 = K₀(kr),  K̃_1 = (R_s/2r)·kr K₁(kr),
                         K̃_{n+1} = a² K̃_{n−1} + (n R_s / r) K̃_n,
    Ĩ_n = I_n(k ρ)/aⁿ = (ρ/R_s)ⁿ Σ_m (k²ρ²/4)^m / (m! (m+n)!),

whose products are the terms above; for ``k = 0`` the same recurrences hold with ``a = 0`` and
``K̃_0 = −ln r``. The radial derivative is ``K̃_0' = −kr K₁(kr)/r`` and
``K̃_n' = −(k² R_s/4) K̃_{n−1} − K̃_{n+1}/R_s``. The expansion is used for ``k R_s ≤ 4`` (beyond,
all but the nearest panels are skipped anyway as ``e^{−k r}`` underflows).

Far panels closer to a receptor than 12 panel lengths enter with three Gauss points, the others
with their midpoint, as in the direct kernels, so the two paths agree to the truncation error
(``tests/field/test_bem_kernels.py``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ._bessel import k0_xk1
from ._kernels import _CUT, _INV_2PI, FAR_MIDPOINT, NEAR, _slp, direct_incident

__all__ = ["FAR", "MAX_KR", "ORDER", "flux_expanded", "single_layer_expanded"]

#: Truncation order of the expansions.
ORDER = 15
#: Panels at least this many sensor radii from the centre use the expansions.
FAR = 3.0
#: Largest k·R_s for which the expansions are used.
MAX_KR = 4.0
# Reassociation of the sums over quadrature points (so that they vectorise); no assumptions
# about NaN or infinities.
_REASSOC = {"reassoc", "contract"}


@numba.njit(cache=True)
def _scaled_i(rho, scale, k, out):
    """Ĩ_n = I_n(kρ)/aⁿ for n = 0 … ORDER into out; out[0] holds Ĩ_0 − 1 (exact cancellation)."""
    t = 0.25 * (k * rho) ** 2
    ratio = rho / scale
    power = 1.0
    factorial_n = 1.0
    for n in range(ORDER + 1):
        if n > 0:
            power *= ratio
            factorial_n *= n
        term = 1.0 / factorial_n
        total = 0.0 if n == 0 else term
        m = 0
        while True:
            m += 1
            term *= t / (m * (m + n))
            total += term
            if term <= 1e-18 * total or m > 60:
                break
        out[n] = power * total


@numba.njit(cache=True, inline="always")
def _scaled_k(r, scale, k, kt):
    """K̃_0 … K̃_{ORDER+1} at distance r into kt; returns kr K₁(kr) (1 for k = 0)."""
    if k > 0.0:
        kt[0], xk1 = k0_xk1(k * r)
    else:
        kt[0] = -math.log(r)
        xk1 = 1.0
    kt[1] = 0.5 * scale / r * xk1
    a2 = (0.5 * k * scale) ** 2
    step = scale / r
    for n in range(1, ORDER + 1):
        kt[n + 1] = a2 * kt[n - 1] + n * step * kt[n]
    return xk1


@numba.njit(cache=True, parallel=True)
def flux_expanded(mid, normal, robin, electrodes, currents, centres, scale, k, out):
    """As :func:`._kernels.incident`, with the electrodes' multipole moments for far panels.

    centres (P, 2): expansion centres; scale: radius R_s (m) containing every electrode.
    """
    n_poses = electrodes.shape[0]
    n = mid.shape[0]
    n_electrodes = electrodes.shape[1]
    expand = k * scale <= MAX_KR
    for p in numba.prange(n_poses):
        cx = centres[p, 0]
        cy = centres[p, 1]
        cos_m = np.zeros(ORDER + 1)
        sin_m = np.zeros(ORDER + 1)
        it = np.empty(ORDER + 1)
        net = 0.0
        for j in range(n_electrodes):
            net += currents[j]
        if expand:
            for j in range(n_electrodes):
                ex = electrodes[p, j, 0] - cx
                ey = electrodes[p, j, 1] - cy
                rho = math.sqrt(ex * ex + ey * ey)
                _scaled_i(rho, scale, k, it)
                c1 = ex / rho if rho > 0.0 else 1.0
                s1 = ey / rho if rho > 0.0 else 0.0
                cn, sn = 1.0, 0.0
                for m in range(ORDER + 1):
                    cos_m[m] += currents[j] * it[m] * cn
                    sin_m[m] += currents[j] * it[m] * sn
                    cn, sn = cn * c1 - sn * s1, sn * c1 + cn * s1
            cos_m[0] += net  # Ĩ_0 = 1 + (Ĩ_0 − 1)
        # moments that are structurally zero (all of 0 < n < m for the m-receptor ring) are
        # skipped: below 10⁻¹² of Σ|I_j| Ĩ_n they are rounding noise
        active = np.zeros(ORDER + 1, dtype=np.bool_)
        scale_m = np.zeros(ORDER + 1)
        if expand:
            for j in range(n_electrodes):
                ex = electrodes[p, j, 0] - cx
                ey = electrodes[p, j, 1] - cy
                _scaled_i(math.sqrt(ex * ex + ey * ey), scale, k, it)
                it[0] += 1.0
                for m in range(ORDER + 1):
                    scale_m[m] += abs(currents[j]) * it[m]
        top = 0
        for m in range(ORDER + 1):
            if abs(cos_m[m]) + abs(sin_m[m]) > 1e-12 * scale_m[m]:
                active[m] = True
                top = m
        active[0] = True
        kt = np.empty(ORDER + 2)
        for i in range(n):
            dx = mid[i, 0] - cx
            dy = mid[i, 1] - cy
            r = math.sqrt(dx * dx + dy * dy)
            if not expand or r < FAR * scale:
                out[p, i] = direct_incident(i, p, mid, normal, robin, electrodes, currents, k)
                continue
            if k * (r - scale) > _CUT:
                out[p, i] = 0.0
                continue
            xk1 = _scaled_k(r, scale, k, kt)
            c1 = dx / r
            s1 = dy / r
            potential = 0.0
            if robin[i] != 0.0:
                potential = kt[0] * cos_m[0]
                cn, sn = c1, s1
                for m in range(1, top + 1):
                    if active[m]:
                        potential += 2.0 * kt[m] * (cos_m[m] * cn + sin_m[m] * sn)
                    cn, sn = cn * c1 - sn * s1, sn * c1 + cn * s1
            radial = c1 * normal[i, 0] + s1 * normal[i, 1]
            angular = -s1 * normal[i, 0] + c1 * normal[i, 1]
            a2r = 0.25 * k * k * scale
            total = -xk1 / r * radial * cos_m[0]  # n = 0: ε_0 = 1, no angular part
            cn, sn = c1, s1
            for m in range(1, top + 1):
                if active[m]:
                    derivative = -a2r * kt[m - 1] - kt[m + 1] / scale
                    along = cos_m[m] * cn + sin_m[m] * sn
                    across = sin_m[m] * cn - cos_m[m] * sn
                    total += 2.0 * (derivative * radial * along
                                    + m / r * kt[m] * angular * across)
                cn, sn = cn * c1 - sn * s1, sn * c1 + cn * s1
            out[p, i] = -_INV_2PI * (total + robin[i] * potential)


@numba.njit(cache=True, parallel=True, fastmath=_REASSOC)
def single_layer_expanded(points, centres, scale, pan, k, density, out):
    """As :func:`._kernels.single_layer`, with local expansions about the centres for far panels.

    points (P, M, 2) within ``scale`` of centres (P, 2); density (P, N); out (P, M).

    The far panels' quadrature points are gathered first and the expansion coefficients are
    then accumulated order by order with the loop over points innermost: the recurrences in n
    (``K̃_n`` and ``cos nφ, sin nφ``) are serial chains per point, and running many points side
    by side lets the compiler use SIMD lanes and overlap the chains: 34 µs instead of 68 µs per
    pose and wavenumber for the 1,204 far panels of the plates tunnel, measured.
    """
    length, mid, g3p, g3w = pan[2], pan[3], pan[5], pan[6]
    n_poses = points.shape[0]
    n_points = points.shape[1]
    n = length.shape[0]
    log_k = math.log(k) if k > 0.0 else 0.0
    expand = k * scale <= MAX_KR
    a2 = (0.5 * k * scale) ** 2
    for p in numba.prange(n_poses):
        cx = centres[p, 0]
        cy = centres[p, 1]
        zero = density[p, 0] * 0.0
        direct = np.zeros(n_points, dtype=density.dtype)
        gx = np.empty(3 * n)
        gy = np.empty(3 * n)
        weight = np.empty(3 * n, dtype=density.dtype)
        count = 0
        for j in range(n):
            h = length[j]
            mx = mid[j, 0] - cx
            my = mid[j, 1] - cy
            r = math.sqrt(mx * mx + my * my)
            if not expand or r < FAR * scale or r - scale < NEAR * h:
                for q in range(n_points):
                    direct[q] += density[p, j] * _slp(points[p, q, 0], points[p, q, 1], j,
                                                      False, pan, k, log_k)
                continue
            if k * (r - scale - 0.5 * h) > _CUT:
                continue
            if r - scale >= FAR_MIDPOINT * h:
                gx[count] = mx
                gy[count] = my
                weight[count] = h * density[p, j]
                count += 1
            else:
                for g in range(3):
                    gx[count] = g3p[j, g, 0] - cx
                    gy[count] = g3p[j, g, 1] - cy
                    weight[count] = g3w[j, g] * density[p, j]
                    count += 1
        a_cos = np.zeros(ORDER + 1, dtype=density.dtype)
        a_sin = np.zeros(ORDER + 1, dtype=density.dtype)
        if count > 0:
            previous = np.empty(count)
            current = np.empty(count)
            step = np.empty(count)
            c1 = np.empty(count)
            s1 = np.empty(count)
            cn = np.empty(count)
            sn = np.empty(count)
            total0 = zero
            for i in range(count):
                r = math.sqrt(gx[i] * gx[i] + gy[i] * gy[i])
                if k > 0.0:
                    kt0, xk1 = k0_xk1(k * r)
                else:
                    kt0, xk1 = -math.log(r), 1.0
                previous[i] = kt0
                current[i] = 0.5 * scale / r * xk1
                step[i] = scale / r
                c1[i] = gx[i] / r
                s1[i] = gy[i] / r
                cn[i] = c1[i]
                sn[i] = s1[i]
                total0 += weight[i] * kt0
            a_cos[0] = total0
            for m in range(1, ORDER + 1):
                sum_c = zero
                sum_s = zero
                for i in range(count):
                    term = current[i]
                    sum_c += weight[i] * (term * cn[i])
                    sum_s += weight[i] * (term * sn[i])
                    nxt = a2 * previous[i] + m * step[i] * term
                    previous[i] = term
                    current[i] = nxt
                    c = cn[i]
                    cn[i] = c * c1[i] - sn[i] * s1[i]
                    sn[i] = sn[i] * c1[i] + c * s1[i]
                a_cos[m] = sum_c
                a_sin[m] = sum_s
        it = np.empty(ORDER + 1)
        for q in range(n_points):
            total = direct[q]
            if count > 0:
                ex = points[p, q, 0] - cx
                ey = points[p, q, 1] - cy
                rho = math.sqrt(ex * ex + ey * ey)
                _scaled_i(rho, scale, k, it)
                it[0] += 1.0
                e1 = ex / rho if rho > 0.0 else 1.0
                f1 = ey / rho if rho > 0.0 else 0.0
                cq, sq = 1.0, 0.0
                local = zero
                for m in range(ORDER + 1):
                    factor = it[m] if m == 0 else 2.0 * it[m]
                    local += factor * (a_cos[m] * cq + a_sin[m] * sq)
                    cq, sq = cq * e1 - sq * f1, sq * e1 + cq * f1
                total += _INV_2PI * local
            out[p, q] = total
