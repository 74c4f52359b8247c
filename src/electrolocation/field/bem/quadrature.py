"""Modal rules: how 2D problems at wavenumbers k combine into the potential of 3D point sources.

For z-invariant obstacles and electrodes in the plane ``z = z_s``, a cosine transform along z
turns the 3D problem into 2D transmission problems for ``−Δ + k²`` (``docs/physics.md``)::

    u(x, z_s) = Σ_i w_i ũ(x; k_i).

Three rules, all :class:`ModalRule`:

* :func:`cosine_transform_rule` — infinitely deep water, ``u = (1/π) ∫₀^∞ ũ(k) dk``. The
  integrand decays like ``exp(−2 k d)`` for a distance ``d`` to the nearest boundary and tends
  to a constant (dielectrics) or varies like ``1/ln(1/k)`` (perfect conductors) as ``k → 0``, so
  its features are spread evenly over ``ln k``. The rule is the trapezoidal rule in ``s = ln k``
  with step ``h`` from ``k_min`` to ``k_max``; the part below ``k_min``, where ``ũ`` is nearly
  constant, is summed exactly as the geometric tail of the same rule
  (``Σ_{j<0} h k_min e^{jh} = h k_min / (eʰ − 1)``), so the first weight is
  ``h k_min eʰ / (eʰ − 1)``. For integrands analytic in a strip of half-width ``a < π/2`` about
  the real ``s`` axis the error falls like ``exp(−2πa/h)``. Measured on the exact image of the
  ring sensor in a plane (``tests/field/test_bem_quadrature.py``) with ``k_min = 0.003 / L``,
  ``k_max = 10 / d_min``, for walls from ``d_min`` to 0.5 m: relative error (to the image's
  peak-to-peak) 1.3·10⁻⁴ at ``h = 0.6``, 7·10⁻⁶ at ``h = 0.5`` (the default, 25–30 nodes) and
  1·10⁻⁶ at ``h = 0.45``;
* :func:`depth_rule` — water of finite depth ``H`` with an insulating surface and floor: the
  discrete cosine series ``k_n = nπ/H`` with weights ``ε_n/H · cos²(k_n z_s)`` (``ε_0 = 1``,
  ``ε_n = 2``), the ``n = 0`` term with the 2D logarithmic kernel; modes up to
  ``n_max = ⌈H ln(1/tol) / (2π d_min)⌉`` (beyond, ``ũ_n ≲ exp(−2 k_n d_min) < tol``); zero
  weights (odd modes at mid-depth) are dropped;
* :func:`planar_rule` — the purely 2D (line-electrode) problem: the single term ``k = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..._validation import check_int_at_least, check_positive
from ...errors import ParameterError

__all__ = ["ModalRule", "cosine_transform_rule", "depth_rule", "planar_rule"]


@dataclass(frozen=True)
class ModalRule:
    """Wavenumbers and weights: ``u(x) = Σ_i weights[i] · ũ(x; wavenumbers[i])``.

    Parameters
    ----------
    wavenumbers : ndarray, shape ``(K,)``
        Wavenumbers k in 1/m, ascending; ``0`` means the 2D Laplace problem.
    weights : ndarray, shape ``(K,)``
        Weights (1/m for transforms, 1 for the planar rule).
    kind : {"2.5d", "depth", "2d"}
        Which rule it is.
    min_distance : float
        Closest approach (m) to a boundary for which the rule keeps its stated accuracy.
    description : str
        One line describing the rule.
    """

    #: Wavenumbers k in 1/m, shape ``(K,)``, ascending; ``0`` means the 2D Laplace problem.
    wavenumbers: np.ndarray
    #: Weights, shape ``(K,)`` (1/m for transforms, 1 for the planar rule).
    weights: np.ndarray
    #: ``"2.5d"``, ``"depth"`` or ``"2d"``.
    kind: str
    #: Closest approach (m) to a boundary for which the rule keeps its stated accuracy.
    min_distance: float
    #: One line describing the rule.
    description: str

    @property
    def size(self) -> int:
        """Number of wavenumbers K (one factorisation each)."""
        return int(self.wavenumbers.shape[0])


def cosine_transform_rule(
    *, min_distance: float, scene_size: float, step: float = 0.5,
    k_min: float | None = None, k_max: float | None = None,
) -> ModalRule:
    """The trapezoidal rule in ``ln k`` for ``(1/π) ∫₀^∞ ũ(k) dk`` (see the module notes).

    Parameters
    ----------
    min_distance : float
        Closest distance (m) from an electrode or receptor to a boundary that must be resolved;
        sets ``k_max = 10 / min_distance`` unless given.
    scene_size : float
        Size of the scene (m), at least 0.5 m is used; sets ``k_min = 0.003 / size``.
    step : float, default 0.5
        Step ``h`` in ``ln k``.
    k_min, k_max : float, optional
        Override the range (1/m).

    Returns
    -------
    ModalRule
    """
    d = check_positive("min_distance", min_distance)
    size = max(check_positive("scene_size", scene_size), 0.5)
    h = check_positive("k_step", step)
    if h > 2.0:
        raise ParameterError("k_step", step, "must be at most 2 (a step in ln k)")
    low = 0.003 / size if k_min is None else check_positive("k_min", k_min)
    high = 10.0 / d if k_max is None else check_positive("k_max", k_max)
    if not high > low:
        raise ParameterError("k_max", high, f"must exceed k_min = {low:g} 1/m")
    count = int(np.ceil(np.log(high / low) / h - 1e-9)) + 1
    k = low * np.exp(h * np.arange(count))
    w = h * k / np.pi
    w[0] = h * k[0] * np.exp(h) / np.expm1(h) / np.pi
    return ModalRule(
        k, w, "2.5d", d,
        f"trapezoidal rule in ln k, step {h:g}, {count} nodes from {low:.3g} to {k[-1]:.3g} 1/m",
    )


def depth_rule(
    *, depth: float, sensor_depth: float, min_distance: float, tol: float = 1e-6,
    max_modes: int = 400,
) -> ModalRule:
    """The discrete cosine series of water of finite ``depth`` (see the module notes).

    Parameters
    ----------
    depth : float
        Water depth H in metres (insulating surface at z = 0, floor at z = H).
    sensor_depth : float
        Depth z_s of the electrodes below the surface (0 < z_s < H), metres.
    min_distance : float
        Closest distance (m) to a boundary to resolve.
    tol : float, default 1e-6
        Relative size of the first neglected mode.
    max_modes : int, default 400
        Refuse rules longer than this (one factorisation per mode).

    Returns
    -------
    ModalRule
        Modes of zero weight (odd modes at mid-depth) are dropped.
    """
    big_h = check_positive("depth", depth)
    z = check_positive("sensor_depth", sensor_depth)
    if not z < big_h:
        raise ParameterError("sensor_depth", z, f"must be less than the depth {big_h:g} m")
    d = check_positive("min_distance", min_distance)
    tol = check_positive("tol", tol)
    limit = check_int_at_least("max_modes", max_modes, 1)
    n_max = int(np.ceil(big_h * np.log(1.0 / min(tol, 0.5)) / (2.0 * np.pi * d)))
    if n_max + 1 > limit:
        raise ParameterError(
            "depth", big_h, f"needs {n_max + 1} cosine modes to resolve {d:g} m at tolerance "
            f"{tol:g} (limit max_modes={limit}); use a larger min_distance or infinite depth",
        )
    n = np.arange(n_max + 1)
    k = n * np.pi / big_h
    w = np.where(n == 0, 1.0, 2.0) / big_h * np.cos(k * z) ** 2
    keep = w > 1e-12 / big_h
    return ModalRule(
        k[keep], w[keep], "depth", d,
        f"cosine series for depth {big_h:g} m at z = {z:g} m, {int(keep.sum())} of "
        f"{n_max + 1} modes",
    )


def planar_rule() -> ModalRule:
    """The single 2D Laplace problem (line electrodes)."""
    return ModalRule(np.zeros(1), np.ones(1), "2d", 0.0, "2D Laplace problem (k = 0)")
