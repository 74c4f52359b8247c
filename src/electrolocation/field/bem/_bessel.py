"""Numerical kernel: the modified Bessel functions K₀ and K₁ for the compiled BEM kernels.

The 2.5D solver evaluates ``K₀(k r)`` and ``K₁(k r)`` some 10⁶ times per pose and per scene
assembly; SciPy's ``k0``/``k1`` cost about 200 ns each here and cannot be called from numba, so
this module evaluates them inline at full double precision:

* ``0 < x ≤ 2``: the convergent series (Abramowitz & Stegun 9.6.11, 9.6.13) with ``t = x²/4``::

      K₀(x) = −ln(x/2) I₀(x) + Σ ψ(n+1) tⁿ/(n!)²,
      x K₁(x) = 1 + 2t ln(x/2) Σ tⁿ/(n!(n+1)!) − t Σ (ψ(n+1) + ψ(n+2)) tⁿ/(n!(n+1)!),

  fourteen terms (the last is below 10⁻¹⁷ at t = 1);
* ``2 < x ≤ 60``: ``eˣ √x K_ν(x)`` as Chebyshev series of degree 9 in ``s = 2/x`` on five
  pieces (edges 2, 3.5, 6, 11, 22, 60), fitted to SciPy's ``k0e``/``k1e`` at 200 Chebyshev nodes
  per piece (maximum relative error 5·10⁻¹⁵ on 5,001 points per piece;
  ``tests/field/test_bem_kernels.py`` checks 10⁻¹³ against SciPy). Short pieces keep the
  Clenshaw recurrences short, which is what the evaluation time depends on;
* ``x > 60``: eight terms of the asymptotic series (relative error < 10⁻¹²; such values are
  below 10⁻²⁶ and only ever added to much larger ones).

Also provided: ``K₀(x) + ln x`` (regular at 0; the smooth remainder after the logarithm of a
near-singular panel integral is subtracted analytically) and ``x K₁(x)`` (→ 1 at 0).
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["k0", "k0_plus_log", "k0_xk1", "x_k1"]

_EULER_GAMMA = 0.57721566490153286061
_LN2 = 0.69314718055994530942
_TERMS = 14
_SWITCH = 2.0
_LARGE = 60.0
_ROOT_HALF_PI = math.sqrt(0.5 * math.pi)
# Contraction to fused multiply-adds only; no assumptions about NaN or infinity.
_FAST = {"contract"}


def _series_coefficients() -> tuple[np.ndarray, ...]:
    n = np.arange(_TERMS)
    fact = np.array([math.factorial(int(i)) for i in n], dtype=float)
    psi = -_EULER_GAMMA + np.concatenate([[0.0], np.cumsum(1.0 / np.arange(1, _TERMS))])
    psi_next = psi + 1.0 / (n + 1.0)
    i0 = 1.0 / fact**2
    p0 = psi / fact**2
    i1 = 1.0 / (fact * fact * (n + 1.0))
    p1 = (psi + psi_next) * i1
    arrays = tuple(np.ascontiguousarray(a[::-1]) for a in (i0, p0, i1, p1))  # for Horner
    for array in arrays:
        array.flags.writeable = False
    return arrays


# Read-only constants (reversed for Horner's scheme); numba freezes them into the kernels.
_I0, _P0, _I1, _P1 = _series_coefficients()

_K0_PIECES = np.array([
    [  # x in [2, 3.5]
        1.20196851653308801e+00, -1.20237371311275373e-02, 2.18396504571565262e-04,
        -6.20914205962720395e-06, 2.25861666491664689e-07, -9.65082402089824669e-09,
        4.62839463359835439e-10, -2.42361374343566736e-11, 1.36074254577916570e-12,
        -8.08784303953009356e-14,
    ],
    [  # x in [3.5, 6]
        1.22167260492862306e+00, -7.54398467508505133e-03, 9.01929052658153463e-05,
        -1.76192117554818370e-06, 4.54358430580045088e-08, -1.40976696971831412e-09,
        5.00455708237973077e-11, -1.97056527416300051e-12, 8.43433259882570838e-14,
        -3.84406880718744304e-15,
    ],
    [  # x in [6, 11]
        1.23447909321366400e+00, -5.21475381534051031e-03, 4.48953379208202758e-05,
        -6.56139475228590686e-07, 1.30417467885361078e-08, -3.19503651843550106e-10,
        9.13624714002205989e-12, -2.94731926861159456e-13, 1.04778720360654517e-14,
        -4.00514442599397818e-16,
    ],
    [  # x in [11, 22]
        1.24303447534340750e+00, -3.31362661172520745e-03, 1.87467065348270970e-05,
        -1.86099931226718764e-07, 2.58313491396324163e-09, -4.52500572719024740e-11,
        9.44406875665148759e-13, -2.26048911969358427e-14, 6.30263036450538949e-16,
        1.16725944211250038e-17,
    ],
    [  # x in [22, 60]
        1.24853876188698543e+00, -2.17998932338035051e-03, 8.32149660691445554e-06,
        -5.72256083392867893e-08, 5.63390684199684153e-10, -7.15081020739792941e-12,
        1.10294503035441810e-13, -1.93901477906198744e-15, 8.60658283205700796e-17,
        4.21567453389670518e-17,
    ],
])
_K1_PIECES = np.array([
    [  # x in [2, 3.5]
        1.42009837836398312e+00, 4.18662917470653678e-02, -4.17253377135676825e-04,
        9.87146930921928307e-06, -3.27313566208132091e-07, 1.32136431823809757e-08,
        -6.09590010234308012e-10, 3.10265310387481280e-11, -1.70428329827916158e-12,
        9.95963520316975042e-14,
    ],
    [  # x in [3.5, 6]
        1.35309376067923881e+00, 2.48724610256189395e-02, -1.64221548536037541e-04,
        2.68190870438895956e-06, -6.32625484902809376e-08, 1.85966404603461672e-09,
        -6.36478062334779266e-11, 2.44061456832551705e-12, -1.02289060941315827e-13,
        4.64063671203865423e-15,
    ],
    [  # x in [6, 11]
        1.31156269273164705e+00, 1.65697359202291276e-02, -7.90487208562018170e-05,
        9.68319859198045881e-07, -1.76421028228525781e-08, 4.10176041073242819e-10,
        -1.13243294214008145e-11, 3.56269679282446024e-13, -1.23578033320174407e-14,
        5.33091503182062723e-16,
    ],
    [  # x in [11, 22]
        1.28468136831605406e+00, 1.02635177238437937e-02, -3.22295039467161096e-05,
        2.68535553553815985e-07, -3.42057542043324997e-09, 5.69226188065860978e-11,
        -1.14796588762056829e-12, 2.68685902374236542e-14, -6.60124401003636336e-16,
        4.82793131882160890e-17,
    ],
    [  # x in [22, 60]
        1.26776031835634195e+00, 6.63902616315101106e-03, -1.40760125622646462e-05,
        8.12932254572064226e-08, -7.34854735308294661e-10, 8.86484934821588144e-12,
        -1.32116011186069002e-13, 2.33978069769412388e-15, -3.92183013070363722e-17,
        2.20815195835019773e-17,
    ],
])
_K0_PIECES.flags.writeable = False
_K1_PIECES.flags.writeable = False
#: Upper ends of the Chebyshev pieces (x); piece i covers (_EDGES[i-1], _EDGES[i]].
_EDGES = (3.5, 6.0, 11.0, 22.0, 60.0)



@numba.njit(cache=True, fastmath=_FAST, inline="always")
def _horner(c, t):
    value = 0.0
    for i in range(c.shape[0]):
        value = value * t + c[i]
    return value


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def _clenshaw(c, t):
    b1 = 0.0
    b2 = 0.0
    t2 = 2.0 * t
    for i in range(c.shape[0] - 1, 0, -1):
        b1, b2 = t2 * b1 - b2 + c[i], b1
    return t * b1 - b2 + c[0]


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def _piece(x):
    """Chebyshev piece index and variable t ∈ [−1, 1] for 2 < x ≤ 60."""
    lower = 2.0
    piece = 0
    for upper in _EDGES:
        if x <= upper:
            break
        lower = upper
        piece += 1
    s_lo = 2.0 / _EDGES[piece]
    return piece, 2.0 * (2.0 / x - s_lo) / (2.0 / lower - s_lo) - 1.0


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def _scaled0(x):
    """eˣ√x K₀(x) for x > 2."""
    if x <= _LARGE:
        piece, t = _piece(x)
        return _clenshaw(_K0_PIECES[piece], t)
    u = 1.0 / (8.0 * x)
    return _ROOT_HALF_PI * (1.0 + u * (-1.0 + u * (4.5 + u * (-37.5 + u * (459.375 + u * (
        -7441.875 + u * (150077.8125 + u * -3623307.1875)))))))


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def _scaled1(x):
    """eˣ√x K₁(x) for x > 2."""
    if x <= _LARGE:
        piece, t = _piece(x)
        return _clenshaw(_K1_PIECES[piece], t)
    u = 1.0 / (8.0 * x)
    return _ROOT_HALF_PI * (1.0 + u * (3.0 + u * (-7.5 + u * (52.5 + u * (-590.625 + u * (
        9095.625 + u * (-177364.6875 + u * 4180739.0625)))))))


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def k0(x):
    """K₀(x) for x > 0."""
    if x <= _SWITCH:
        t = 0.25 * x * x
        return -math.log(0.5 * x) * _horner(_I0, t) + _horner(_P0, t)
    return _scaled0(x) * math.exp(-x) / math.sqrt(x)


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def x_k1(x):
    """The product x K₁(x) for x ≥ 0 (equal to 1 at 0)."""
    if x <= _SWITCH:
        if x == 0.0:
            return 1.0
        t = 0.25 * x * x
        return 1.0 + 2.0 * t * math.log(0.5 * x) * _horner(_I1, t) - t * _horner(_P1, t)
    return _scaled1(x) * math.exp(-x) * math.sqrt(x)


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def k0_plus_log(x):
    """K₀(x) + ln x for x ≥ 0 (equal to ln 2 − γ at 0)."""
    if x <= _SWITCH:
        t = 0.25 * x * x
        p0 = _horner(_P0, t)
        if x == 0.0:
            return _LN2 + p0
        return -math.log(0.5 * x) * (_horner(_I0, t) - 1.0) + _LN2 + p0
    return _scaled0(x) * math.exp(-x) / math.sqrt(x) + math.log(x)


@numba.njit(cache=True, fastmath=_FAST, inline="always")
def k0_xk1(x):
    """(K₀(x), x K₁(x)) for x > 0, sharing the logarithm or the exponential."""
    if x <= _SWITCH:
        t = 0.25 * x * x
        log_half = math.log(0.5 * x)
        k0_value = -log_half * _horner(_I0, t) + _horner(_P0, t)
        return k0_value, 1.0 + 2.0 * t * log_half * _horner(_I1, t) - t * _horner(_P1, t)
    if x <= _LARGE:
        piece, t = _piece(x)
        s0 = _clenshaw(_K0_PIECES[piece], t)
        s1 = _clenshaw(_K1_PIECES[piece], t)
    else:
        s0 = _scaled0(x)
        s1 = _scaled1(x)
    root = math.sqrt(x)
    decay = math.exp(-x)
    return s0 * decay / root, s1 * decay * root
