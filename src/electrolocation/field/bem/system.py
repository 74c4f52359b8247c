"""The scene-only part of the solver: one factorised boundary-integral system per wavenumber.

With the perturbation written as a single layer ``u_s = S_k[φ]`` over all boundaries (normals
from the material into the water), the flux condition gives on every boundary
(``docs/physics.md``)::

    (λ I + K_k*) φ = −∂u₀/∂n,   λ = (κ + 1) / (2(κ − 1)),   κ = γ_body / γ_water,

collocated at the panel midpoints. The incident potential is ``u₀ = ũ₀ / γ_water`` with ``ũ₀`` a
sum of real kernels, so the right-hand side is real and ``1/γ_water`` is applied at the end; the
matrix is real unless some λ is complex.

Perfect conductors are not a huge κ: ``½ I + K_k*`` (κ → ∞) is nearly singular for small k
(its smallest eigenvalue, on the equilibrium density, is ≈ (ka)² ln(1/ka) for a disc of radius
a) and singular at ``k = 0``, so discretisation errors would be amplified without bound. For
``k > 0`` an infinitely tall conductor sits at the potential at infinity, so the total modal
potential vanishes inside it; that is imposed through the interior Robin condition
``∂u/∂n⁻ + η u = 0`` on the conductor's rows::

    (½ I + K_k* + η S_k) φ = −∂u₀/∂n − η u₀,   η = 2π / perimeter (1/m),

uniquely solvable for every ``k ≥ 0`` (a combined-field operator) and second kind, so it
converges like the dielectric rows. For ``k = 0`` (the 2D problem, the ``n = 0`` mode of finite
depth) each conductor floats instead: its potential ``V_c`` is one more unknown (the condition
becomes ``∂u/∂n⁻ + η (u − V_c) = 0``, so ``u = V_c`` inside) and its net current ``∫ φ ds`` is
zero (a bordered system)::

    [ A    E ] [φ  ]   [b]        E[i, c] = −η_i for the rows of conductor c,
    [ Wᵀ   0 ] [V_c] = [0],       W[l, c] = panel length h_l on conductor c.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ..._validation import check_choice
from ._expansion import flux_expanded, single_layer_expanded
from ._kernels import incident, single_layer, system_matrix
from .panels import Panels

__all__ = ["PRECISIONS", "ModalSystem", "assemble", "factorise", "invert", "perturbation",
           "right_hand_side", "single_layer_at", "solve_density"]


@dataclass(frozen=True)
class ModalSystem:
    """One wavenumber's system, ready for batches of right-hand sides.

    The matrix is LU-factorised once (LAPACK ``getrf``) and its inverse formed from the factors
    (``getri``): a batch of poses is then one matrix product, which runs 1.6–2.5× faster here
    than the pair of triangular solves of ``getrs`` with the same factors, at the same memory
    (the factors are dropped). Complex inverses are kept as real and imaginary parts, since the
    right-hand sides are real: two real products instead of one complex one with half its
    multiplications by zero. The systems are second-kind (condition numbers of order 10–100),
    so the inverse loses no accuracy that the factors would keep.

    A single-precision system (:func:`invert`) keeps its float32 LU factors instead, solved by
    ``getrs``: it serves a few poses at a time, where a solve reads the factors once either
    way, and it skips ``getri``, two thirds of the factorisation's time.

    Parameters
    ----------
    wavenumber : float
        The wavenumber k, 1/m (0: the 2D problem, with floating conductors).
    inverse_real : ndarray, shape ``(N + C, N + C)``, or None
        Real part of the inverse; C floating conductors (``k = 0`` only). None with ``factors``.
    inverse_imag : ndarray, shape ``(N + C, N + C)``, optional
        Imaginary part, or ``None`` for a real system.
    panels : int
        Number of panels N (the system has N + C rows).
    factors : tuple, optional
        ``(lu, pivots)`` of ``scipy.linalg.lu_factor`` in single precision, in place of the
        inverse.
    """

    wavenumber: float
    #: Real part of the inverse, shape ``(N + C, N + C)`` (None for a factored system).
    inverse_real: np.ndarray | None
    #: Imaginary part, or ``None`` for a real system.
    inverse_imag: np.ndarray | None
    #: Number of panels N (the system has N + number of floating conductors rows).
    panels: int
    #: ``(lu, pivots)`` of a single-precision system, or None.
    factors: tuple | None = None

    @property
    def size(self) -> int:
        """Number of rows of the system."""
        if self.factors is not None:
            return int(self.factors[0].shape[0])
        return int(self.inverse_real.shape[0])

    @property
    def nbytes(self) -> int:
        """Memory held, bytes."""
        if self.factors is not None:
            return int(self.factors[0].nbytes + self.factors[1].nbytes)
        extra = 0 if self.inverse_imag is None else self.inverse_imag.nbytes
        return int(self.inverse_real.nbytes + extra)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Solutions for real right-hand sides ``(P, N + C)``, shape ``(P, N + C)``.

        Parameters
        ----------
        rhs : ndarray, shape ``(P, N + C)``
            Real right-hand sides, one row per electrode set.

        Returns
        -------
        ndarray, shape ``(P, N + C)``
            Real, or complex for a complex system.
        """
        if self.factors is not None:  # a single-precision system (see invert)
            lu, pivots = self.factors
            x = scipy.linalg.lu_solve((lu, pivots), rhs.T.astype(lu.dtype), check_finite=False)
            return x.T.astype(np.complex128 if np.iscomplexobj(x) else np.float64)
        real = rhs @ self.inverse_real.T
        if self.inverse_imag is None:
            return real
        return real + 1j * (rhs @ self.inverse_imag.T)


def _floating(panels: Panels, wavenumber: float) -> list[int]:
    if wavenumber > 0.0:
        return []
    return [i for i, body in enumerate(panels.bodies) if body.kind == "conductor"]


def assemble(panels: Panels, wavenumber: float) -> np.ndarray:
    """The collocation matrix (bordered for floating conductors when k = 0).

    Dielectric rows hold ``λ I + K_k*``, conductor rows the combined condition
    ``½ I + K_k* + η S_k`` (the module notes); for ``k = 0`` each conductor adds a column
    ``−η`` (its potential) and a row of panel lengths (zero net current).

    Parameters
    ----------
    panels : Panels
        The boundary discretisation (N panels).
    wavenumber : float
        The wavenumber k, 1/m (≥ 0).

    Returns
    -------
    numpy.ndarray, shape ``(N + C, N + C)``
        Real if every dielectric λ is real, else complex; C floating conductors.
    """
    n = panels.count
    floating = _floating(panels, wavenumber)
    lam = panels.lam
    dtype = float if np.all(lam.imag == 0.0) else complex
    size = n + len(floating)
    block = np.empty((n, n))
    system_matrix(panels.kernel_data, panels.normal, panels.robin, float(wavenumber), block)
    if floating or dtype is complex:
        matrix = np.zeros((size, size), dtype=dtype)
        matrix[:n, :n] = block
    else:
        matrix = block
    matrix[np.arange(n), np.arange(n)] += lam if dtype is complex else lam.real
    for column, index in enumerate(floating):
        body = panels.bodies[index]
        rows = slice(body.first, body.last)
        matrix[rows, n + column] = -panels.robin[rows]  # … − η V_c: V_c the potential
        matrix[n + column, rows] = panels.length[rows]
    return matrix


#: Floating-point precisions of a system's inverse.
PRECISIONS = ("double", "single")


def factorise(panels: Panels, wavenumber: float, precision: str = "double") -> ModalSystem:
    """Assemble, LU-factorise and invert the system of one wavenumber.

    Parameters
    ----------
    panels : Panels
        The boundary discretisation.
    wavenumber : float
        The wavenumber k, 1/m (≥ 0).
    precision : {"double", "single"}, default "double"
        Of the inverse (see :func:`invert`).

    Returns
    -------
    ModalSystem
    """
    return invert(assemble(panels, wavenumber), wavenumber, panels.count, precision)


def invert(matrix: np.ndarray, wavenumber: float, panels: int,
           precision: str = "double") -> ModalSystem:
    """The :class:`ModalSystem` of an assembled matrix (which it overwrites).

    ``"single"`` factorises in float32 and keeps the LU factors (no inverse): half the memory,
    a third of the factorisation's time, and about half the time of a solve for a few poses,
    which reads every system once (memory-bound). The systems are second kind
    (condition numbers of order 10–100), so single precision moves an image by about 10⁻⁷ of
    its size (measured 5·10⁻⁸ on ``obstacle-field``) — far below the discretisation error —
    but it is not the reference solver: the fast scene model uses it only for its fallback.

    Parameters
    ----------
    matrix : numpy.ndarray, shape ``(N + C, N + C)``
        From :func:`assemble`, real or complex; overwritten.
    wavenumber : float
        Its wavenumber k, 1/m.
    panels : int
        Number of panels N.
    precision : {"double", "single"}, default "double"
        Of the factorisation and the inverse.

    Returns
    -------
    ModalSystem
    """
    precision = check_choice("precision", precision, PRECISIONS)
    if precision == "single":
        matrix = matrix.astype(np.complex64 if np.iscomplexobj(matrix) else np.float32)
        factors = scipy.linalg.lu_factor(matrix, overwrite_a=True, check_finite=False)
        return ModalSystem(float(wavenumber), None, None, panels, factors=factors)
    lu, pivots = scipy.linalg.lu_factor(matrix, overwrite_a=True, check_finite=False)
    getri = scipy.linalg.get_lapack_funcs("getri", (lu,))
    inverse, info = getri(lu, pivots, lwork=max(1, 64 * lu.shape[0]), overwrite_lu=True)
    if info != 0:  # pragma: no cover - getrf would have flagged a singular matrix
        raise np.linalg.LinAlgError(f"getri failed (info={info}) at k = {wavenumber:g}")
    if np.iscomplexobj(inverse):
        return ModalSystem(float(wavenumber), np.ascontiguousarray(inverse.real),
                           np.ascontiguousarray(inverse.imag), panels)
    return ModalSystem(float(wavenumber), inverse, None, panels)


def right_hand_side(panels: Panels, system: ModalSystem, sources: np.ndarray,
                    currents: np.ndarray, centres: np.ndarray | None = None,
                    scale: float = 0.0) -> np.ndarray:
    """Right-hand sides ``−∂ũ₀/∂n`` (and the conductors' Robin terms) for a batch of electrode sets.

    Parameters
    ----------
    panels : Panels
        The boundary discretisation (N panels).
    system : ModalSystem
        The factorised system of one wavenumber on ``panels`` (its size and wavenumber).
    sources : numpy.ndarray, shape ``(P, J, 2)``
        Electrode positions, m.
    currents : numpy.ndarray, shape ``(J,)``
        Electrode currents, A (A/m for line electrodes).
    centres : numpy.ndarray, shape ``(P, 2)``, optional
        Sensor centres: with ``scale`` (the radius in metres that holds every electrode), the
        right-hand side uses the multipole expansion of :mod:`._expansion` for far panels.
    scale : float, default 0.0
        The radius (m) about ``centres`` that holds every electrode; used only with
        ``centres``.

    Returns
    -------
    numpy.ndarray, shape ``(P, N + C)``
        Real; the rows of floating conductors (``k = 0``) are zero.
    """
    n = panels.count
    rhs = np.zeros((sources.shape[0], system.size))
    if centres is None:
        incident(panels.mid, panels.normal, panels.robin, sources, currents,
                 system.wavenumber, rhs[:, :n])
    else:
        flux_expanded(panels.mid, panels.normal, panels.robin, sources, currents, centres,
                      scale, system.wavenumber, rhs[:, :n])
    return rhs


def solve_density(panels: Panels, system: ModalSystem, sources: np.ndarray,
                  currents: np.ndarray, centres: np.ndarray | None = None,
                  scale: float = 0.0) -> np.ndarray:
    """Densities ``γ_water · φ`` for a batch of electrode sets.

    Parameters
    ----------
    panels, system, sources, currents, centres, scale
        As for :func:`right_hand_side` (the system is also solved).

    Returns
    -------
    numpy.ndarray, shape ``(P, N)``
        Real or complex, as the system.
    """
    density = system.solve(right_hand_side(panels, system, sources, currents, centres, scale))
    return np.ascontiguousarray(density[:, :panels.count])


def single_layer_at(panels: Panels, system: ModalSystem, density: np.ndarray,
                    points: np.ndarray, centres: np.ndarray | None = None,
                    scale: float = 0.0) -> np.ndarray:
    """The single layer ``S_k[density]`` at points, for a batch of densities.

    Parameters
    ----------
    panels : Panels
        The boundary discretisation (N panels).
    system : ModalSystem
        The system whose wavenumber ``k`` the layer has.
    density : numpy.ndarray, shape ``(P, N)``
        Panel densities (real or complex), one row per electrode set.
    points : numpy.ndarray, shape ``(P, M, 2)``
        Evaluation points in the water, m.
    centres, scale : optional
        Sensor centres ``(P, 2)`` and the radius (m) holding every point: far panels then
        interact through the local expansions of :mod:`._expansion`.

    Returns
    -------
    numpy.ndarray, shape ``(P, M)``
        Of the density's type.
    """
    density = np.ascontiguousarray(density)
    out = np.empty(points.shape[:2], dtype=density.dtype)
    if centres is None:
        single_layer(points, panels.kernel_data, system.wavenumber, density, out)
    else:
        single_layer_expanded(points, centres, scale, panels.kernel_data, system.wavenumber,
                              density, out)
    return out


def perturbation(panels: Panels, system: ModalSystem, sources: np.ndarray,
                 currents: np.ndarray, points: np.ndarray, centres: np.ndarray | None = None,
                 scale: float = 0.0) -> np.ndarray:
    """The modal perturbation ``γ_water · ũ_s`` at points, for a batch of electrode sets.

    Parameters
    ----------
    panels : Panels
        The boundary discretisation.
    system : ModalSystem
        The factorised system of one wavenumber on ``panels``.
    sources : numpy.ndarray, shape ``(P, J, 2)``
        Electrode positions, m.
    currents : numpy.ndarray, shape ``(J,)``
        Electrode currents, A (A/m for line electrodes).
    points : numpy.ndarray, shape ``(P, M, 2)``
        Evaluation points in the water, m.
    centres, scale : optional
        Sensor centres ``(P, 2)`` and the radius (m) holding every electrode and point: far
        panels then interact through the expansions of :mod:`._expansion`.

    Returns
    -------
    numpy.ndarray, shape ``(P, M)``
        Real or complex, as the system; divide by ``γ_water`` for ``ũ_s``.
    """
    density = solve_density(panels, system, sources, currents, centres, scale)
    return single_layer_at(panels, system, density, points, centres, scale)
