"""Random fields at once: a straight frame and isolated cylinders, superposed.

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

Along the frame the image is independent of ``x`` to within 0.6 µV over the 1 m course (the
barricades extend 0.4 m past the start and finish lines; measured against the direct BEM of
the frame alone), so the frame is a table in ``y`` only, at the middle of its length. Poses
the tables do not resolve — within one panel of a cylinder or of a barricade — are solved
directly (the isolated cylinder's own small BEM model, or the frame's), never extrapolated.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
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

__all__ = ["SceneLibrary", "StripTable", "SuperposedSceneModel", "frame_extent"]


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

    def covers(self, y: np.ndarray) -> np.ndarray:
        """Whether each ``y`` lies in the tabulated range.

        Parameters
        ----------
        y : numpy.ndarray, shape ``(P,)``
            Lateral positions of the sensor centre, m.

        Returns
        -------
        numpy.ndarray of bool, shape ``(P,)``
        """
        return (y >= self.lo[0]) & (y <= self.hi[-1])

    def image(self, receptors: int, y: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Images per ampere of poses at ``y`` with headings ``theta``.

        Parameters
        ----------
        receptors : int
            Receptor count ``m`` of the ring.
        y : numpy.ndarray, shape ``(P,)``
            Lateral positions, m, inside the tabulated range (see :meth:`covers`).
        theta : numpy.ndarray, shape ``(P,)``
            Headings, rad.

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


class SceneLibrary:
    """Tables shared across scenes: straight frames, and cylinders by kind, built on first use.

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
        Largest distance from a cylinder's axis tabulated, m (farther: its image is dropped,
        and must be negligible there).
    clearance : float, default 1.0
        Smallest tabulated gap to an obstacle, in panel lengths (> 0; closer: direct solve).
    nodes : int, default 10
        Chebyshev nodes per interval.
    rotations : int, default 8
        Headings solved per node (``m · rotations`` samples of the heading).
    tolerance : float, default 1e-4
        Target of the trailing Chebyshev coefficients, relative to the interval's smallest
        peak-to-peak image.
    """

    def __init__(self, sensor: RingSensor, bem_settings: dict, *, scene_size: float,
                 reach: float, clearance: float = 1.0, nodes: int = 10, rotations: int = 8,
                 tolerance: float = 1e-4) -> None:
        if not isinstance(sensor, RingSensor):
            raise ParameterError("sensor", sensor, "must be a RingSensor")
        self.sensor = RingSensor(receptors=sensor.receptors, radius=sensor.radius, current=1.0)
        self.bem_settings = {**bem_settings, "electrodes": "ring",
                             "scene_size": check_positive("scene_size", scene_size)}
        self.reach = check_positive("reach", reach)
        self.clearance = check_positive("clearance", clearance)
        self.nodes, self.rotations, self.tolerance = int(nodes), int(rotations), float(tolerance)
        self._kinds: dict[tuple, DiscKind] = {}
        self._frames: dict[tuple, tuple[StripTable, object]] = {}

    @property
    def solves(self) -> int:
        """Direct poses solved for every table built so far."""
        return (sum(k.solves for k in self._kinds.values())
                + sum(t.solves for t, _ in self._frames.values()))

    @property
    def kinds(self) -> int:
        """Cylinder kinds tabulated so far."""
        return len(self._kinds)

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

    def frame(self, frame: Scene) -> tuple[StripTable, object]:
        """The strip table of a straight frame and its direct model, built on first use.

        Parameters
        ----------
        frame : Scene
            The frame alone (see :func:`frame_extent`).

        Returns
        -------
        tuple
            ``(StripTable, BemModel)``.
        """
        from ..bem import BemModel

        x0, x1, low, high = frame_extent(frame)
        key = (tuple((o.geometry.wkb, o.material, o.perfect_conductor, o.panel_size)
                     for o in frame.obstacles), frame.water, float(frame.frequency))
        if key in self._frames:
            return self._frames[key]
        model = BemModel(frame, **self.bem_settings)
        gap = self.clearance * float(self.bem_settings["panel_size"]) + self.sensor.radius
        table = _tabulate_strip(model, self.sensor, 0.5 * (x0 + x1), low + gap, high - gap,
                                self.nodes, self.rotations, self.tolerance)
        self._frames[key] = (table, model)
        return self._frames[key]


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


class SuperposedSceneModel:
    """Field model of a random field: the straight frame plus isolated cylinders.

    Build it with :meth:`from_scene`. A field model like the others (``image``,
    ``clearance``); see the module notes for what it leaves out.

    Parameters
    ----------
    scene : Scene
        The whole scene (its clearance is exact).
    sensor : RingSensor
        The ring the library was built for.
    strip : StripTable
        The frame's table.
    frame_model : BemModel
        The frame's direct model (poses the strip does not cover).
    discs : DiscTable
        The cylinders.
    kinds : list
        Their kinds (isolated direct models for poses closer than a table's inner radius).
    """

    def __init__(self, scene: Scene, sensor: RingSensor, strip: StripTable, frame_model,
                 discs: DiscTable, kinds: list) -> None:
        self._scene = scene
        self._sensor = sensor
        self._strip = strip
        self._frame_model = frame_model
        self._discs = discs
        self._kinds = kinds
        self._distance = _SignedDistance(scene)

    @classmethod
    def from_scene(cls, scene: Scene, library: SceneLibrary) -> SuperposedSceneModel:
        """The model of ``scene`` from (and adding to) a library.

        Parameters
        ----------
        scene : Scene
            A field: separate circles between straight barricades.
        library : SceneLibrary
            Shared tables (same BEM settings and scene size).

        Returns
        -------
        SuperposedSceneModel

        Raises
        ------
        ParameterError
            If the scene is not of that form, or larger than the library's ``reach`` allows.
        """
        if not isinstance(scene, Scene):
            raise ParameterError("scene", scene, "must be a Scene")
        indices = disc_obstacles(scene)
        rest = [o for i, o in enumerate(scene.obstacles) if i not in indices]
        others = [o for o in rest if isinstance(o.outline, Circle)]
        if others:
            raise ParameterError("scene", scene.name, "touching circles are not separate "
                                 "cylinders: the superposed model needs separate ones")
        frame = Scene(tuple(rest), water=scene.water, frequency=scene.frequency,
                      name=f"{scene.name}: frame")
        strip, frame_model = library.frame(frame)
        discs, kinds = library.discs(scene, indices)
        x0, x1, low, high = frame_extent(frame)
        if discs.count:
            far = float(np.max(np.hypot(*(discs.centre[:, None, :]
                                          - np.array([[x0, low], [x0, high], [x1, low],
                                                      [x1, high]])[None]).T)))
            if far > library.reach:
                raise ParameterError("library.reach", library.reach,
                                     f"must be at least {far:.3g} m for scene {scene.name!r}")
        return cls(scene, library.sensor, strip, frame_model, discs, kinds)

    @property
    def scene(self) -> Scene:
        """The scene."""
        return self._scene

    def image(self, sensor: RingSensor, poses: Pose | object) -> np.ndarray:
        """Electric image, V, shape ``(..., m)``: frame plus cylinders, each alone.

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
        strip = self._strip.covers(flat.y)
        if np.any(strip):
            out[strip] = self._strip.image(sensor.receptors, flat.y[strip], flat.theta[strip])
        if not np.all(strip):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", AccuracyWarning)
                out[~strip] = self._frame_model.image(self._sensor, flat[~strip])
        discs = self._discs
        if discs.count:
            near = np.any(np.hypot(xy[:, None, 0] - discs.centre[None, :, 0],
                                   xy[:, None, 1] - discs.centre[None, :, 1])
                          < discs.inner[None, :], axis=1)
            if np.any(~near):
                out[~near] += discs.image(self._sensor, rows[~near])
            for i in np.flatnonzero(near):
                out[i] += self._near_discs(rows[i])
        return (out * sensor.current).reshape(*pose.shape, sensor.receptors)

    def _near_discs(self, pose: np.ndarray) -> np.ndarray:
        """Cylinders' images per ampere at one pose within some table's inner radius."""
        discs = self._discs
        total = np.zeros(self._sensor.receptors)
        for d in range(discs.count):
            rel = pose - np.array([*discs.centre[d], 0.0])
            kind = self._kinds[discs.kind[d]]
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
