"""The finite-element reference against exact solutions (it must be trustworthy itself)."""

import numpy as np
import pytest

pytest.importorskip("skfem")
pytest.importorskip("triangle")

from electrolocation.errors import GeometryError
from electrolocation.field.bem import exact
from electrolocation.field.fem import FemReference, mesh_scene
from electrolocation.materials import Material
from electrolocation.scene import Scene, circle

WATER = Material("w", 1.0, 1.0)
SOURCES = np.array([[0.12, 0.03], [0.10, -0.05]])
CURRENTS = np.array([1.0, -0.6])
POINTS = np.array([[0.09, 0.0], [0.0, 0.10], [-0.08, -0.07], [0.20, 0.20]])


@pytest.mark.parametrize(("label", "contrast", "k"), [
    ("dielectric", 0.2, 0.0), ("conductor", np.inf, 0.0), ("dielectric", 0.2, 30.0),
    ("conductor", np.inf, 1.0),
])
def test_fem_disc_against_exact(label, contrast, k):
    """P2 elements, 4 mm at the focus, circle sampled at r/50: the error is dominated by the
    polygonal circle (sagitta ≈ 5·10⁻⁵ r) and the Robin truncation; 5·10⁻⁴ is 2–4× the
    measured 1–2·10⁻⁴."""
    material = Material("al", 1e12) if np.isinf(contrast) else Material("x", contrast)
    fem = FemReference(Scene((circle((0, 0), 0.05, material),), WATER, 0.0), h_min=0.004,
                       grading=0.15)
    value = fem.modal_potential(SOURCES, CURRENTS, POINTS, k)
    ref = (exact.disc_image(SOURCES, CURRENTS, POINTS, (0, 0), 0.05, contrast) if k == 0 else
           exact.disc_modal(SOURCES, CURRENTS, POINTS, (0, 0), 0.05, contrast, k))
    assert np.max(np.abs(value - ref)) < 5e-4 * np.max(np.abs(ref))


def test_mesh_is_refined_at_the_focus_and_knows_its_regions():
    scene = Scene((circle((0.0, 0.1), 0.04, Material("x", 0.5)),
                   circle((0.0, -0.1), 0.04, Material("al", 1e12))), WATER, 0.0)
    mesh = mesh_scene(scene, np.array([[0.0, 0.0]]), h_min=0.003)
    edge = np.hypot(*(mesh.points[:, mesh.triangles[0]] - mesh.points[:, mesh.triangles[1]]))
    centroid = mesh.points[:, mesh.triangles].mean(axis=1)
    near = np.hypot(*centroid) < 0.01
    assert np.median(edge[near]) < 2 * 0.003 < np.median(edge[~near])
    assert set(np.unique(mesh.region)) == {-1, 0}  # water and the dielectric; conductor is a hole
    inside_conductor = np.hypot(centroid[0], centroid[1] + 0.1) < 0.039
    assert not np.any(inside_conductor)


def test_fem_refuses_points_in_obstacles():
    fem = FemReference(Scene((circle((0, 0), 0.05, Material("x", 0.5)),), WATER, 0.0))
    with pytest.raises(GeometryError, match="water"):
        fem.modal_potential(SOURCES, CURRENTS, [[0.0, 0.0]], 0.0)
