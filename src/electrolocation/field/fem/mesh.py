"""Locally refined triangular meshes of a scene's water and dielectric obstacles (``triangle``).

The domain is a disc of radius ``outer_radius`` around the scene; dielectric obstacles are meshed
(each triangle knows its region), perfect conductors are holes. The mesh size follows

    h(x) = min(h_max, h_min + grading · dist(x, focus)),

``focus`` being the points where the solution is wanted (electrodes and receptors), the local
refinement §4.2.2 describes. Boundaries are first cut at the local size (curved outlines sampled
on the exact curve at most 1/50 of its radius apart), then Shewchuk's Triangle builds a quality mesh
(angles ≥ 30°) and refines it a few times to the per-triangle areas ``√3/4 · h(centroid)²``.

This module is independent of the boundary-element code: it is the reference that code is
checked against.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from scipy.spatial import cKDTree
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from ..._validation import check_positive
from ...errors import ParameterError
from ...materials import PERFECT_CONDUCTOR_CONTRAST
from ...scene.obstacle import Circle, Ellipse
from ...scene.scene import Scene

__all__ = ["PERFECT_CONDUCTOR_CONTRAST", "FemBody", "FemMesh", "mesh_scene"]



@dataclass(frozen=True)
class FemBody:
    """A connected piece of obstacle material.

    Parameters
    ----------
    names : tuple of str
        Names of the scene's obstacles that make it up.
    contrast : complex
        Admittivity contrast of its material against the water.
    conductor : bool
        Treated as a perfect conductor (a hole in the mesh) rather than meshed.
    geometry : shapely.geometry.Polygon
        Its outline (exterior counter-clockwise), m.
    outline : Circle or Ellipse or None
        The exact curve when the body is a single circle or ellipse, else None.
    """

    names: tuple[str, ...]
    contrast: complex
    conductor: bool
    geometry: Polygon
    outline: Circle | Ellipse | None


@dataclass(frozen=True)
class FemMesh:
    """Mesh arrays: points, triangles, region per triangle, bodies, and the outer disc.

    Parameters
    ----------
    points : ndarray, shape ``(2, P)``
        Mesh vertices, m.
    triangles : ndarray of int, shape ``(3, T)``
        Vertex indices of each triangle.
    region : ndarray of int, shape ``(T,)``
        −1 for water, else the index of the triangle's body in ``bodies``.
    bodies : tuple of FemBody
        The obstacle bodies (perfect conductors are holes).
    centre : ndarray, shape ``(2,)``
        Centre of the truncated domain, m.
    outer_radius : float
        Radius of the truncated domain, m.
    """

    points: np.ndarray
    triangles: np.ndarray
    region: np.ndarray
    bodies: tuple[FemBody, ...]
    centre: np.ndarray
    outer_radius: float


def _bodies(scene: Scene) -> tuple[FemBody, ...]:
    groups: dict[tuple, list[int]] = {}
    for i, obstacle in enumerate(scene.obstacles):
        groups.setdefault((obstacle.material, obstacle.perfect_conductor), []).append(i)
    bodies = []
    for (_, forced), indices in groups.items():
        union = shapely.union_all([scene.obstacles[i].geometry for i in indices])
        for part in getattr(union, "geoms", [union]):
            members = [i for i in indices if part.intersects(scene.obstacles[i].geometry)]
            kappa = scene.contrast(scene.obstacles[members[0]])
            conductor = bool(forced) or (
                forced is None and abs(kappa) >= PERFECT_CONDUCTOR_CONTRAST)
            if not conductor and abs(kappa - 1.0) <= 1e-12:
                continue
            outline = scene.obstacles[members[0]].outline if len(members) == 1 else None
            bodies.append(FemBody(tuple(scene.obstacles[i].name for i in members),
                                  complex(kappa), conductor, orient(part, 1.0), outline))
    return tuple(bodies)


def _sample_ring(coords: np.ndarray, size) -> np.ndarray:
    ring = coords[:-1] if np.allclose(coords[0], coords[-1]) else coords
    pieces = []
    for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        length = float(np.hypot(*(b - a)))
        s, points = 0.0, [a]
        while True:
            s += float(size((a + (b - a) * min(s / length, 1.0))[None])[0])
            if s >= length * (1 - 1e-9):
                break
            points.append(a + (b - a) * s / length)
        pieces.append(np.array(points))
    return np.concatenate(pieces)


def _sample_outline(outline: Circle | Ellipse, size, limit: float) -> np.ndarray:
    """Points on the exact curve, spaced by the local mesh size (at most ``limit``)."""
    dense = outline.points(8192)
    step = np.hypot(*np.diff(np.vstack([dense, dense[:1]]), axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(step)])
    spacing = np.minimum(size(dense), limit)
    keep, s = [0], 0.0
    while True:
        s += spacing[keep[-1]]
        if s >= arc[-1] - 0.5 * spacing[0]:
            break
        keep.append(min(int(np.searchsorted(arc, s)), len(dense) - 1))
    return dense[np.unique(keep)]


def mesh_scene(
    scene: Scene, focus: np.ndarray, *, h_min: float, h_max: float | None = None,
    grading: float = 0.25, outer_radius: float | None = None, passes: int = 3,
) -> FemMesh:
    """Mesh the water and the dielectric obstacles, refined towards ``focus``.

    Parameters
    ----------
    scene : Scene
        The obstacles and the water.
    focus : array_like, shape ``(F, 2)``
        Points (m) around which the mesh is finest.
    h_min : float
        Mesh size at the focus (m).
    h_max : float, optional
        Largest mesh size (m); default a twentieth of the outer radius.
    grading : float, default 0.25
        Growth of the mesh size with distance from the focus (m/m).
    outer_radius : float, optional
        Radius (m) of the truncated domain about the scene's centre; default ten times the
        scene's size (at least 2 m).
    passes : int, default 3
        Refinement passes of Triangle after the initial mesh.
    """
    import triangle

    focus = np.atleast_2d(np.asarray(focus, dtype=float))
    h_min = check_positive("h_min", h_min)
    grading = check_positive("grading", grading)
    xmin, ymin, xmax, ymax = scene.bounds if not scene.is_empty else (
        *focus.min(axis=0), *focus.max(axis=0))
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    extent = max(np.hypot(xmax - xmin, ymax - ymin), np.ptp(focus, axis=0).max(), 0.1)
    radius = max(10 * extent, 2.0) if outer_radius is None else check_positive(
        "outer_radius", outer_radius)
    if np.max(np.hypot(*(focus - centre).T)) >= radius or extent >= radius:
        raise ParameterError("outer_radius", radius, "must enclose the scene and the focus")
    h_max = radius / 20 if h_max is None else check_positive("h_max", h_max)
    tree = cKDTree(focus)

    def size(xy):
        return np.minimum(h_max, h_min + grading * tree.query(np.atleast_2d(xy))[0])

    bodies = _bodies(scene)
    vertices, segments, holes, regions = [], [], [], []

    def add_ring(points):
        start = sum(len(v) for v in vertices)
        vertices.append(points)
        index = start + np.arange(len(points))
        segments.append(np.column_stack([index, np.roll(index, -1)]))

    count = max(32, int(np.ceil(2 * np.pi * radius / h_max)))
    angle = 2 * np.pi * np.arange(count) / count
    add_ring(centre + radius * np.column_stack([np.cos(angle), np.sin(angle)]))
    for index, body in enumerate(bodies):
        if body.outline is not None and not body.geometry.interiors:
            curvature = min(body.outline.semi_axes) if isinstance(body.outline, Ellipse) else (
                body.outline.radius)
            add_ring(_sample_outline(body.outline, size, 0.02 * curvature))
        else:
            add_ring(_sample_ring(np.asarray(body.geometry.exterior.coords), size))
            for hole in body.geometry.interiors:
                add_ring(_sample_ring(np.asarray(hole.coords), size))
        inside = np.array(body.geometry.representative_point().coords[0])
        if body.conductor:
            holes.append(inside)
        else:
            regions.append([*inside, index + 1, 0.0])
    pslg = {"vertices": np.concatenate(vertices), "segments": np.concatenate(segments)}
    if holes:
        pslg["holes"] = np.array(holes)
    if regions:
        pslg["regions"] = np.array(regions)
    area = np.sqrt(3) / 4 * h_max**2
    mesh = triangle.triangulate(pslg, f"pq30Aa{area:.12f}")
    if "triangle_attributes" not in mesh:  # no meshed obstacle: everything is water
        mesh["triangle_attributes"] = np.zeros((len(mesh["triangles"]), 1))
    for _ in range(max(0, int(passes))):
        tri = mesh["triangles"]
        centroids = mesh["vertices"][tri].mean(axis=1)
        target = np.sqrt(3) / 4 * size(centroids) ** 2
        edges = mesh["vertices"][tri[:, 1:]] - mesh["vertices"][tri[:, :1]]
        current = 0.5 * np.abs(edges[:, 0, 0] * edges[:, 1, 1] - edges[:, 0, 1] * edges[:, 1, 0])
        if np.all(current <= 1.5 * target):
            break
        mesh = triangle.triangulate(
            {"vertices": mesh["vertices"], "triangles": tri, "segments": mesh["segments"],
             "triangle_attributes": mesh["triangle_attributes"],
             "triangle_max_area": target}, "rpq30Aa",
        )
        if "triangle_attributes" not in mesh:
            mesh["triangle_attributes"] = np.zeros((len(mesh["triangles"]), 1))
    region = np.rint(mesh["triangle_attributes"][:, 0]).astype(int) - 1
    return FemMesh(np.ascontiguousarray(mesh["vertices"].T), np.ascontiguousarray(
        mesh["triangles"].T), region, bodies, centre, radius)
