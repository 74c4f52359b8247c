"""Many superposed scenes at once: one pose in each, one batched call.

Why
---
A vector environment (:mod:`electrolocation.envs`) steps 64 vehicles, each in a random field
of its own. :meth:`SuperposedSceneModel.image <.superposed.SuperposedSceneModel.image>` costs
tens of microseconds of per-call overhead (argument checks, the numba dispatch, the near-cylinder
test) whatever the batch, so 64 calls a step cost more than the images themselves.
:class:`SceneBatch` holds the scenes' models side by side and computes the image (and the
clearance) of pose ``k`` in scene ``scenes[k]`` for all ``k`` in one pass:

* the frame: the strip table's interpolation (:class:`~.superposed.StripTable`) for all poses
  of a strip at once (scenes of one material case share the library's strip), its synthesis in
  the heading written as two small matrix products instead of a cosine per receptor and
  harmonic;
* the cylinders: one numba loop over the poses that sums, for each pose, the tabulated images of
  its own scene's cylinders only — the scenes' cylinder kinds are the library's shared
  :class:`~.discs.DiscKind` tables, gathered once into one table
  (:func:`~.discs.assemble_discs`), and each pose's sum is the very loop of
  :meth:`DiscTable.image <.discs.DiscTable.image>`, in the same order;
* poses the tables do not resolve are solved as the model solves them: off the strip next to a
  barricade, by the frame's direct model; within a table's inner radius of a cylinder, by that
  cylinder's own direct model (the others from their tables).

So every row equals its model's own ``image`` to rounding (the cylinders' sums are the same
arithmetic in the same order, the strip's the same sum regrouped; ``tests/envs`` checks
10⁻¹² of the image's size). A scene enters as its :class:`SceneParts`: read from a model
(never changed: its ``_strip``, ``_frame_model``, ``_discs``, ``_kinds``), or looked up in the
library from the scene directly — a new random field then costs a few lookups, not the copy of
every kind's table into a model of its own.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
import shapely

from ..._validation import as_finite_array, check_int_at_least, check_nonnegative
from ...errors import AccuracyWarning, ParameterError
from ...scene.obstacle import Circle
from ...scene.scene import Scene
from ...sensor import RingSensor
from .chebyshev import barycentric_weights, chebyshev_points, lagrange_basis
from .discs import DiscKind, _disc_images, assemble_discs
from .superposed import (
    SceneLibrary,
    StripTable,
    SuperposedSceneModel,
    check_reach,
    split_frame,
)

__all__ = ["SceneBatch", "SceneParts"]

_FAR = 1e9  # m: where padding circles and segments sit (never the nearest, never inside)


@dataclass(frozen=True)
class SceneParts:
    """What a superposed scene is made of: its frame's tables and its cylinders' kinds.

    The parts of a :class:`~.superposed.SuperposedSceneModel` (:meth:`of_model`), or drawn
    straight from a scene and a library (:meth:`of_scene`: the same lookups as
    :meth:`SuperposedSceneModel.from_scene <.superposed.SuperposedSceneModel.from_scene>`,
    without gathering the kinds' tables into one per scene).

    Parameters
    ----------
    scene : Scene
        The whole scene (for the clearance).
    sensor : RingSensor
        The ring of the tables (current 1 A).
    strip : StripTable
        The frame's table.
    frame_model : BemModel
        The frame's direct model.
    centre : numpy.ndarray, shape ``(D, 2)``
        The separate cylinders' axes, m.
    kinds : tuple of DiscKind
        Each cylinder's kind (the library's shared tables).
    """

    scene: Scene
    sensor: RingSensor
    strip: StripTable
    frame_model: object
    centre: np.ndarray
    kinds: tuple

    @classmethod
    def of_model(cls, model: SuperposedSceneModel) -> SceneParts:
        """The parts of a superposed model.

        Parameters
        ----------
        model : SuperposedSceneModel
            The model (read, not changed).

        Returns
        -------
        SceneParts
        """
        if not isinstance(model, SuperposedSceneModel):
            raise ParameterError("model", type(model).__name__, "must be a SuperposedSceneModel")
        if not isinstance(model._strip, StripTable):
            raise ParameterError("model", model.scene.name,
                                 "must have a straight frame (a strip table): the batch does "
                                 "not interpolate a frame tabulated in x and y (tank scale)")
        discs = model._discs
        return cls(scene=model.scene, sensor=model._sensor, strip=model._strip,
                   frame_model=model._frame_model, centre=discs.centre.reshape(-1, 2),
                   kinds=tuple(model._kinds[k] for k in discs.kind))

    @classmethod
    def of_scene(cls, scene: Scene, library: SceneLibrary) -> SceneParts:
        """The parts of a field from a library (building the tables it lacks).

        Parameters
        ----------
        scene : Scene
            A field: separate circles between straight barricades.
        library : SceneLibrary
            Shared tables.

        Returns
        -------
        SceneParts

        Raises
        ------
        ParameterError
            If the scene is not of that form, or larger than the library's ``reach`` allows.
        """
        indices, frame = split_frame(scene)
        strip, frame_model = library.frame(frame)
        if not isinstance(strip, StripTable):
            raise ParameterError("scene", scene.name,
                                 "must have a straight frame (a strip table): the batch does "
                                 "not interpolate a frame tabulated in x and y (tank scale)")
        kinds = tuple(library.kind(scene.obstacles[i], scene.water, scene.frequency)
                      for i in indices)
        centre = np.array([scene.obstacles[i].outline.center for i in indices]).reshape(-1, 2)
        check_reach(library, scene, frame, strip, centre)
        return cls(scene=scene, sensor=library.sensor, strip=strip, frame_model=frame_model,
                   centre=centre, kinds=kinds)


class _Kinds:
    """The cylinder kinds seen so far and their tables gathered into one (shareable)."""

    def __init__(self) -> None:
        self.kinds: list[DiscKind] = []
        self.table = None

    def add(self, parts: SceneParts) -> bool:
        """Add the parts' new kinds; whether there were any."""
        new = []
        for kind in parts.kinds:
            if not any(kind is known for known in (*self.kinds, *new)):
                new.append(kind)
        if new or self.table is None:
            self.kinds.extend(new)
            shape = (self.kinds[0].values.shape[1:] if self.kinds else (1, 1, 1))
            self.table = assemble_discs(np.zeros((0, 2)), np.zeros(0, dtype=np.int64),
                                        self.kinds, nodes=shape[0], ripple=shape[1],
                                        samples=shape[2])
        return bool(new)

    def index(self, kind: DiscKind) -> int:
        return next(i for i, k in enumerate(self.kinds) if k is kind)


class SceneBatch:
    """Images and clearances of poses in several superposed scenes, batched.

    Parameters
    ----------
    models : sequence of SuperposedSceneModel or SceneParts
        One per scene (``S`` of them), all for the same ring (receptor count and radius),
        typically from one :class:`~.superposed.SceneLibrary`.
    like : SceneBatch, optional
        Share its gathered table of cylinder kinds (batches of one library need one).

    Examples
    --------
    >>> batch = SceneBatch([model_a, model_b])                       # doctest: +SKIP
    >>> batch.image(sensor, poses, scenes=np.array([0, 1, 1]))       # doctest: +SKIP
    """

    def __init__(self, models: Sequence[SuperposedSceneModel | SceneParts], *,
                 like: SceneBatch | None = None) -> None:
        models = [self._parts(f"models[{i}]", m) for i, m in enumerate(models)]
        if not models:
            raise ParameterError("models", models, "must hold at least one model")
        for index, parts in enumerate(models):
            self._check_ring(f"models[{index}]", parts, models[0].sensor)
        if like is not None and not isinstance(like, SceneBatch):
            raise ParameterError("like", type(like).__name__, "must be a SceneBatch")
        self._unit: RingSensor = models[0].sensor
        self._models = models
        self._registry = _Kinds() if like is None else like._registry
        self._harmonics: dict[tuple, tuple] = {}
        for parts in models:
            self._registry.add(parts)
        self._rebuild()

    # -- the batch ---------------------------------------------------------------------------

    @property
    def parts(self) -> tuple[SceneParts, ...]:
        """The scenes, in order."""
        return tuple(self._models)

    def __len__(self) -> int:
        return len(self._models)

    def replace(self, index: int, model: SuperposedSceneModel | SceneParts) -> None:
        """Put ``model`` in place of scene ``index`` (a new field for one copy).

        Parameters
        ----------
        index : int
            Which scene, ``0 … S − 1``.
        model : SuperposedSceneModel or SceneParts
            For the same ring as the others.
        """
        index = check_int_at_least("index", index, 0)
        if index >= len(self._models):
            raise ParameterError("index", index, f"must lie in 0 … {len(self._models) - 1}")
        parts = self._parts("model", model)
        self._check_ring("model", parts, self._unit)
        self._models[index] = parts
        self._registry.add(parts)
        self._rebuild(only=index)

    # -- images and clearances ---------------------------------------------------------------

    def image(self, sensor: RingSensor, poses: np.ndarray,
              scenes: np.ndarray | None = None) -> np.ndarray:
        """Electric images, V: pose ``k`` in scene ``scenes[k]``, shape ``(K, m)``.

        Parameters
        ----------
        sensor : RingSensor
            Receptor count and ring radius of the models (any current).
        poses : numpy.ndarray, shape ``(K, 3)``
            Poses ``(x, y, θ)`` in m, m, rad.
        scenes : numpy.ndarray of int, shape ``(K,)``, optional
            The scene of each pose (default: pose ``k`` in scene ``k``, ``K = S``).

        Returns
        -------
        numpy.ndarray, shape ``(K, m)``
            Equal, row by row, to the image of pose ``k`` by scene ``scenes[k]``'s
            :class:`~.superposed.SuperposedSceneModel`.
        """
        unit = self._unit
        if not isinstance(sensor, RingSensor) or sensor.receptors != unit.receptors \
                or not np.isclose(sensor.radius, unit.radius, rtol=1e-12, atol=0.0):
            raise ParameterError("sensor", sensor,
                                 f"the scenes' models were built for {unit.receptors} receptors "
                                 f"on a ring of radius {unit.radius:g} m")
        poses, scenes = self._arguments(poses, scenes)
        m = unit.receptors
        out = np.zeros((len(poses), m))
        if not len(poses):
            return out
        x, y, theta = poses[:, 0], poses[:, 1], poses[:, 2]
        covered = (y >= self._strip_lo[scenes]) & (y <= self._strip_hi[scenes])
        strips = self._strip_of[scenes]
        for group in np.unique(strips[covered]):
            rows = np.flatnonzero(covered & (strips == group))
            out[rows] = self._strip_image(self._strips[group], y[rows], theta[rows])
        for row in np.flatnonzero(~covered):  # next to a barricade: the frame's direct model
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", AccuracyWarning)
                frame = self._models[scenes[row]].frame_model
                out[row] = frame.image(unit, poses[row:row + 1])[0]
        centre = self._centre[scenes]                                       # (K, Dmax, 2)
        near = np.any(np.hypot(x[:, None] - centre[..., 0], y[:, None] - centre[..., 1])
                      < self._inner[scenes], axis=1)
        rows = np.flatnonzero(~near)
        if len(rows):
            discs = np.zeros((len(rows), m))
            self._discs(poses[rows], scenes[rows], self._count, discs)
            out[rows] += discs
        for row in np.flatnonzero(near):
            out[row] += self._near(poses[row], scenes[row])
        return out * sensor.current

    def clearance(self, poses: np.ndarray, radius: float,
                  scenes: np.ndarray | None = None) -> np.ndarray:
        """Gap in metres between a disc of ``radius`` and its scene's nearest obstacle.

        Parameters
        ----------
        poses : numpy.ndarray, shape ``(K, 3)``
            Poses in m, m, rad.
        radius : float
            Disc radius, m.
        scenes : numpy.ndarray of int, shape ``(K,)``, optional
            The scene of each pose (default: pose ``k`` in scene ``k``).

        Returns
        -------
        numpy.ndarray, shape ``(K,)``
            Equal to the model's ``clearance(poses[k], radius)`` (circles exact, every
            other obstacle by its polygon's segments); negative where the disc overlaps.
        """
        radius = check_nonnegative("radius", radius)
        poses, scenes = self._arguments(poses, scenes)
        if not len(poses):
            return np.zeros(0)
        px, py = poses[:, 0], poses[:, 1]
        circles = self._circles[scenes]                                     # (K, C, 3)
        gap = np.hypot(px[:, None] - circles[..., 0], py[:, None] - circles[..., 1]) \
            - circles[..., 2]
        boundary = np.abs(gap).min(axis=1)
        inside = np.any(gap < 0.0, axis=1)
        segments = self._segments[scenes]                                   # (K, G, 4)
        start, end = segments[..., :2], segments[..., 2:]
        delta = end - start
        length2 = np.maximum(np.sum(delta * delta, axis=-1), 1e-300)
        rel = poses[:, None, :2] - start
        t = np.clip(np.sum(rel * delta, axis=-1) / length2, 0.0, 1.0)
        offset = rel - t[..., None] * delta
        boundary = np.minimum(boundary, np.sqrt(np.min(np.sum(offset * offset, axis=-1),
                                                       axis=1)))
        counts = self._polygon_count[scenes]
        if counts.sum():
            rows = np.repeat(np.arange(len(poses)), counts)
            polygons = np.concatenate([self._polygons[s] for s in scenes])
            hits = shapely.contains_xy(polygons, px[rows], py[rows])
            inside |= np.bincount(rows[hits], minlength=len(poses)) > 0
        return np.where(inside, -boundary, boundary) - radius

    # -- internals ---------------------------------------------------------------------------

    def _discs(self, poses: np.ndarray, scenes: np.ndarray, count: np.ndarray,
               out: np.ndarray, first: int = 0) -> None:
        """Tabulated cylinder images into ``out``: scene ``s``'s ``count[s]`` from ``first``."""
        table = self._registry.table
        p = table.values.shape[1]
        _scene_disc_images(np.ascontiguousarray(poses), scenes, count, self._centre[:, first:],
                           self._kind[:, first:], table.offset, table.first, table.period,
                           table.lo, table.hi, table.values, table.harmonics, table.rippled,
                           chebyshev_points(p), barycentric_weights(p), self._unit.receptors,
                           out)

    def _near(self, pose: np.ndarray, s: int) -> np.ndarray:
        """Scene ``s``'s cylinders one by one at a pose within some table's inner radius.

        Tabulated where the pose is outside that cylinder's inner radius, else its own direct
        model (as :class:`~.superposed.SuperposedSceneModel` does).
        """
        total = np.zeros(self._unit.receptors)
        one = np.ones(len(self._models), dtype=np.int64)
        for d in range(self._count[s]):
            rel = pose - np.array([*self._centre[s, d], 0.0])
            kind = self._registry.kinds[self._kind[s, d]]
            if np.hypot(rel[0], rel[1]) >= kind.inner:
                single = np.zeros((1, self._unit.receptors))
                self._discs(pose[None], np.array([s]), one, single, first=d)
                total += single[0]
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", AccuracyWarning)
                    total += kind.model.image(self._unit, rel[None])[0]
        return total

    def _strip_image(self, strip, y: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """:meth:`StripTable.image`, with the synthesis in the heading as two matrix products.

        Receptor ``j`` at heading ``θ`` reads ``Σ_n a_n cos n(θ + γ_j) + b_n sin n(θ + γ_j)``
        (``γ_j = 2πj/m``) ``= (a cos nθ + b sin nθ)·cos nγ_j + (b cos nθ − a sin nθ)·sin nγ_j``:
        ``P · M/2`` cosines instead of ``P · m · M/2`` (the same sum to rounding).
        """
        p, count = strip.values.shape[1], strip.values.shape[2]
        half = count // 2
        q = np.clip(np.searchsorted(strip.lo, y, side="right") - 1, 0, len(strip.lo) - 1)
        u = np.clip(2.0 * (y - strip.lo[q]) / (strip.hi[q] - strip.lo[q]) - 1.0, -1.0, 1.0)
        basis = lagrange_basis(u, chebyshev_points(p), barycentric_weights(p))   # (P, p)
        coefficients = np.einsum("pc,pch->ph", basis, strip.values[q])
        a = coefficients[:, :half + 1]
        b = np.zeros_like(a)
        b[:, 1:half] = coefficients[:, half + 1:]
        key = (self._unit.receptors, half)
        if self._harmonics.get(key) is None:
            orders = np.arange(half + 1)[:, None]
            gamma = 2.0 * np.pi * np.arange(self._unit.receptors)[None, :] / self._unit.receptors
            self._harmonics[key] = (np.cos(orders * gamma), np.sin(orders * gamma))
        cos_gamma, sin_gamma = self._harmonics[key]
        phase = np.arange(half + 1)[None, :] * theta[:, None]
        c, s = np.cos(phase), np.sin(phase)
        return (a * c + b * s) @ cos_gamma + (b * c - a * s) @ sin_gamma

    @staticmethod
    def _parts(name: str, model: object) -> SceneParts:
        if isinstance(model, SceneParts):
            return model
        if not isinstance(model, SuperposedSceneModel):
            raise ParameterError(name, type(model).__name__,
                                 "must be a SuperposedSceneModel or SceneParts")
        return SceneParts.of_model(model)

    @staticmethod
    def _check_ring(name: str, parts: SceneParts, ring: RingSensor) -> None:
        own = parts.sensor
        if own.receptors != ring.receptors or not np.isclose(own.radius, ring.radius,
                                                             rtol=1e-12, atol=0.0):
            raise ParameterError(name, parts.scene.name,
                                 "must be built for the same ring as the first scene")

    def _arguments(self, poses: object, scenes: object) -> tuple[np.ndarray, np.ndarray]:
        poses = as_finite_array("poses", poses, last_dim=3).reshape(-1, 3)
        if scenes is None:
            if len(poses) != len(self._models):
                raise ParameterError("poses", f"array of shape {poses.shape}",
                                     f"must hold one pose per scene ({len(self._models)}) "
                                     "when scenes is not given")
            return poses, np.arange(len(poses))
        scenes = np.asarray(scenes)
        if scenes.shape != (len(poses),) or (scenes.size and scenes.dtype.kind not in "iu"):
            raise ParameterError("scenes", f"array of shape {scenes.shape}",
                                 f"must be {len(poses)} integer scene numbers, one per pose")
        if scenes.size and (scenes.min() < 0 or scenes.max() >= len(self._models)):
            raise ParameterError("scenes", scenes.tolist(),
                                 f"must lie in 0 … {len(self._models) - 1}")
        return poses, scenes.astype(np.int64)

    def _rebuild(self, only: int | None = None) -> None:
        """Gather the scenes' cylinders, strips and clearance geometry into padded arrays.

        With ``only``, scene ``only`` alone changed: its rows are rewritten in place when they
        fit the arrays' padding (a reset of one copy), else everything is gathered again.
        """
        models = self._models
        if only is not None:
            piece = self._piece(models[only])
            if all(len(piece[i]) <= self._capacity[i] for i in range(3)):
                self._store(only, piece)
                self._strip_row(only)
                return
        pieces = [self._piece(model) for model in models]
        self._capacity = [max(1, max(len(p[i]) for p in pieces)) for i in range(3)]
        count = len(models)
        discs, circles, segments = self._capacity
        self._centre = np.full((count, discs, 2), _FAR)
        self._kind = np.zeros((count, discs), dtype=np.int64)
        self._inner = np.full((count, discs), -np.inf)
        self._count = np.zeros(count, dtype=np.int64)
        self._circles = np.empty((count, circles, 3))
        self._segments = np.empty((count, segments, 4))
        self._polygons: list[np.ndarray] = [np.zeros(0, dtype=object)] * count
        self._polygon_count = np.zeros(count, dtype=np.int64)
        self._strips: list = []
        self._strip_of = np.zeros(count, dtype=np.int64)
        self._strip_lo = np.zeros(count)
        self._strip_hi = np.zeros(count)
        for s, piece in enumerate(pieces):
            self._store(s, piece)
            self._strip_row(s)

    def _piece(self, parts: SceneParts) -> tuple:
        """One scene's cylinder centres, circles, segments, (kinds, inner radii), polygons."""
        kinds = np.array([self._registry.index(k) for k in parts.kinds], dtype=np.int64)
        inner = np.array([k.inner for k in parts.kinds])
        circles, segments, polygons = [], [], []
        for obstacle in parts.scene.obstacles:
            if isinstance(obstacle.outline, Circle):
                circles.append([*obstacle.outline.center, obstacle.outline.radius])
                continue
            geometry = obstacle.geometry
            polygons.append(geometry)
            for ring in [geometry.exterior, *geometry.interiors]:
                xy = np.asarray(ring.coords)
                segments.append(np.concatenate([xy[:-1], xy[1:]], axis=1))
        return (parts.centre, np.array(circles).reshape(-1, 3),
                np.concatenate(segments) if segments else np.zeros((0, 4)),
                (kinds, inner), np.array(polygons, dtype=object))

    def _store(self, s: int, piece: tuple) -> None:
        centre, circles, segments, (kind, inner), polygons = piece
        d = len(centre)
        self._centre[s] = _FAR
        self._centre[s, :d] = centre
        self._kind[s] = 0
        self._kind[s, :d] = kind
        self._inner[s] = -np.inf
        self._inner[s, :d] = inner
        self._count[s] = d
        self._circles[s] = [_FAR, _FAR, 0.0]
        self._circles[s, :len(circles)] = circles
        self._segments[s] = _FAR
        self._segments[s, :len(segments)] = segments
        self._polygons[s] = polygons
        self._polygon_count[s] = len(polygons)

    def _strip_row(self, s: int) -> None:
        strip = self._models[s].strip
        found = next((i for i, t in enumerate(self._strips) if t is strip), None)
        if found is None:
            self._strips.append(strip)
            found = len(self._strips) - 1
        self._strip_of[s] = found
        self._strip_lo[s] = strip.lo[0]
        self._strip_hi[s] = strip.hi[-1]


@numba.njit(cache=True)
def _scene_disc_images(poses, scenes, count, centre, kind, offset, first, period, lo, hi,
                       values, harmonics, rippled, points, weights, m, out):
    """Row ``i``: scene ``scenes[i]``'s cylinders alone, by the loop of DiscTable.image."""
    for i in range(poses.shape[0]):
        s = scenes[i]
        d = count[s]
        if d > 0:
            _disc_images(poses[i:i + 1], centre[s, :d], kind[s, :d], offset, first, period,
                         lo, hi, values, harmonics, rippled, points, weights, m,
                         out[i:i + 1])
