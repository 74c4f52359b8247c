"""Random fields at once: a frame and isolated cylinders, superposed.

Why
---
A fast table of one scene costs minutes to build (:mod:`.build`), which is nothing for a
scenario run many times and everything for an evaluation over hundreds of random fields, each
seen once. But a random field is a *frame* that never changes — two long, straight barricades —
and cylinders of a few kinds at random places. :class:`SuperposedSceneModel` approximates the
scene's image by

    Φ ≈ Φ_frame(y, θ) + Σ_d Φ_d(r_d, ψ_d),

the frame alone (long straight walls: the image does not depend on ``x`` along them) plus each
cylinder alone (:mod:`.discs`: the image depends only on the distance from its axis and the
heading relative to it). Both are tabulated once and shared: the frame per geometry and
materials, the cylinders per radius and material (:class:`SceneLibrary`), so a new field costs
nothing to set up once its kinds have been seen; ``scene generate --radius-step`` draws radii
from a short list for that reason.

What it leaves out, and how much
--------------------------------
The interactions: the cylinders' response to the fields the others and the barricades scatter.
They are of second order in the obstacles' (small) images, and largest where the image itself is
smallest — in open water far from everything. ``docs/solver.md`` ("The superposed model") gives
the error measured against the direct BEM on random fields; the mean of the image (its ``a₀``
harmonic, the ring's common-mode potential) carries most of it, because the floating potential
of a conductor depends on every other body. A navigator that uses the image's mean-free part
(``electrolocation.estimation.clutter``) is insensitive to it.

Along a straight frame the image is independent of ``x`` to within 0.6 µV over the 1 m course
(the barricades extend 0.4 m past the start and finish lines; measured against the direct BEM
of the frame alone), so a straight frame is a table in ``y`` only, at the middle of its length
(:class:`StripTable`). Any other frame — the tank scale's glass tank around two short barricade
plates, whose ends and walls are within a sensor's reach of the course — is tabulated alone
over the course's water (:func:`frame_region`) by the two-dimensional fast model of
:mod:`electrolocation.field.fast` (:class:`PlaneTable`; minutes to build, once per frame
geometry and materials, and kept in that model's on-disk cache). Poses the tables do not
resolve — within one panel of a cylinder or of a frame body — are solved directly (the
isolated cylinder's own small BEM model, or the frame's), never extrapolated.

A cylinder farther from the sensor than its table reaches (the library's ``reach``) is left
out, its image being below :attr:`SuperposedSceneModel.far_bound` there (the tabulated image
at the reach, from which it only decays: see that attribute).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import shapely

from ..._validation import check_positive
from ...errors import AccuracyWarning, ParameterError
from ...geometry import Pose, as_pose
from ...scene.obstacle import Circle, Obstacle
from ...scene.scene import Scene
from ...sensor import RingSensor
from .build import FastSettings
from .chebyshev import barycentric_weights, chebyshev_points, lagrange_basis
from .discs import (
    DiscKind,
    DiscTable,
    _kind_key,
    assemble_discs,
    disc_obstacles,
    finished_intervals,
    sampling_plan,
    split_intervals,
    tabulate_kind,
)
from .model import FastSceneModel, _SignedDistance

__all__ = ["PlaneTable", "SceneLibrary", "StripTable", "SuperposedSceneModel", "frame_extent",
           "frame_region"]


@dataclass(frozen=True)
class StripTable:
    """Image of a straight frame as a function of ``y`` and the heading (per ampere).

    Parameters
    ----------
    lo, hi : numpy.ndarray, shape ``(Q,)``
        Intervals in ``y``, m, sorted.
    values : numpy.ndarray, shape ``(Q, p, M)``
        Fourier coefficients ``[a_0 … a_{M/2}, b_1 … b_{M/2−1}]`` in the heading of receptor
        0's image per ampere (V/A) at the ``p`` Chebyshev nodes of each interval.
    solves : int
        Direct poses solved.
    """

    lo: np.ndarray
    hi: np.ndarray
    values: np.ndarray
    solves: int

    def covers(self, y: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
        """Whether each ``y`` lies in the tabulated range.

        Parameters
        ----------
        y : numpy.ndarray, shape ``(P,)``
            Lateral positions of the sensor centre, m.
        x : numpy.ndarray, shape ``(P,)``, optional
            Positions along the frame, m: ignored (the strip does not depend on ``x``); taken
            so that a strip and a :class:`PlaneTable` are called alike.

        Returns
        -------
        numpy.ndarray of bool, shape ``(P,)``
        """
        return (y >= self.lo[0]) & (y <= self.hi[-1])

    def image(self, receptors: int, y: np.ndarray, theta: np.ndarray,
              x: np.ndarray | None = None) -> np.ndarray:
        """Images per ampere of poses at ``y`` with headings ``theta``.

        Parameters
        ----------
        receptors : int
            Receptor count ``m`` of the ring.
        y : numpy.ndarray, shape ``(P,)``
            Lateral positions, m, inside the tabulated range (see :meth:`covers`).
        theta : numpy.ndarray, shape ``(P,)``
            Headings, rad.
        x : numpy.ndarray, shape ``(P,)``, optional
            Ignored (as in :meth:`covers`).

        Returns
        -------
        numpy.ndarray, shape ``(P, m)``
            V/A.
        """
        p = self.values.shape[1]
        q = np.clip(np.searchsorted(self.lo, y, side="right") - 1, 0, len(self.lo) - 1)
        u = np.clip(2.0 * (y - self.lo[q]) / (self.hi[q] - self.lo[q]) - 1.0, -1.0, 1.0)
        basis = lagrange_basis(u, chebyshev_points(p), barycentric_weights(p))  # (P, p)
        coefficients = np.einsum("pc,pch->ph", basis, self.values[q])
        return _synthesise(coefficients, theta, receptors)


@dataclass(frozen=True)
class PlaneTable:
    """Image of any frame as a function of ``(x, y)`` and the heading (per ampere).

    The frame alone tabulated by the two-dimensional fast model
    (:class:`~electrolocation.field.fast.FastSceneModel`) over a region of water; called like a
    :class:`StripTable`, but ``x`` is needed.

    Parameters
    ----------
    model : FastSceneModel
        The frame's fast model (its fallback, the frame's direct BEM, serves what the table
        does not resolve).
    region : tuple of float
        ``(xmin, ymin, xmax, ymax)`` tabulated, m.
    """

    model: FastSceneModel
    region: tuple[float, float, float, float]

    @property
    def solves(self) -> int:
        """Direct poses solved to build the table in this process (0: loaded from the cache)."""
        return int(self.model.table.solves) if math.isfinite(self.model.build_seconds) else 0

    def covers(self, y: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
        """Whether the table resolves each position (else: the frame's direct model).

        Parameters
        ----------
        y : numpy.ndarray, shape ``(P,)``
            Lateral positions of the sensor centre, m.
        x : numpy.ndarray, shape ``(P,)``
            Positions along the course, m (required).

        Returns
        -------
        numpy.ndarray of bool, shape ``(P,)``

        Raises
        ------
        ParameterError
            Naming ``x`` when it is missing.
        """
        y = np.asarray(y, dtype=float).reshape(-1)
        x = self._x(x, y)
        return self.model.resolved(np.column_stack([x, y, np.zeros_like(y)]))

    def image(self, receptors: int, y: np.ndarray, theta: np.ndarray,
              x: np.ndarray | None = None) -> np.ndarray:
        """Images per ampere of poses at ``(x, y)`` with headings ``theta``.

        Parameters
        ----------
        receptors : int
            Receptor count ``m`` of the ring (that of the table).
        y : numpy.ndarray, shape ``(P,)``
            Lateral positions, m, resolved by the table (see :meth:`covers`; others are solved
            directly, slowly).
        theta : numpy.ndarray, shape ``(P,)``
            Headings, rad.
        x : numpy.ndarray, shape ``(P,)``
            Positions along the course, m (required).

        Returns
        -------
        numpy.ndarray, shape ``(P, m)``
            V/A.

        Raises
        ------
        ParameterError
            Naming ``x`` when it is missing, or ``receptors`` for another receptor count.
        """
        y = np.asarray(y, dtype=float).reshape(-1)
        x = self._x(x, y)
        unit = self.model.sensor
        if int(receptors) != unit.receptors:
            raise ParameterError("receptors", receptors,
                                 f"the frame's table is of {unit.receptors} receptors")
        unit = RingSensor(receptors=unit.receptors, radius=unit.radius, current=1.0)
        theta = np.asarray(theta, dtype=float).reshape(-1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AccuracyWarning)
            return self.model.image(unit, np.column_stack([x, y, theta]))

    @staticmethod
    def _x(x, y: np.ndarray) -> np.ndarray:
        if x is None:
            raise ParameterError("x", x, "a frame tabulated in the plane needs the positions "
                                 "along the course as well as y")
        x = np.asarray(x, dtype=float).reshape(-1)
        if x.shape != y.shape:
            raise ParameterError("x", x.shape, f"must have the shape of y, {y.shape}")
        return x


def _synthesise(coefficients: np.ndarray, theta: np.ndarray, receptors: int) -> np.ndarray:
    """Receptor ``j`` at heading ``θ`` sees receptor 0's image at heading ``θ + 2πj/m``."""
    count = coefficients.shape[-1]
    half = count // 2
    orders = np.arange(half + 1)
    phase = orders[None, None, :] * (theta[:, None, None]
                                     + 2.0 * np.pi * np.arange(receptors)[None, :, None]
                                     / receptors)
    a = coefficients[:, None, : half + 1]
    b = np.zeros_like(a)
    b[..., 1:half] = coefficients[:, None, half + 1:]
    return np.sum(a * np.cos(phase) + b * np.sin(phase), axis=-1)


def frame_extent(frame: Scene) -> tuple[float, float, float, float]:
    """The straight frame's extent ``(x0, x1, y_low, y_high)``.

    Its bodies' ``x`` range, and the water between them in ``y``.

    Parameters
    ----------
    frame : Scene
        Two or more bodies that are axis-aligned rectangles over the same ``x`` range, some
        below and some above the line ``y = 0`` (the barricades of a field).

    Returns
    -------
    tuple of float
        m.

    Raises
    ------
    ParameterError
        Naming ``scene`` when the frame is not of that form.
    """
    x0 = x1 = None
    low, high = -math.inf, math.inf
    for obstacle in frame.obstacles:
        geometry = obstacle.geometry
        minx, miny, maxx, maxy = geometry.bounds
        box = shapely.box(minx, miny, maxx, maxy)
        if not math.isclose(geometry.area, box.area, rel_tol=1e-9) or (
                x0 is not None and (abs(minx - x0) > 1e-9 or abs(maxx - x1) > 1e-9)):
            raise ParameterError(
                "scene", frame.name, "the superposed model needs a frame of straight "
                "barricades: axis-aligned rectangles over one x range (random fields drawn by "
                "`scene generate field`); use scene_model = \"fast\" or \"direct\"")
        x0, x1 = minx, maxx
        if maxy <= 0.0:
            low = max(low, maxy)
        elif miny >= 0.0:
            high = min(high, miny)
        else:
            raise ParameterError("scene", frame.name, "a frame body crosses y = 0")
    if x0 is None or not (math.isfinite(low) and math.isfinite(high)):
        raise ParameterError("scene", frame.name, "the superposed model needs a barricade on "
                             "each side (a field drawn without barricades has no frame)")
    return float(x0), float(x1), float(low), float(high)


def frame_region(frame: Scene) -> tuple[float, float, float, float]:
    """The course's water in a frame: ``(xmin, ymin, xmax, ymax)``, m.

    In ``y``: between the innermost bodies below and above the line ``y = 0`` (the barricades),
    or an enclosure's water where a side has none. In ``x``: the water of the frame's enclosure
    (a tank), else the barricades' ``x`` range. What :class:`PlaneTable` tabulates.

    Parameters
    ----------
    frame : Scene
        The frame alone: bodies each wholly below or above ``y = 0``, and at most enclosures
        (obstacles with holes: a tank's walls) around them.

    Returns
    -------
    tuple of float
        m.

    Raises
    ------
    ParameterError
        Naming ``scene`` when a body that is not an enclosure crosses ``y = 0``, or when a
        side has neither a barricade nor an enclosure's wall.
    """
    low, high = -math.inf, math.inf
    x_lo, x_hi = math.inf, -math.inf
    inner = None
    for obstacle in frame.obstacles:
        geometry = obstacle.geometry
        if obstacle.is_enclosure:
            holes = [shapely.Polygon(ring) for ring in geometry.interiors]
            hole = max(holes, key=lambda h: h.area)
            inner = hole.bounds if inner is None else (
                max(inner[0], hole.bounds[0]), max(inner[1], hole.bounds[1]),
                min(inner[2], hole.bounds[2]), min(inner[3], hole.bounds[3]))
            continue
        minx, miny, maxx, maxy = geometry.bounds
        if maxy <= 0.0:
            low = max(low, maxy)
        elif miny >= 0.0:
            high = min(high, miny)
        else:
            raise ParameterError("scene", frame.name, f"a frame body ({obstacle.name!r}) "
                                 "crosses y = 0: the superposed model needs the course "
                                 "between the frame's bodies")
        x_lo, x_hi = min(x_lo, minx), max(x_hi, maxx)
    if inner is not None:
        low, high = max(low, inner[1]), min(high, inner[3])
        x_lo, x_hi = inner[0], inner[2]
    if not (math.isfinite(low) and math.isfinite(high) and math.isfinite(x_lo)
            and math.isfinite(x_hi)) or high <= low or x_hi <= x_lo:
        raise ParameterError("scene", frame.name, "the superposed model needs a barricade on "
                             "each side (a field drawn without barricades has no frame)")
    return float(x_lo), float(low), float(x_hi), float(high)


class SceneLibrary:
    """Tables shared across scenes: frames, and cylinders by kind, built on first use.

    One library serves every scene solved with the same BEM settings and ``scene_size`` (the
    wavenumber rule of the direct model, kept equal so that the isolated images carry the same
    discretisation as the scene's); an evaluation keeps one for all its fields.

    Parameters
    ----------
    sensor : RingSensor
        Receptor count and ring radius (any current is served).
    bem_settings : dict
        Keyword arguments of the direct :class:`~electrolocation.field.bem.BemModel`
        (``dimension``, ``panel_size``, ``depth`` …; electrodes ``"ring"``).
    scene_size : float
        Size of the scenes, m (the direct model's wavenumber rule).
    reach : float
        Largest distance from a cylinder's axis tabulated, m (farther: its image is left out,
        below :attr:`SuperposedSceneModel.far_bound`).
    clearance : float, default 1.0
        Smallest tabulated gap to an obstacle, in panel lengths (> 0; closer: direct solve).
    nodes : int, default 10
        Chebyshev nodes per interval.
    rotations : int, default 8
        Headings solved per node (``m · rotations`` samples of the heading).
    tolerance : float, default 1e-4
        Target of the trailing Chebyshev coefficients, relative to the interval's smallest
        peak-to-peak image.
    region : tuple of float, optional
        ``(xmin, ymin, xmax, ymax)``, m, that a frame which is not straight is tabulated over
        (:class:`PlaneTable`); default :func:`frame_region` of the frame.
    frame_settings : FastSettings, optional
        Tabulation settings of such a frame (default :class:`~.build.FastSettings`).
    cache : bool, default True
        Look such a frame's table up in, and store it to, the fast model's on-disk cache.
    cache_dir : path-like, optional
        The cache directory (else ``$ELECTROLOCATION_CACHE``, else the user cache directory).
    progress : bool, default False
        Show a progress bar while such a frame is tabulated.
    """

    def __init__(self, sensor: RingSensor, bem_settings: dict, *, scene_size: float,
                 reach: float, clearance: float = 1.0, nodes: int = 10, rotations: int = 8,
                 tolerance: float = 1e-4,
                 region: tuple[float, float, float, float] | None = None,
                 frame_settings: FastSettings | None = None, cache: bool = True,
                 cache_dir=None, progress: bool = False) -> None:
        if not isinstance(sensor, RingSensor):
            raise ParameterError("sensor", sensor, "must be a RingSensor")
        self.sensor = RingSensor(receptors=sensor.receptors, radius=sensor.radius, current=1.0)
        self.bem_settings = {**bem_settings, "electrodes": "ring",
                             "scene_size": check_positive("scene_size", scene_size)}
        self.reach = check_positive("reach", reach)
        self.clearance = check_positive("clearance", clearance)
        self.nodes, self.rotations, self.tolerance = int(nodes), int(rotations), float(tolerance)
        if region is not None:
            region = tuple(float(v) for v in region)
            if len(region) != 4 or not (all(math.isfinite(v) for v in region)
                                        and region[2] > region[0] and region[3] > region[1]):
                raise ParameterError("region", region,
                                     "must be finite (xmin, ymin, xmax, ymax), xmax > xmin, "
                                     "ymax > ymin")
        self.region = region
        self.frame_settings = FastSettings() if frame_settings is None else frame_settings
        if not isinstance(self.frame_settings, FastSettings):
            raise ParameterError("frame_settings", frame_settings, "must be a FastSettings")
        self.cache, self.cache_dir, self.progress = bool(cache), cache_dir, bool(progress)
        self._kinds: dict[tuple, DiscKind] = {}
        self._frames: dict[tuple, tuple[StripTable | PlaneTable, object]] = {}

    @property
    def solves(self) -> int:
        """Direct poses solved for every table built so far."""
        return (sum(k.solves for k in self._kinds.values())
                + sum(t.solves for t, _ in self._frames.values()))

    @property
    def resolution(self) -> float:
        """Smallest gap between the sensor disc and an obstacle that the tables serve, m.

        ``clearance`` panel lengths of the library's panel size (closer poses are solved
        directly, where the direct BEM itself no longer resolves the image: within one panel of
        a straight wall its image changes by 2–85 % of its peak-to-peak as the sensor moves by
        less than a panel along the wall, measured on the ``field-*`` barricades).
        """
        return self.clearance * float(self.bem_settings["panel_size"])

    @property
    def kinds(self) -> int:
        """Cylinder kinds tabulated so far."""
        return len(self._kinds)

    @property
    def frames(self) -> int:
        """Frames tabulated (or loaded) so far."""
        return len(self._frames)

    # -- cylinders -------------------------------------------------------------------------

    def kind(self, obstacle: Obstacle, water, frequency: float) -> DiscKind:
        """The table of one cylinder kind (radius, material, panel size), built on first use.

        Parameters
        ----------
        obstacle : Obstacle
            A circle.
        water : Material
            The scene's water.
        frequency : float
            The scene's frequency, Hz.

        Returns
        -------
        DiscKind
        """
        panel = float(self.bem_settings["panel_size"])
        key = (*_kind_key(obstacle, panel), water, float(frequency))
        if key not in self._kinds:
            self._kinds[key] = tabulate_kind(
                obstacle, water, frequency, self.bem_settings, self.sensor,
                clearance=self.clearance, reach=self.reach, panel_size=panel,
                nodes=self.nodes, rotations=self.rotations, tolerance=self.tolerance)
        return self._kinds[key]

    def discs(self, scene: Scene, indices: list[int]) -> tuple[DiscTable, list[DiscKind]]:
        """The :class:`~.discs.DiscTable` of a scene's circles, from the shared kinds.

        Parameters
        ----------
        scene : Scene
            The scene.
        indices : list of int
            Its separate circles (:func:`~.discs.disc_obstacles`).

        Returns
        -------
        tuple
            ``(DiscTable, kinds)``: the table and the kinds its rows refer to.
        """
        kinds: list[DiscKind] = []
        kind_of: list[int] = []
        for index in indices:
            made = self.kind(scene.obstacles[index], scene.water, scene.frequency)
            if not any(made is k for k in kinds):
                kinds.append(made)
            kind_of.append(next(i for i, k in enumerate(kinds) if k is made))
        centre = np.array([scene.obstacles[i].outline.center for i in indices]).reshape(-1, 2)
        table = assemble_discs(centre, np.array(kind_of, dtype=np.int64), kinds,
                               nodes=self.nodes, ripple=8,
                               samples=self.sensor.receptors * self.rotations)
        return table, kinds

    # -- the frame -------------------------------------------------------------------------

    def frame(self, frame: Scene) -> tuple[StripTable | PlaneTable, object]:
        """The table of a frame and its model for what the table does not serve, on first use.

        A straight frame (:func:`frame_extent`) gets a :class:`StripTable` (seconds) and its
        direct :class:`~electrolocation.field.bem.BemModel`; any other (a tank around the
        barricades) a :class:`PlaneTable` over :attr:`region` or :func:`frame_region`
        (minutes, or a cache load) and the :class:`~electrolocation.field.fast.FastSceneModel`
        it wraps, whose fallback is the frame's direct BEM (built on first need).

        Parameters
        ----------
        frame : Scene
            The frame alone.

        Returns
        -------
        tuple
            ``(table, model)``.

        Raises
        ------
        ParameterError
            Naming ``scene`` when the frame has no barricade on a side, or a body that is not
            an enclosure crosses ``y = 0`` (see :func:`frame_region`).
        """
        from ..bem import BemModel

        key = (tuple((o.geometry.wkb, o.material, o.perfect_conductor, o.panel_size)
                     for o in frame.obstacles), frame.water, float(frame.frequency))
        if key in self._frames:
            return self._frames[key]
        try:
            x0, x1, low, high = frame_extent(frame)
        except ParameterError:
            region = frame_region(frame) if self.region is None else self.region
            self._frames[key] = _tabulate_plane(frame, self, region)
            return self._frames[key]
        model = BemModel(frame, **self.bem_settings)
        gap = self.clearance * float(self.bem_settings["panel_size"]) + self.sensor.radius
        table = _tabulate_strip(model, self.sensor, 0.5 * (x0 + x1), low + gap, high - gap,
                                self.nodes, self.rotations, self.tolerance)
        self._frames[key] = (table, model)
        return self._frames[key]


def _tabulate_plane(frame: Scene, library: SceneLibrary,
                    region: tuple[float, float, float, float]) -> tuple[PlaneTable, object]:
    """The frame's fast model over ``region``: from the on-disk cache, or built (and stored).

    As :func:`electrolocation.field.fast.scene_model`, with the library's BEM settings (its
    ``scene_size`` included, so that the frame's images carry the scene's wavenumber rule).
    """
    from ..bem import BemModel
    from .build import build_table
    from .cache import cache_path, load_table, model_key, save_table

    unit, settings, bem = library.sensor, library.frame_settings, library.bem_settings
    key = model_key(frame, unit, bem, settings, region)
    path = cache_path(key, library.cache_dir)
    loaded = load_table(path, key) if library.cache else None
    if loaded is not None:
        model = FastSceneModel(frame, unit, loaded[0], bem, key=key,
                               max_leaf_error=settings.tolerance)
        return PlaneTable(model=model, region=region), model
    start = time.perf_counter()
    direct = BemModel(frame, **bem)
    table = build_table(direct, unit, settings, panel_size=float(bem["panel_size"]),
                        bounds=region, progress=library.progress, bem_settings=bem)
    seconds = time.perf_counter() - start
    if library.cache:
        save_table(path, key, table, {
            "scene": frame.name, "build_seconds": seconds, "solves": table.solves,
            "bem": bem, "sensor": [unit.receptors, unit.radius], "superposed_frame": True})
    model = FastSceneModel(frame, unit, table, bem, direct=direct, key=key,
                           build_seconds=seconds, max_leaf_error=settings.tolerance)
    return PlaneTable(model=model, region=region), model


def _tabulate_strip(model, unit: RingSensor, x: float, y_min: float, y_max: float, nodes: int,
                    rotations: int, tolerance: float) -> StripTable:
    """Adaptive piecewise-Chebyshev table in ``y`` of a frame's image at ``x``."""
    from .build import fourier_coefficients

    m = unit.receptors
    count, headings, points, inverse = sampling_plan(m, rotations, nodes)
    edges = np.linspace(y_min, y_max, 9)
    pending = list(itertools.pairwise(edges))
    done: list[tuple[float, float, np.ndarray]] = []
    solves = 0
    floor = None
    while pending:
        y = np.array([lo + (hi - lo) * 0.5 * (points + 1.0) for lo, hi in pending]).ravel()
        yy, hh = np.meshgrid(y, headings, indexing="ij")
        poses = np.column_stack([np.full(yy.size, x), yy.ravel(), hh.ravel()])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AccuracyWarning)
            images = model.image(unit, poses).reshape(len(y), rotations, m)
        solves += len(poses)
        samples = images.transpose(0, 2, 1).reshape(len(y), count)
        coefficients = fourier_coefficients(samples).reshape(len(pending), nodes, count)
        scale = np.ptp(samples, axis=1).reshape(len(pending), nodes).min(axis=1)
        if floor is None:
            floor = 1e-6 * float(np.ptp(samples, axis=1).max())
        chebyshev = np.einsum("ni,cih->cnh", inverse, coefficients)
        tail = (np.abs(chebyshev[:, -1]) + np.abs(chebyshev[:, -2])).sum(axis=-1)
        pending = split_intervals(pending, tail > tolerance * np.maximum(scale, floor),
                                  coefficients, done, narrowest=1e-4)
    lo, hi, values = finished_intervals(done)
    return StripTable(lo=lo, hi=hi, values=values, solves=solves)


def _far_bound(kind: DiscKind) -> float:
    """``max_ψ |g(r_max, ψ)|`` bounded by the sum of the outermost node's |coefficients|, V/A."""
    return float(np.sum(np.abs(kind.values[-1, -1, 0])))


class SuperposedSceneModel:
    """Field model of a random field: the frame plus isolated cylinders.

    Build it with :meth:`from_scene`. A field model like the others (``image``,
    ``clearance``); see the module notes for what it leaves out.

    The frame's table (``strip``, kept as ``_strip``) is a :class:`StripTable` for a straight
    frame and a :class:`PlaneTable` for any other; both have the same two methods, and the
    model calls them so:

    - ``covers(y, x) -> bool array (P,)``: whether the table serves the sensor centres
      ``(x, y)`` (m, arrays of shape ``(P,)``). The strip ignores ``x`` (``covers(y)`` works);
      the plane table needs it.
    - ``image(receptors, y, theta, x) -> array (P, m)``: images per ampere (V/A) of the
      covered poses (headings ``theta`` in rad). Again ``x`` is optional for the strip only.

    The frame's model (``frame_model``, kept as ``_frame_model``) serves the rest through
    ``image(sensor, poses)``: the frame's direct BEM for a strip, the frame's
    :class:`~electrolocation.field.fast.FastSceneModel` (the same table, with the direct BEM
    as its fallback) for a plane table.

    Parameters
    ----------
    scene : Scene
        The whole scene (its clearance is exact).
    sensor : RingSensor
        The ring the library was built for.
    strip : StripTable or PlaneTable
        The frame's table.
    frame_model : BemModel or FastSceneModel
        The frame's model for poses the table does not cover.
    discs : DiscTable
        The cylinders.
    kinds : list
        Their kinds (isolated direct models for poses closer than a table's inner radius).
    """

    def __init__(self, scene: Scene, sensor: RingSensor, strip: StripTable | PlaneTable,
                 frame_model, discs: DiscTable, kinds: list) -> None:
        self._scene = scene
        self._sensor = sensor
        self._strip = strip
        self._frame_model = frame_model
        self._discs = discs
        self._kinds = kinds
        self._distance = _SignedDistance(scene)
        outer = np.array([k.offset + math.exp(k.hi[-1]) for k in kinds])
        self._outer = outer[discs.kind] if discs.count else np.zeros(0)
        self._far = np.array([_far_bound(k) for k in kinds])
        self._subsets: dict[bytes, DiscTable] = {}

    @classmethod
    def from_scene(cls, scene: Scene, library: SceneLibrary) -> SuperposedSceneModel:
        """The model of ``scene`` from (and adding to) a library.

        Parameters
        ----------
        scene : Scene
            A field: separate circles between barricades (straight, or in a tank).
        library : SceneLibrary
            Shared tables (same BEM settings and scene size).

        Returns
        -------
        SuperposedSceneModel

        Raises
        ------
        ParameterError
            If the scene is not of that form, or larger than the library's ``reach`` allows
            (a cylinder farther than that from a corner of the frame's course).
        """
        indices, frame = split_frame(scene)
        strip, frame_model = library.frame(frame)
        discs, kinds = library.discs(scene, indices)
        check_reach(library, scene, frame, strip, discs.centre.reshape(-1, 2))
        return cls(scene, library.sensor, strip, frame_model, discs, kinds)

    @property
    def far_bound(self) -> float:
        """Largest image a cylinder beyond its table's reach could add, per ampere, V/A.

        Beyond the reach (the library's ``reach`` from the axis) a cylinder is left out of
        :meth:`image`. This is the largest ``|Φ|`` over the ring's headings of the kinds'
        tabulated images at the reach (the sum of the absolute Fourier coefficients at the
        outermost node), summed over the cylinders: farther out an isolated cylinder's image
        only decays (the far field of a bounded scatterer lit by a source a distance ``r``
        away, seen by receptors beside it; measured with the direct BEM, a 10 cm aluminium
        cylinder and the 75 mm ring: about ``r⁻³·³`` from 3 to 20 m, and
        ``tests/field/test_superposed.py`` checks the bound at 1.5 and 3 times the reach).
        Multiply by the sensor's current for volts (``docs/solver.md``: below 0.003 µV per
        cylinder at 1 mA at both scales).

        Returns
        -------
        float
            V/A; 0 without cylinders.
        """
        if not self._discs.count:
            return 0.0
        return float(np.sum(self._far[self._discs.kind]))

    @property
    def scene(self) -> Scene:
        """The scene."""
        return self._scene

    def image(self, sensor: RingSensor, poses: Pose | object) -> np.ndarray:
        """Electric image, V, shape ``(..., m)``: frame plus cylinders, each alone.

        Finite at every pose off the obstacles: a cylinder farther than its table's reach is
        left out (it would add less than :attr:`far_bound` times the current).

        Parameters
        ----------
        sensor : RingSensor
            Receptor count and ring radius of the library (any current).
        poses : Pose or array_like, shape ``(..., 3)``
            Poses ``(x, y, θ)`` in m, m, rad.

        Returns
        -------
        numpy.ndarray, shape ``(..., m)``
        """
        if not isinstance(sensor, RingSensor) or sensor.receptors != self._sensor.receptors \
                or not np.isclose(sensor.radius, self._sensor.radius, rtol=1e-12, atol=0.0):
            raise ParameterError("sensor", sensor,
                                 f"the superposed model was built for {self._sensor.receptors} "
                                 f"receptors on a ring of radius {self._sensor.radius:g} m")
        pose = as_pose(poses)
        flat = pose.reshape(-1)
        xy = np.column_stack([flat.x, flat.y])
        rows = np.column_stack([xy, flat.theta])
        out = np.zeros((len(xy), sensor.receptors))
        strip = self._strip.covers(flat.y, flat.x)
        if np.any(strip):
            out[strip] = self._strip.image(sensor.receptors, flat.y[strip], flat.theta[strip],
                                           flat.x[strip])
        if not np.all(strip):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", AccuracyWarning)
                out[~strip] = self._frame_model.image(self._sensor, flat[~strip])
        discs = self._discs
        if discs.count:
            r = np.hypot(xy[:, None, 0] - discs.centre[None, :, 0],
                         xy[:, None, 1] - discs.centre[None, :, 1])
            near = np.any(r < discs.inner[None, :], axis=1)
            beyond = r > self._outer[None, :]
            plain = ~near & ~np.any(beyond, axis=1)
            if np.any(plain):
                out[plain] += discs.image(self._sensor, rows[plain])
            far = ~near & ~plain
            if np.any(far):
                masks, group = np.unique(beyond[far], axis=0, return_inverse=True)
                where = np.flatnonzero(far)
                for number, mask in enumerate(masks):
                    chosen = where[group.reshape(-1) == number]
                    out[chosen] += self._subset(~mask).image(self._sensor, rows[chosen])
            for i in np.flatnonzero(near):
                out[i] += self._near_discs(rows[i])
        return (out * sensor.current).reshape(*pose.shape, sensor.receptors)

    def _subset(self, keep: np.ndarray) -> DiscTable:
        """The disc table of the cylinders ``keep`` (bool, ``(D,)``), kept for reuse."""
        tag = keep.tobytes()
        if tag not in self._subsets:
            discs = self._discs
            self._subsets[tag] = dataclasses.replace(
                discs, centre=discs.centre[keep], kind=discs.kind[keep], inner=discs.inner[keep])
        return self._subsets[tag]

    def _near_discs(self, pose: np.ndarray) -> np.ndarray:
        """Cylinders' images per ampere at one pose within some table's inner radius."""
        discs = self._discs
        total = np.zeros(self._sensor.receptors)
        for d in range(discs.count):
            rel = pose - np.array([*discs.centre[d], 0.0])
            kind = self._kinds[discs.kind[d]]
            if math.hypot(rel[0], rel[1]) > self._outer[d]:
                continue  # beyond the reach: left out (far_bound)
            if math.hypot(rel[0], rel[1]) >= kind.inner:
                single = dataclasses.replace(discs, centre=discs.centre[d:d + 1],
                                             kind=discs.kind[d:d + 1],
                                             inner=discs.inner[d:d + 1])
                total += single.image(self._sensor, pose[None])[0]
            else:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", AccuracyWarning)
                    total += kind.model.image(self._sensor, rel[None])[0]
        return total

    #: The fast model's clearance (exact circles, numpy segments), on this scene's distance.
    clearance = FastSceneModel.clearance

    def __repr__(self) -> str:
        return (f"SuperposedSceneModel({self._scene.name!r}, {self._discs.count} cylinders, "
                f"{len(self._kinds)} kinds)")


def split_frame(scene: Scene) -> tuple[list[int], Scene]:
    """A field's separate cylinders and the rest of it, the frame.

    Parameters
    ----------
    scene : Scene
        A field: separate circles between barricades (straight, or in a tank).

    Returns
    -------
    indices : list of int
        The separate cylinders' indices in ``scene.obstacles``.
    frame : Scene
        The other obstacles, in the same water.

    Raises
    ------
    ParameterError
        Naming ``scene`` when it is not a Scene, or has circles that touch.
    """
    if not isinstance(scene, Scene):
        raise ParameterError("scene", scene, "must be a Scene")
    indices = disc_obstacles(scene)
    chosen = set(indices)
    rest = [o for i, o in enumerate(scene.obstacles) if i not in chosen]
    if any(isinstance(o.outline, Circle) for o in rest):
        raise ParameterError("scene", scene.name, "touching circles are not separate "
                             "cylinders: the superposed model needs separate ones")
    frame = Scene(tuple(rest), water=scene.water, frequency=scene.frequency,
                  name=f"{scene.name}: frame")
    return indices, frame


def check_reach(library: SceneLibrary, scene: Scene, frame: Scene, strip: object,
                centres: np.ndarray) -> None:
    """Refuse a field whose cylinders lie farther than the library's reach from its course.

    Parameters
    ----------
    library : SceneLibrary
        Its ``reach``, m.
    scene : Scene
        The field (named in the error).
    frame : Scene
        Its frame (:func:`split_frame`).
    strip : StripTable or PlaneTable
        The frame's table: a plane table's region, else the straight frame's extent, is the
        course.
    centres : numpy.ndarray, shape ``(D, 2)``
        The cylinders' centres, m.

    Raises
    ------
    ParameterError
        Naming ``library.reach`` when a cylinder is farther than that from a corner of the
        course.
    """
    if not len(centres):
        return
    if isinstance(strip, PlaneTable):
        x0, low, x1, high = strip.region
    else:
        x0, x1, low, high = frame_extent(frame)
    corners = np.array([[x0, low], [x0, high], [x1, low], [x1, high]])
    far = float(np.max(np.hypot(*(centres[:, None, :] - corners[None]).T)))
    if far > library.reach:
        raise ParameterError("library.reach", library.reach,
                             f"must be at least {far:.3g} m for scene {scene.name!r}")
