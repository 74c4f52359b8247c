"""Boundary discretisation: a scene's obstacles as bodies and panels (straight or arcs).

Obstacles of one material that overlap or touch are merged into one *body* (the transmission
formulation needs water on the outside of every boundary). Each body is classified:

* ``"conductor"`` — a perfect conductor: its panels carry the combined (Robin) condition of
  :mod:`.system` (total potential 0 for ``k > 0``, a floating potential with zero net current
  for ``k = 0``). Chosen when the obstacle says so or, by default, when ``|κ| ≥ 10⁶``: the
  relative error of treating a finite ``κ`` as infinite is ``O(1/|κ|)``, while a merely very
  large κ makes the second-kind system nearly singular (``docs/physics.md``);
* ``"dielectric"`` — ``λ = (κ + 1) / (2(κ − 1))`` with the complex contrast κ.

Bodies with ``|κ − 1| ≤ 10⁻¹²`` are invisible and dropped. Every ring (shell and holes) is cut
into panels no longer than ``panel_size``: each polygon edge into equal straight panels, and
circles and ellipses that were not merged into arcs of equal steps of their exact parameter.
Arcs keep the exact geometry: collocation point and normal on the curve, Gauss points and
weights (with the arc-length Jacobian) on the curve. Straight panels approximating a curve would
leave an O(h) consistency error (each vertex is a corner), which the exact arcs remove. Shells
are counter-clockwise and holes clockwise, so the normal points from the material into the water
everywhere.

For the single layer of an arc at its own midpoint the logarithm is integrated here once
(``self_log``): each half-arc is mapped by ``t = t_m ± (Δ/2) v⁴``, which makes the integrand
``ln|y(t_m) − y(t)|·|y'(t)|`` smooth enough for 16-point Gauss–Legendre (error < 10⁻⁹).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from ..._validation import check_positive
from ...materials import PERFECT_CONDUCTOR_CONTRAST, Material
from ...scene.obstacle import Circle, Ellipse, Obstacle
from ...scene.scene import Scene
from ._kernels import gauss_rule

__all__ = ["PERFECT_CONDUCTOR_CONTRAST", "Body", "Panels", "discretise"]



@dataclass(frozen=True)
class Body:
    """A connected piece of obstacle material, as the solver sees it.

    Parameters
    ----------
    names : tuple of str
        Names of the scene obstacles it is made of.
    material : Material
        Their common material.
    kind : {"conductor", "dielectric"}
        How the solver treats it (see the module notes).
    contrast : complex
        Contrast κ = γ_body / γ_water (``inf`` for a perfect conductor set by the user).
    lam : complex
        Coefficient λ of the boundary integral equation (½ for conductors, unused there).
    enclosure : bool
        Whether the body has holes (water inside it).
    first, last : int
        Panels ``first … last − 1`` belong to this body.
    geometry : shapely.geometry.Polygon
        The merged outline, m (counter-clockwise shell).
    panel_size : float, default 0.0
        Largest panel length used on this body, m.
    """

    #: Names of the scene obstacles it is made of.
    names: tuple[str, ...]
    material: Material
    #: ``"conductor"`` or ``"dielectric"``.
    kind: str
    #: Contrast κ = γ_body / γ_water (``inf`` for a perfect conductor set by the user).
    contrast: complex
    #: Coefficient λ of the boundary integral equation.
    lam: complex
    #: Whether the body has holes (water inside it).
    enclosure: bool
    #: Panels ``first … last − 1`` belong to this body.
    first: int
    last: int
    geometry: Polygon
    #: Largest panel length used on this body, m.
    panel_size: float = 0.0

    @property
    def label(self) -> str:
        """The names of the obstacles, joined for messages."""
        return " + ".join(repr(n) for n in self.names)


@dataclass(frozen=True)
class Panels:
    """Boundary panels: arrays of shape ``(N, …)``, metres.

    ``start``/``end``/``tangent``/``chord`` describe the straight chord (the panel itself when
    it is straight); ``mid`` and ``normal`` are the collocation point and the unit normal (into
    the water) on the true boundary; ``length`` is the arc length; ``gauss3``/``weight3`` and
    ``gauss8``/``weight8`` are 3- and 8-point Gauss–Legendre points ``(N, g, 2)`` and weights
    ``(N, g)`` on the true boundary; ``self_log[i] = ∫_i ln|mid_i − y| ds``.

    Parameters
    ----------
    start, end : ndarray, shape ``(N, 2)``
        Ends of each panel's chord, m.
    mid : ndarray, shape ``(N, 2)``
        Collocation point on the true boundary, m.
    tangent : ndarray, shape ``(N, 2)``
        Unit vector along the chord, from ``start`` to ``end``.
    normal : ndarray, shape ``(N, 2)``
        Unit normal at ``mid``, into the water.
    length : ndarray, shape ``(N,)``
        Arc length, m.
    chord : ndarray, shape ``(N,)``
        Chord length ``|end − start|``, m.
    curved : ndarray of bool, shape ``(N,)``
        Whether the panel is an arc of a circle or ellipse.
    gauss3, weight3 : ndarray, shapes ``(N, 3, 2)`` and ``(N, 3)``
        3-point Gauss–Legendre points (m) and weights (m, with the arc-length Jacobian).
    gauss8, weight8 : ndarray, shapes ``(N, 8, 2)`` and ``(N, 8)``
        8-point Gauss–Legendre points (m) and weights (m).
    self_log : ndarray, shape ``(N,)``
        ``∫_i ln|mid_i − y| ds`` over the panel itself, m.
    dirichlet : ndarray of bool, shape ``(N,)``
        Whether the panel belongs to a perfect conductor.
    robin : ndarray, shape ``(N,)``
        η (1/m) of the combined condition on conductor panels (2π over the body's
        perimeter), 0 on dielectrics.
    body : ndarray of int, shape ``(N,)``
        Index into ``bodies`` of each panel's body.
    bodies : tuple of Body
        The bodies, in panel order.
    """

    start: np.ndarray
    end: np.ndarray
    mid: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    length: np.ndarray
    chord: np.ndarray
    curved: np.ndarray
    gauss3: np.ndarray
    weight3: np.ndarray
    gauss8: np.ndarray
    weight8: np.ndarray
    self_log: np.ndarray
    #: Whether the panel belongs to a perfect conductor, ``(N,)``.
    dirichlet: np.ndarray
    #: η (1/m) of the combined condition on conductor panels, 0 on dielectrics, ``(N,)``.
    robin: np.ndarray
    #: Body index of each panel, ``(N,)``.
    body: np.ndarray
    bodies: tuple[Body, ...]

    @property
    def count(self) -> int:
        """Number of panels N."""
        return int(self.length.shape[0])

    @property
    def lam(self) -> np.ndarray:
        """λ of each panel's body, ``(N,)`` complex (½ on conductors, unused there)."""
        values = np.array([b.lam for b in self.bodies], dtype=complex)
        return values[self.body] if self.count else np.zeros(0, dtype=complex)

    @property
    def kernel_data(self) -> tuple[np.ndarray, ...]:
        """The arrays the compiled kernels take, in their order."""
        return (self.start, self.tangent, self.length, self.mid, self.curved, self.gauss3,
                self.weight3, self.gauss8, self.weight8, self.self_log)


def _groups(scene: Scene) -> list[tuple[list[int], Polygon]]:
    """Connected components of same-material obstacles: (obstacle indices, merged polygon)."""
    obstacles = scene.obstacles
    parent = list(range(len(obstacles)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    if obstacles:
        geometries = np.array([o.geometry for o in obstacles], dtype=object)
        left, right = shapely.STRtree(geometries).query(geometries, predicate="intersects")
        for i, j in zip(left.tolist(), right.tolist(), strict=True):
            same = (obstacles[i].material == obstacles[j].material
                    and obstacles[i].perfect_conductor == obstacles[j].perfect_conductor)
            if i < j and same:
                parent[find(i)] = find(j)
    members: dict[int, list[int]] = {}
    for i in range(len(obstacles)):
        members.setdefault(find(i), []).append(i)
    groups = []
    for indices in members.values():
        if len(indices) == 1:
            groups.append((indices, obstacles[indices[0]].geometry))
            continue
        union = shapely.union_all([obstacles[i].geometry for i in indices])
        for part in getattr(union, "geoms", [union]):
            inside = [i for i in indices if part.intersects(obstacles[i].geometry)]
            groups.append((inside, orient(part, sign=1.0)))
    return groups


_G3X, _G3W = gauss_rule(3)
_G8X, _G8W = gauss_rule(8)
_G16X, _G16W = gauss_rule(16)


@dataclass(frozen=True)
class _Ring:
    """Panels of one closed ring before concatenation."""

    start: np.ndarray
    end: np.ndarray
    mid: np.ndarray
    normal: np.ndarray
    length: np.ndarray
    curved: bool
    gauss3: np.ndarray
    weight3: np.ndarray
    gauss8: np.ndarray
    weight8: np.ndarray
    self_log: np.ndarray


def _flat_ring(coordinates: np.ndarray, panel_size: float) -> _Ring:
    """Straight panels: every edge of a closed ring cut into equal panels ≤ panel_size."""
    ring = coordinates[:-1] if np.allclose(coordinates[0], coordinates[-1]) else coordinates
    pieces = []
    for a, b in zip(ring, np.roll(ring, -1, axis=0), strict=True):
        count = max(1, int(np.ceil(np.hypot(*(b - a)) / panel_size - 1e-9)))
        pieces.append(a + np.arange(count)[:, None] / count * (b - a))
    start = np.concatenate(pieces)
    end = np.roll(start, -1, axis=0)
    delta = end - start
    length = np.hypot(delta[:, 0], delta[:, 1])
    tangent = delta / length[:, None]

    def along(nodes):
        return start[:, None, :] + nodes[None, :, None] * delta[:, None, :]

    return _Ring(
        start, end, 0.5 * (start + end), np.column_stack([tangent[:, 1], -tangent[:, 0]]),
        length, False, along(_G3X), length[:, None] * _G3W, along(_G8X),
        length[:, None] * _G8W, length * np.log(0.5 * length) - length,
    )


def _curve(outline: Circle | Ellipse, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points y(t) and derivatives y'(t) of an outline, each shape ``t.shape + (2,)``."""
    if isinstance(outline, Circle):
        a = b = outline.radius
        angle = 0.0
    else:
        (a, b), angle = outline.semi_axes, outline.angle
    c, s = np.cos(angle), np.sin(angle)
    px, py = a * np.cos(t), b * np.sin(t)
    dx, dy = -a * np.sin(t), b * np.cos(t)
    points = np.stack([outline.center[0] + c * px - s * py,
                       outline.center[1] + s * px + c * py], axis=-1)
    derivative = np.stack([c * dx - s * dy, s * dx + c * dy], axis=-1)
    return points, derivative


def _curved_ring(outline: Circle | Ellipse, panel_size: float) -> _Ring:
    """Arcs of equal parameter steps, each no longer than panel_size."""
    count = max(8, int(np.ceil(outline.perimeter / panel_size - 1e-9)))
    if isinstance(outline, Ellipse):
        # parametric steps are longest at the ends of the minor axis: a·(2π/count) ≤ size
        count = max(count, int(np.ceil(2 * np.pi * max(outline.semi_axes) / panel_size - 1e-9)))
    step = 2 * np.pi / count
    t0 = step * np.arange(count)
    start, _ = _curve(outline, t0)
    mid, tangent = _curve(outline, t0 + step / 2)
    tangent = tangent / np.hypot(tangent[:, 0], tangent[:, 1])[:, None]

    def rule(nodes, weights):
        points, velocity = _curve(outline, t0[:, None] + step * nodes[None, :])
        return points, step * weights[None, :] * np.hypot(velocity[..., 0], velocity[..., 1])

    g3, w3 = rule(_G3X, _G3W)
    g8, w8 = rule(_G8X, _G8W)
    _, w16 = rule(_G16X, _G16W)
    # ∫ ln|y(t_m) − y(t)| |y'| dt on both halves with t = t_m ± (Δ/2) v⁴, dt = ±2Δ v³ dv
    v = _G16X[None, :]
    self_log = np.zeros(count)
    for sign in (-1.0, 1.0):
        points, velocity = _curve(outline, (t0 + step / 2)[:, None] + sign * 0.5 * step * v**4)
        distance = np.hypot(*(points - mid[:, None, :]).transpose(2, 0, 1))
        speed = np.hypot(velocity[..., 0], velocity[..., 1])
        self_log += np.sum(_G16W * np.log(distance) * speed * 2 * step * v**3, axis=1)
    return _Ring(
        start, np.roll(start, -1, axis=0), mid, np.column_stack([tangent[:, 1], -tangent[:, 0]]),
        w16.sum(axis=1), True, g3, w3, g8, w8, self_log,
    )


def _classify(obstacle: Obstacle, scene: Scene, threshold: float) -> tuple[str, complex, complex]:
    kappa = scene.contrast(obstacle)
    forced = obstacle.perfect_conductor
    if forced or (forced is None and abs(kappa) >= threshold):
        return "conductor", kappa, 0.5
    if abs(kappa - 1.0) <= 1e-12:
        return "dielectric", kappa, complex("inf")  # invisible: dropped by the caller
    return "dielectric", kappa, (kappa + 1.0) / (2.0 * (kappa - 1.0))


def discretise(scene: Scene, panel_size: float,
               perfect_conductor_contrast: float = PERFECT_CONDUCTOR_CONTRAST) -> Panels:
    """Cut the scene's boundaries into panels.

    Parameters
    ----------
    scene : Scene
        Obstacles, water and frequency.
    panel_size : float
        Largest panel length in metres (an obstacle's own ``panel_size`` overrides it).
    perfect_conductor_contrast : float, default 10⁶
        ``|κ|`` from which an obstacle counts as a perfect conductor (unless it says otherwise).

    Returns
    -------
    Panels
    """
    panel_size = check_positive("panel_size", panel_size)
    threshold = check_positive("perfect_conductor_contrast", perfect_conductor_contrast)
    rings: list[_Ring] = []
    owner, bodies = [], []
    first = 0
    for indices, geometry in _groups(scene):
        obstacle = scene.obstacles[indices[0]]
        kind, kappa, lam = _classify(obstacle, scene, threshold)
        if kind == "dielectric" and abs(kappa - 1.0) <= 1e-12:
            continue
        size = min(panel_size if scene.obstacles[i].panel_size is None
                   else scene.obstacles[i].panel_size for i in indices)
        if len(indices) == 1 and obstacle.outline is not None:
            parts = [_curved_ring(obstacle.outline, size)]
        else:
            parts = [_flat_ring(np.asarray(geometry.exterior.coords), size)]
            parts += [_flat_ring(np.asarray(h.coords), size) for h in geometry.interiors]
        rings.extend(parts)
        last = first + sum(len(r.length) for r in parts)
        owner.append(np.full(last - first, len(bodies)))
        bodies.append(Body(
            names=tuple(scene.obstacles[i].name or f"obstacle {i}" for i in indices),
            material=obstacle.material, kind=kind, contrast=complex(kappa), lam=complex(lam),
            enclosure=len(geometry.interiors) > 0, first=first, last=last, geometry=geometry,
            panel_size=size,
        ))
        first = last
    if not rings:
        e2, e1 = np.zeros((0, 2)), np.zeros(0)
        return Panels(e2, e2, e2, e2, e2, e1, e1, np.zeros(0, dtype=bool), np.zeros((0, 3, 2)),
                      np.zeros((0, 3)), np.zeros((0, 8, 2)), np.zeros((0, 8)), e1,
                      np.zeros(0, dtype=bool), e1, np.zeros(0, dtype=np.int64), ())

    def cat(name):
        return np.ascontiguousarray(np.concatenate([getattr(r, name) for r in rings]))

    start, end = cat("start"), cat("end")
    delta = end - start
    chord = np.hypot(delta[:, 0], delta[:, 1])
    body = np.concatenate(owner).astype(np.int64)
    conductor = np.array([b.kind == "conductor" for b in bodies])
    length = cat("length")
    perimeter = np.bincount(body, weights=length, minlength=len(bodies))
    eta = np.where(conductor, 2 * np.pi / perimeter, 0.0)
    return Panels(
        start=start, end=end, mid=cat("mid"), tangent=np.ascontiguousarray(delta / chord[:, None]),
        normal=cat("normal"), length=length, chord=chord,
        curved=np.concatenate([np.full(len(r.length), r.curved) for r in rings]),
        gauss3=cat("gauss3"), weight3=cat("weight3"), gauss8=cat("gauss8"),
        weight8=cat("weight8"), self_log=cat("self_log"),
        dirichlet=np.ascontiguousarray(conductor[body]), robin=np.ascontiguousarray(eta[body]),
        body=body, bodies=tuple(bodies),
    )
