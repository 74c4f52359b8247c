"""The fast scene model: tabulated images of one scene for one ring sensor (user API).

:class:`FastSceneModel` has the interface of the other field models
(:class:`~electrolocation.field.base.FieldModel`). Its images are those of the direct
boundary-element model (:class:`~electrolocation.field.bem.BemModel`) it was built from,
interpolated from the table of :mod:`.build`: per pose, a point location in the cell tree, a
tensor Chebyshev interpolation of ``M`` Fourier coefficients and their rotation to the ``m``
receptor angles — microseconds instead of the direct solve's tens of milliseconds.

Poses the table does not cover (outside the tabulated region, or closer to an obstacle than the
table resolves) go to the direct model, which is built on first need (``fallback="direct"``), or
raise :class:`~electrolocation.errors.GeometryError` (``fallback="raise"``): an image is never
extrapolated.
"""

from __future__ import annotations

import numpy as np

from ..._validation import check_choice, check_nonnegative
from ...errors import ParameterError
from ...geometry import Pose, as_pose
from ...scene.scene import Scene
from ...sensor import RingSensor
from .build import Table
from .chebyshev import barycentric_weights, chebyshev_points, lagrange_basis

__all__ = ["FALLBACKS", "FastSceneModel"]

#: Valid ``fallback`` values.
FALLBACKS = ("direct", "raise")


class FastSceneModel:
    """Electric images of a fixed scene from a table built with the direct BEM.

    Usually obtained from :func:`electrolocation.field.fast.scene_model` (which builds the table
    or loads it from the cache).

    Parameters
    ----------
    scene : Scene
        The scene the table was built for.
    sensor : RingSensor
        The sensor it was built for; images of another sensor current are scaled (images are
        linear in the current), other receptor counts or radii are refused.
    table : Table
        The tabulation (:func:`~electrolocation.field.fast.build.build_table`).
    bem_settings : dict
        Keyword arguments of :class:`~electrolocation.field.bem.BemModel` that reproduce the
        direct model (used for the fallback).
    fallback : {"direct", "raise"}, default "direct"
        What to do with poses outside the resolved region.
    direct : BemModel, optional
        An already built direct model (else built on the first pose that needs it).
    key : str, default ""
        The cache key (a hash of everything the table depends on), for the record.
    build_seconds : float, default nan
        Wall time the table took to build, s.
    max_leaf_error : float, optional
        Leaves whose stored error estimate exceeds this (relative to the peak-to-peak image)
        are not used (their poses fall back); default: all leaves are used.
    """

    def __init__(self, scene: Scene, sensor: RingSensor, table: Table, bem_settings: dict, *,
                 fallback: str = "direct", direct: object | None = None, key: str = "",
                 build_seconds: float = float("nan"),
                 max_leaf_error: float | None = None) -> None:
        if not isinstance(scene, Scene):
            raise ParameterError("scene", scene, "must be a Scene")
        if not isinstance(sensor, RingSensor):
            raise ParameterError("sensor", sensor, "must be a RingSensor")
        if not isinstance(table, Table):
            raise ParameterError("table", table, "must be a Table")
        self._scene = scene
        self._sensor = sensor
        self._table = table
        self._bem_settings = dict(bem_settings)
        self._fallback = check_choice("fallback", fallback, FALLBACKS)
        self._direct = direct
        self._key = str(key)
        self._build_seconds = float(build_seconds)
        self._usable = (np.ones(len(table.leaf_error), dtype=bool) if max_leaf_error is None
                        else table.leaf_error <= max_leaf_error)
        self._distance = _SignedDistance(scene)
        p = table.leaf_nodes.shape[1] if table.leaf_nodes.ndim == 3 else 2
        self._points = chebyshev_points(max(p, 2))
        self._weights = barycentric_weights(max(p, 2))
        count = table.harmonics
        half = count // 2
        orders = np.arange(half + 1)
        angles = orders[:, None] * sensor.gamma[None, :]
        self._orders = orders
        self._cos = np.cos(angles)  # (M/2 + 1, m)
        self._sin = np.sin(angles)
        self._half = half

    # -- properties -----------------------------------------------------------------------

    @property
    def scene(self) -> Scene:
        """The scene."""
        return self._scene

    @property
    def sensor(self) -> RingSensor:
        """The sensor the table was built for."""
        return self._sensor

    @property
    def table(self) -> Table:
        """The tabulation."""
        return self._table

    @property
    def bem_settings(self) -> dict:
        """Keyword arguments of the direct model (a copy)."""
        return dict(self._bem_settings)

    @property
    def key(self) -> str:
        """Cache key of the table (hex digest)."""
        return self._key

    @property
    def build_seconds(self) -> float:
        """Wall time spent building the table, s (nan if it was loaded)."""
        return self._build_seconds

    @property
    def nbytes(self) -> int:
        """Memory held by the table, bytes."""
        return self._table.nbytes

    @property
    def water_admittivity(self) -> complex:
        """γ of the water at the scene's frequency, S/m."""
        return self._scene.water_admittivity

    @property
    def direct_built(self) -> bool:
        """Whether the direct model is in memory (built with the table, or for a fallback)."""
        return self._direct is not None

    @property
    def direct(self):
        """The direct :class:`~electrolocation.field.bem.BemModel` (built on first access).

        Built here it keeps its inverses in single precision (``precision="single"``): the
        fallback serves the few poses next to obstacles, each a pass over every inverse, so
        half the bytes are half the time (``electrolocation run field-conductive``: 221 such
        poses), while the images move by about 10⁻⁷ of their size. A direct model handed to
        the constructor (the one the table was built with) is used as it is.
        """
        if self._direct is None:
            from ..bem import BemModel

            self._direct = BemModel(self._scene, **{"precision": "single", **self._bem_settings})
        return self._direct

    # -- images ---------------------------------------------------------------------------

    def resolved(self, poses: Pose | object) -> np.ndarray:
        """Whether the table covers each pose (else the fallback applies).

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Poses ``(x, y, θ)`` in m, m, rad.

        Returns
        -------
        numpy.ndarray of bool, shape ``(...)``
        """
        pose = as_pose(poses)
        flat = pose.reshape(-1)
        return (self._locate(np.column_stack([flat.x, flat.y]))[0] >= 0).reshape(pose.shape)

    def image(self, sensor: RingSensor, poses: Pose | object) -> np.ndarray:
        """Amplitude (in-phase) electric image in volts, shape ``(..., m)``.

        Parameters
        ----------
        sensor : RingSensor
            Must have the receptor count and ring radius of the table (any current).
        poses : Pose or array_like, shape ``(..., 3)``
            Poses ``(x, y, θ)`` in m, m, rad.

        Returns
        -------
        numpy.ndarray, shape ``(..., m)``
            Volts; equal to the direct model's :meth:`~electrolocation.field.bem.BemModel.image`
            within the accuracy stated in ``docs/solver.md``.

        Raises
        ------
        ParameterError
            For a sensor other than the one the table was built for.
        GeometryError
            For a pose outside the resolved region with ``fallback="raise"``, and (from the
            direct model) for a sensor disc that overlaps an obstacle.
        """
        self._check_sensor(sensor)
        pose = as_pose(poses)
        flat = pose.reshape(-1)
        xy = np.column_stack([flat.x, flat.y])
        leaf, uv = self._locate(xy)
        out = np.empty((len(xy), sensor.receptors))
        inside = leaf >= 0
        if np.any(inside):
            out[inside] = self._interpolate(uv[inside], flat.theta[inside], leaf[inside])
            discs = self._table.discs
            if discs is not None and discs.count:
                out[inside] += discs.image(self._sensor, np.column_stack(
                    [xy[inside], flat.theta[inside]]))
            out[inside] *= sensor.current
        if not np.all(inside):
            outside = np.flatnonzero(~inside)
            if self._fallback == "raise":
                from ...errors import GeometryError

                first = int(outside[0])
                raise GeometryError(
                    "poses", [float(xy[first, 0]), float(xy[first, 1]), float(flat.theta[first])],
                    f"pose {first} lies outside the region the fast model of "
                    f"{self._scene.name!r} resolves (tabulated region "
                    f"{np.round(self._table.tree.bounds, 4).tolist()} m, clearance from the "
                    "obstacles too small); use fallback='direct' or scene_model='direct'",
                )
            out[outside] = self.direct.image(sensor, flat[outside])
        return out.reshape(*pose.shape, sensor.receptors)

    def clearance(self, poses: Pose | object, radius: float) -> np.ndarray:
        """Gap in metres between a disc of ``radius`` and the nearest obstacle, shape ``(...)``.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Poses in m, m, rad.
        radius : float
            Disc radius, m.

        Returns
        -------
        numpy.ndarray, shape ``(...)``
            Negative where the disc overlaps an obstacle. Equal to the scene's
            :meth:`~electrolocation.scene.Scene.clearance` except that circles are exact
            (the scene measures their 256-gon, within 10⁻⁴ of the radius), and computed with
            numpy instead of shapely distances (the cost of a closed-loop step).
        """
        radius = check_nonnegative("radius", radius)
        pose = as_pose(poses)
        centres = np.stack([pose.x, pose.y], axis=-1).reshape(-1, 2)
        return (self._distance(centres) - radius).reshape(pose.shape)

    # -- internals ------------------------------------------------------------------------

    def _check_sensor(self, sensor: object) -> None:
        if not isinstance(sensor, RingSensor):
            raise ParameterError("sensor", sensor, "must be a RingSensor")
        own = self._sensor
        if sensor.receptors != own.receptors or not np.isclose(
                sensor.radius, own.radius, rtol=1e-12, atol=0.0):
            raise ParameterError(
                "sensor", sensor,
                f"the fast model of {self._scene.name!r} was built for {own.receptors} receptors "
                f"on a ring of radius {own.radius:g} m; build one for this sensor "
                "(electrolocation.field.fast.scene_model) or use the direct BemModel",
            )

    def _locate(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Leaf of each point (−1: unresolved) and its coordinates in the leaf's chart.

        ``(α, r)`` in a collar around a cylinder, else ``(x, y)``.
        """
        table = self._table
        leaf = np.full(len(xy), -1, dtype=np.int64)
        uv = np.array(xy, dtype=float, copy=True)
        if table.collars:
            rel = xy[:, None, :] - table.collar_centre[None, :, :]
            r = np.hypot(rel[..., 0], rel[..., 1])
            inside = (r >= table.collar_inner[None, :]) & (r < table.collar_outer[None, :])
            for c in np.flatnonzero(np.any(inside, axis=0)):
                chosen = np.flatnonzero(inside[:, c] & (leaf < 0))
                if not chosen.size:
                    continue
                angle = np.minimum(np.arctan2(rel[chosen, c, 1], rel[chosen, c, 0]),
                                   np.pi * (1.0 - 1e-15))
                coords = np.column_stack([angle, r[chosen, c]])
                found = table.collars[c].locate(coords)
                hit = found >= 0
                leaf[chosen[hit]] = found[hit]
                uv[chosen[hit]] = coords[hit]
        rest = np.flatnonzero(leaf < 0)
        if rest.size:
            leaf[rest] = table.tree.locate(xy[rest])
        found = leaf >= 0
        leaf[found] = np.where(self._usable[leaf[found]], leaf[found], -1)
        return leaf, uv

    def _interpolate(self, uv: np.ndarray, theta: np.ndarray, leaf: np.ndarray) -> np.ndarray:
        """Tabulated images per ampere of poses inside leaves, shape ``(P, m)``.

        The rest, without the isolated cylinders, from the chart coordinates ``uv``.
        """
        table = self._table
        lo, hi = table.leaf_lo[leaf], table.leaf_hi[leaf]
        u = np.clip(2.0 * (uv - lo) / (hi - lo) - 1.0, -1.0, 1.0)
        basis_x = lagrange_basis(u[:, 0], self._points, self._weights)
        basis_y = lagrange_basis(u[:, 1], self._points, self._weights)
        values = table.node_values[table.leaf_nodes[leaf]]  # (P, p, p, M)
        coefficients = np.einsum("pi,pijh->pjh", basis_x, values)
        coefficients = np.einsum("pj,pjh->ph", basis_y, coefficients)
        half = self._half
        a = coefficients[:, : half + 1]
        b = np.zeros_like(a)
        b[:, 1:half] = coefficients[:, half + 1:]
        phase = self._orders[None, :] * theta[:, None]
        c, s = np.cos(phase), np.sin(phase)
        return (a * c + b * s) @ self._cos + (b * c - a * s) @ self._sin


class _SignedDistance:
    """Signed distance (m) from points to a scene's obstacles, with numpy.

    Circles are exact (centre distance minus radius); every other obstacle is its polygon's
    rings (exterior and holes) as segments. Positive in the water, minus the distance to the
    nearest boundary inside an obstacle, as :meth:`~electrolocation.scene.Scene.signed_distance`.
    """

    def __init__(self, scene: Scene) -> None:
        from ...scene.obstacle import Circle

        circles, segments, polygons = [], [], []
        for obstacle in scene.obstacles:
            if isinstance(obstacle.outline, Circle):
                circles.append([*obstacle.outline.center, obstacle.outline.radius])
                continue
            polygons.append(obstacle.geometry)
            geometry = obstacle.geometry
            for ring in [geometry.exterior, *geometry.interiors]:
                xy = np.asarray(ring.coords)
                segments.append(np.concatenate([xy[:-1], xy[1:]], axis=1))
        self._circles = np.array(circles).reshape(-1, 3)
        self._segments = np.concatenate(segments) if segments else np.zeros((0, 4))
        self._polygons = polygons
        self._empty = not scene.obstacles

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Signed distances of points ``(P, 2)`` in metres, shape ``(P,)``."""
        import shapely

        if self._empty:
            return np.full(len(points), np.inf)
        boundary = np.full(len(points), np.inf)
        inside = np.zeros(len(points), dtype=bool)
        if len(self._circles):
            centre = np.hypot(points[:, None, 0] - self._circles[None, :, 0],
                              points[:, None, 1] - self._circles[None, :, 1])
            gap = centre - self._circles[None, :, 2]
            boundary = np.minimum(boundary, np.abs(gap).min(axis=1))
            inside |= np.any(gap < 0.0, axis=1)
        if len(self._segments):
            start, end = self._segments[:, :2], self._segments[:, 2:]
            delta = end - start
            length2 = np.maximum(np.sum(delta * delta, axis=1), 1e-300)
            rel = points[:, None, :] - start[None, :, :]
            t = np.clip(np.sum(rel * delta[None], axis=-1) / length2[None], 0.0, 1.0)
            offset = rel - t[..., None] * delta[None]
            boundary = np.minimum(boundary, np.sqrt(np.min(np.sum(offset * offset, axis=-1),
                                                           axis=1)))
            for polygon in self._polygons:
                inside |= shapely.contains_xy(polygon, points[:, 0], points[:, 1])
        return np.where(inside, -boundary, boundary)
