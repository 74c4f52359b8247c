"""Finite-element reference for the 2D modal transmission problems (scikit-fem, P2 triangles).

For a wavenumber ``k ≥ 0`` (``k = 0``: the 2D Laplace problem of line electrodes; ``k > 0``: one
mode of the cosine transform, ``docs/physics.md``) the perturbation ``u_s = u − u₀`` of the
incident field ``u₀ = ũ₀/γ_water`` satisfies, with κ the contrast of each region (1 in water)::

    ∫ κ (∇u_s·∇v + k² u_s v) + ∫_Γout β u_s v = −Σ_obstacles (κ − 1) ∫ (∇u₀·∇v + k² u₀ v)

for every test function v — the weak form of the transmission problem written for the smooth
``u₀`` inside the obstacles, so the point sources never enter the mesh. On the outer circle of
radius R the Robin coefficient ``β = k (K₀ + K₂)(kR) / (2 K₁(kR))`` (``1/R`` for k = 0) is exact
for the dipole mode that dominates far away. Perfect conductors are holes in the mesh: for
``k > 0`` their total potential is 0 (``u_s = −u₀`` on the hole); for ``k = 0`` each floats —
all its boundary degrees of freedom share one unknown potential V (``u_s = V − u₀``), and the
equation of that unknown, tested with the sum of their basis functions, is zero net current.
Both are imposed exactly, through a prolongation ``P`` from the reduced unknowns.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sparse
import scipy.sparse.linalg as splinalg
import scipy.special as sp
import shapely

from ..._validation import as_finite_array, check_positive
from ...errors import GeometryError, ParameterError
from ...scene.scene import Scene
from .mesh import FemMesh, mesh_scene

__all__ = ["FemReference", "incident_fields"]


def incident_fields(points: np.ndarray, sources: np.ndarray, currents: np.ndarray,
                    wavenumber: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``ũ₀ = Σ I_j G_k(x − c_j)`` and its gradient at points ``(2, …)``; returns (u, ux, uy).

    ``G_k = K₀(k r) / 2π`` for ``k > 0`` and ``−ln r / 2π`` for ``k = 0``.

    Parameters
    ----------
    points : ndarray, shape ``(2, ...)``
        Evaluation points, x and y first, m.
    sources : ndarray, shape ``(J, 2)``
        Electrode positions ``c_j``, m.
    currents : ndarray, shape ``(J,)``
        Electrode currents ``I_j``.
    wavenumber : float
        The mode's wavenumber ``k`` (≥ 0), 1/m.

    Returns
    -------
    u, ux, uy : ndarray, shape ``(...)``
        ``ũ₀`` and its x and y derivatives (not divided by the water's admittivity).
    """
    x = points[0][..., None] - sources[:, 0]
    y = points[1][..., None] - sources[:, 1]
    r = np.hypot(x, y)
    if wavenumber > 0:
        value = sp.k0(wavenumber * r) / (2 * np.pi)
        flux = wavenumber * sp.k1(wavenumber * r) / (2 * np.pi * r)
    else:
        value = -np.log(r) / (2 * np.pi)
        flux = 1.0 / (2 * np.pi * r * r)
    return value @ currents, -(flux * x) @ currents, -(flux * y) @ currents


class FemReference:
    """The finite-element reference of a scene.

    Parameters
    ----------
    scene : Scene
        The obstacles and the water.
    h_min : float, default 0.004
        Mesh size (m) at the electrodes and evaluation points.
    grading : float, default 0.25
        Growth of the mesh size with distance (m/m).
    h_max, outer_radius : float, optional
        See :func:`~electrolocation.field.fem.mesh.mesh_scene`.
    """

    def __init__(self, scene: Scene, *, h_min: float = 0.004, grading: float = 0.25,
                 h_max: float | None = None, outer_radius: float | None = None) -> None:
        if not isinstance(scene, Scene):
            raise ParameterError("scene", scene, "must be a Scene")
        self.scene = scene
        self.h_min = check_positive("h_min", h_min)
        self.grading = check_positive("grading", grading)
        self.h_max = h_max
        self.outer_radius = outer_radius
        #: Degrees of freedom of the last solve (for reports).
        self.last_dofs = 0

    def mesh(self, focus: np.ndarray) -> FemMesh:
        """The locally refined mesh for a set of focus points ``(F, 2)``.

        Parameters
        ----------
        focus : array_like, shape ``(F, 2)``
            Points where the mesh is finest (electrodes and evaluation points), m.

        Returns
        -------
        FemMesh
            The mesh of :func:`~electrolocation.field.fem.mesh.mesh_scene`.
        """
        return mesh_scene(self.scene, focus, h_min=self.h_min, h_max=self.h_max,
                          grading=self.grading, outer_radius=self.outer_radius)

    def modal_potential(self, sources: object, currents: object, points: object,
                        wavenumber: float) -> np.ndarray:
        """Modal perturbation ``u_s(x; k)`` (complex) at ``points`` for the electrodes ``sources``.

        One finite-element solve, the mesh refined around the sources and the points.

        Parameters
        ----------
        sources : array_like, shape ``(J, 2)``
            Electrode positions, m (in the water).
        currents : array_like, shape ``(J,)``
            Electrode currents, one per source.
        points : array_like, shape ``(M, 2)``
            Evaluation points, m (in the water).
        wavenumber : float
            The mode's wavenumber ``k`` (≥ 0), 1/m.

        Returns
        -------
        ndarray of complex, shape ``(M,)``
            The perturbation ``u − u₀``, divided by the water's admittivity.

        Raises
        ------
        ParameterError
            If ``k < 0`` or the currents do not match the sources.
        GeometryError
            If a source or a point is not in the water.
        """
        from skfem import Basis, BilinearForm, ElementTriP2, FacetBasis, LinearForm, MeshTri, asm
        from skfem.helpers import dot, grad

        src = as_finite_array("sources", sources, last_dim=2).reshape(-1, 2)
        pts = as_finite_array("points", points, last_dim=2).reshape(-1, 2)
        cur = as_finite_array("currents", currents).reshape(-1)
        k = float(wavenumber)
        if k < 0 or cur.shape != (len(src),):
            raise ParameterError("wavenumber", wavenumber, "needs k ≥ 0 and one current per source")
        for name, values in (("sources", src), ("points", pts)):
            if np.any(self.scene.signed_distance(values) <= 0):
                raise GeometryError(name, values.tolist(), "must lie in the water")
        fem = self.mesh(np.vstack([src, pts]))
        mesh = MeshTri(fem.points, fem.triangles)
        element = ElementTriP2()
        basis = Basis(mesh, element)
        stiffness = BilinearForm(lambda u, v, w: dot(grad(u), grad(v)) + k * k * u * v)

        def rhs_form(v, w):
            value, gx, gy = incident_fields(w.x, src, cur, k)
            return gx * grad(v)[0] + gy * grad(v)[1] + k * k * value * v

        size = basis.N
        matrix = sparse.csr_matrix((size, size), dtype=complex)
        rhs = np.zeros(size, dtype=complex)
        for region in np.unique(fem.region):
            cells = np.flatnonzero(fem.region == region)
            part = Basis(mesh, element, elements=cells)
            kappa = 1.0 if region < 0 else fem.bodies[region].contrast
            matrix = matrix + kappa * asm(stiffness, part)
            if region >= 0:
                rhs -= (kappa - 1.0) * asm(LinearForm(rhs_form), part)
        midpoints = mesh.p[:, mesh.facets].mean(axis=1)
        boundary = mesh.boundary_facets()
        distance = np.hypot(*(midpoints[:, boundary] - fem.centre[:, None]))
        outer = boundary[distance > 0.999 * fem.outer_radius * np.cos(np.pi / 16)]
        radius = fem.outer_radius
        beta = 1.0 / radius if k == 0 else k * (sp.k0(k * radius) + sp.kn(2, k * radius)) / (
            2 * sp.k1(k * radius))
        outer_basis = FacetBasis(mesh, element, facets=outer)
        matrix = matrix + beta * asm(BilinearForm(lambda u, v, w: u * v), outer_basis)
        # perfect conductors (holes): lifting and one floating unknown per conductor (k = 0)
        lifting = np.zeros(size, dtype=complex)
        fixed = np.zeros(size, dtype=bool)
        columns = []
        inner = np.setdiff1d(boundary, outer)
        if len(inner):
            owner = np.array([
                int(np.argmin([shapely.distance(shapely.points(m), b.geometry)
                               for b in fem.bodies])) for m in midpoints[:, inner].T
            ])
            for index, body in enumerate(fem.bodies):
                if not body.conductor:
                    continue
                dofs = basis.get_dofs(facets=inner[owner == index]).all()
                value, _, _ = incident_fields(basis.doflocs[:, dofs], src, cur, k)
                lifting[dofs] = -value
                fixed[dofs] = True
                if k == 0:
                    columns.append(dofs)
        free = np.flatnonzero(~fixed)
        rows = [free, *columns]
        prolong = sparse.csr_matrix(
            (np.ones(sum(len(r) for r in rows)),
             (np.concatenate(rows),
              np.concatenate([np.arange(len(free))] + [np.full(len(c), len(free) + i)
                                                        for i, c in enumerate(columns)]))),
            shape=(size, len(free) + len(columns)),
        )
        reduced = (prolong.T @ matrix @ prolong).tocsc()
        load = prolong.T @ (rhs - matrix @ lifting)
        solution = prolong @ splinalg.spsolve(reduced, load) + lifting
        self.last_dofs = size
        values = basis.probes(pts.T) @ solution
        return values / self.scene.water_admittivity
