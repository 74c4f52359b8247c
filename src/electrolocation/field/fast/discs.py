"""Isolated circular cylinders: their images tabulated in the disc's own polar frame.

Why
---
Near an obstacle the image varies on the scale of the clearance, so a table in ``(x, y)`` needs
cells of about half the clearance along the whole boundary: around the cylinders of an obstacle
field that was most of the cost of a build. But the image of a sensor near *one* circular
cylinder depends on the pose only through the distance ``r`` of the sensor centre from the
cylinder's axis and the heading relative to the radial direction: a function of two variables,
not three. And the image of the whole scene minus the images each cylinder would give alone,

    Φ_rest = Φ_scene − Σ_d Φ_d,

is smooth up to the cylinders: what is left is the other obstacles and the interactions (the
cylinder's response to fields scattered elsewhere, and theirs to its), whose sources are far from
the sensor. Measured in ``obstacle-field`` (2 cm panels, 75 mm ring), 1 cm from a cylinder
``Φ_rest`` is 0.03 % of the image's peak-to-peak and its change over 5 mm 0.05 % of it, where
the whole image changes by 18 %.

So every circle of a scene that is a body of its own is solved once *alone*, with the same
direct solver, the same panels (a circle is panelled from angle 0 in its own frame, so the
translated panels are the same) and the same wavenumber rule (``scene_size`` of the whole scene):
the isolated images carry the same discretisation error as the cylinder's part of the scene's
images, and it cancels in ``Φ_rest``. The table here is ``g_d(r, ψ)``: the image of receptor 0
of a sensor at ``(r, 0)`` from a cylinder at the origin whose receptor 0 points at ``ψ``, as
Fourier coefficients in ``ψ`` (the rotation identity of :mod:`.build`) on piecewise Chebyshev
intervals in ``s = ln(r − a − R)``, refined until the trailing coefficients are below
``disc_tolerance`` of the smallest peak-to-peak in the interval. Cylinders with the same radius,
material, conductor flag and panel size share one table (the kind).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import warnings
from dataclasses import dataclass

import numba
import numpy as np
import shapely
import shapely.affinity

from ...errors import AccuracyWarning
from ...scene.obstacle import Circle
from ...scene.scene import Scene
from ...sensor import RingSensor
from .chebyshev import barycentric_weights, chebyshev_points

__all__ = ["DiscKind", "DiscTable", "assemble_discs", "build_discs", "disc_obstacles",
           "tabulate_kind"]


@dataclass(frozen=True)
class DiscTable:
    """Images of the scene's isolated cylinders (what the cache stores of them).

    Parameters
    ----------
    centre : numpy.ndarray, shape ``(D, 2)``
        Axis of each cylinder, m.
    kind : numpy.ndarray of int, shape ``(D,)``
        Its kind (a row of ``first``).
    inner : numpy.ndarray, shape ``(D,)``
        Smallest tabulated centre distance ``r`` of each cylinder, m.
    lo, hi : numpy.ndarray, shape ``(Q,)``
        Intervals of ``s = ln(r − a − R)`` (``a`` the radius, ``R`` the ring radius), sorted per
        kind.
    offset : numpy.ndarray, shape ``(K,)``
        ``a + R`` of each kind, m.
    first : numpy.ndarray of int, shape ``(K + 1,)``
        Intervals ``first[k] … first[k + 1] − 1`` belong to kind ``k``.
    period : numpy.ndarray, shape ``(K,)``
        ``2π / n``, ``n`` the number of panels of each kind's circle: the panelled circle is
        invariant under rotations by this angle, and its images depend on the sensor's angle
        ``α`` around it with this period (a ripple that decays within a few panel lengths).
    values : numpy.ndarray, shape ``(Q, p, A, M)``
        Fourier coefficients ``[a_0 … a_{M/2}, b_1 … b_{M/2−1}]`` of ``g`` per ampere (V/A) at
        the ``p`` Chebyshev nodes of each interval and ``A`` equally spaced angles ``α`` in one
        period.
    solves : int
        Direct poses solved (of the isolated cylinders).
    """

    centre: np.ndarray
    kind: np.ndarray
    inner: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    offset: np.ndarray
    first: np.ndarray
    period: np.ndarray
    values: np.ndarray
    solves: int

    @property
    def count(self) -> int:
        """Number of cylinders."""
        return len(self.centre)

    @property
    def nbytes(self) -> int:
        """Memory held by the arrays, bytes."""
        return int(sum(getattr(self, f.name).nbytes for f in dataclasses.fields(self)
                       if isinstance(getattr(self, f.name), np.ndarray)))

    def image(self, sensor: RingSensor, poses: np.ndarray) -> np.ndarray:
        """Sum of the isolated cylinders' images per ampere, V/A, shape ``(P, m)``.

        Parameters
        ----------
        sensor : RingSensor
            The ring the table was built for (its receptor angles are used).
        poses : numpy.ndarray, shape ``(P, 3)``
            ``(x, y, θ)`` in m, m, rad; every centre must be at least ``inner`` from every
            cylinder (the caller checks; closer poses give NaN).

        Returns
        -------
        numpy.ndarray, shape ``(P, m)``
        """
        poses = np.asarray(poses, dtype=float).reshape(-1, 3)
        out = np.zeros((len(poses), sensor.receptors))
        if not self.count or not len(poses):
            return out
        p = self.values.shape[1]
        _disc_images(poses, self.centre, self.kind, self.offset, self.first, self.period,
                     self.lo, self.hi, self.values, self.harmonics, self.rippled,
                     chebyshev_points(p), barycentric_weights(p), sensor.receptors, out)
        return out

    @property
    def harmonics(self) -> np.ndarray:
        """Per interval, how many harmonics matter (below ``10⁻⁹`` of the largest: dropped)."""
        return self._significance[0]

    @property
    def rippled(self) -> np.ndarray:
        """Per interval, whether the dependence on ``α`` exceeds ``10⁻⁹`` of the largest."""
        return self._significance[1]

    @functools.cached_property
    def _significance(self) -> tuple[np.ndarray, np.ndarray]:
        return _significant(self.values)


def _significant(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    count = values.shape[-1]
    half = count // 2
    size = np.abs(values).max(axis=(1, 2))                                 # (Q, M)
    limit = 1e-9 * size.max(axis=1, keepdims=True)
    order = np.zeros(count, dtype=np.int64)
    order[: half + 1] = np.arange(half + 1)
    order[half + 1:] = np.arange(1, half)
    big = np.where(size > limit, order[None, :], 0).max(axis=1) + 1
    spread = np.abs(values - values[:, :, :1]).max(axis=(1, 2, 3))
    return big.astype(np.int64), spread > limit[:, 0]


@numba.njit(cache=True)
def _disc_images(poses, centre, kind, offset, first, period, lo, hi, values, harmonics,
                 rippled, points, weights, m, out):
    """Sum over cylinders of the tabulated isolated images, per ampere, into out (P, m)."""
    p = points.shape[0]
    ripple = values.shape[2]
    count = values.shape[3]
    half = count // 2
    basis = np.empty(p)
    alpha_w = np.empty(ripple)
    a = np.empty(half + 1)
    b = np.empty(half + 1)
    for i in range(poses.shape[0]):
        for d in range(centre.shape[0]):
            k = kind[d]
            dx = poses[i, 0] - centre[d, 0]
            dy = poses[i, 1] - centre[d, 1]
            r = math.sqrt(dx * dx + dy * dy)
            gap = r - offset[k]
            if gap <= 0.0:
                for j in range(m):
                    out[i, j] = np.nan
                continue
            s = math.log(gap)
            start, stop = first[k], first[k + 1]
            q = start
            while q + 1 < stop and lo[q + 1] <= s:
                q += 1
            if s < lo[q] - 1e-9 or s > hi[q] + 1e-9:
                for j in range(m):
                    out[i, j] = np.nan
                continue
            u = 2.0 * (s - lo[q]) / (hi[q] - lo[q]) - 1.0
            exact = -1
            total = 0.0
            for n in range(p):
                diff = u - points[n]
                if abs(diff) < 1e-14:
                    exact = n
                    break
                basis[n] = weights[n] / diff
                total += basis[n]
            if exact >= 0:
                for n in range(p):
                    basis[n] = 0.0
                basis[exact] = 1.0
            else:
                for n in range(p):
                    basis[n] /= total
            alpha = math.atan2(dy, dx)
            if rippled[q] and ripple > 1:
                _periodic_weights((alpha / period[k]) % 1.0, alpha_w)
            else:
                alpha_w[0] = 1.0
                for j in range(1, ripple):
                    alpha_w[j] = 0.0
            used = min(harmonics[q], half + 1)
            for n in range(used):
                a[n] = 0.0
                b[n] = 0.0
            used_angles = ripple if rippled[q] else 1
            for c in range(p):
                for j in range(used_angles):
                    w = basis[c] * alpha_w[j]
                    for n in range(used):
                        a[n] += w * values[q, c, j, n]
                    for n in range(1, min(used, half)):
                        b[n] += w * values[q, c, j, half + n]
            phi0 = poses[i, 2] - alpha
            for j in range(m):
                phi = phi0 + 2.0 * math.pi * j / m
                c1, s1 = math.cos(phi), math.sin(phi)
                cn, sn = 1.0, 0.0
                value = a[0]
                for n in range(1, used):
                    cn, sn = cn * c1 - sn * s1, sn * c1 + cn * s1
                    value += a[n] * cn
                    if n < half:
                        value += b[n] * sn
                out[i, j] += value


@numba.njit(cache=True)
def _periodic_weights(x, out):
    """Trigonometric interpolation weights at ``x`` into ``out`` (``count = len(out)``).

    For ``count`` equally spaced samples of a function of period 1 (sample ``j`` at
    ``x = j/count``): the periodic sinc, ``sin(πΔ)/(count·tan(πΔ/count))`` for an even count
    and ``sin(πΔ)/(count·sin(πΔ/count))`` for an odd one, ``Δ = x·count − j``; 1 at a sample.
    """
    count = out.shape[0]
    for j in range(count):
        delta = math.pi * (x * count - j)
        h = delta / count
        if abs(math.sin(h)) < 1e-12:
            out[j] = 1.0
        elif count % 2 == 0:
            out[j] = math.sin(delta) / (count * math.tan(h))
        else:
            out[j] = math.sin(delta) / (count * math.sin(h))


def disc_obstacles(scene: Scene) -> list[int]:
    """Indices of the scene's circles that are bodies of their own (touch no other obstacle).

    Parameters
    ----------
    scene : Scene
        The scene.

    Returns
    -------
    list of int
    """
    found = []
    geometries = [o.geometry for o in scene.obstacles]
    for index, obstacle in enumerate(scene.obstacles):
        if not isinstance(obstacle.outline, Circle):
            continue
        others = [g for j, g in enumerate(geometries) if j != index]
        if others and np.any(shapely.intersects(obstacle.geometry, np.array(others))):
            continue
        found.append(index)
    return found


def _kind_key(obstacle, panel_size: float) -> tuple:
    return (round(obstacle.outline.radius, 12), obstacle.material,
            obstacle.perfect_conductor, obstacle.panel_size or panel_size)


def build_discs(scene: Scene, sensor: RingSensor, bem_settings: dict, *, clearance: float,
                bounds: tuple[float, float, float, float], nodes: int = 10,
                rotations: int = 8, ripple: int = 8, tolerance: float = 1e-4,
                bar=None) -> DiscTable:
    """Tabulate the isolated images of the scene's separate circles.

    Parameters
    ----------
    scene : Scene
        The whole scene.
    sensor : RingSensor
        Receptor count and ring radius.
    bem_settings : dict
        Keyword arguments of the direct :class:`~electrolocation.field.bem.BemModel` (the
        isolated models use the same, with the whole scene's ``scene_size``).
    clearance : float
        Smallest tabulated gap between the sensor disc and a cylinder, in panel lengths.
    bounds : tuple of float
        ``(xmin, ymin, xmax, ymax)`` of the region, m: sets the largest ``r`` tabulated.
    nodes : int, default 10
        Chebyshev nodes per interval.
    rotations : int, default 8
        Headings per node (``m · rotations`` angular samples).
    ripple : int, default 8
        Angles ``α`` per period ``2π/n`` of the panelled circle (trigonometric interpolation).
    tolerance : float, default 1e-4
        Target of the trailing-coefficient estimate relative to the interval's smallest
        peak-to-peak image.
    bar : tqdm progress bar, optional
        Updated with the poses solved.

    Returns
    -------
    DiscTable
    """
    indices = disc_obstacles(scene)
    unit = RingSensor(receptors=sensor.receptors, radius=sensor.radius, current=1.0)
    m = unit.receptors
    panel_size = float(bem_settings["panel_size"])
    corners = np.array([[bounds[0], bounds[1]], [bounds[0], bounds[3]],
                        [bounds[2], bounds[1]], [bounds[2], bounds[3]]])
    kinds: dict[tuple, int] = {}
    members: list[list[int]] = []
    kind_of = []
    for index in indices:
        key = _kind_key(scene.obstacles[index], panel_size)
        if key not in kinds:
            kinds[key] = len(members)
            members.append([])
        members[kinds[key]].append(index)
        kind_of.append(kinds[key])
    centre = np.array([scene.obstacles[i].outline.center for i in indices]).reshape(-1, 2)
    kind = np.array(kind_of, dtype=np.int64)
    settings = {**bem_settings, "scene_size": max(scene.size, 0.5)}
    made = []
    for number, group in enumerate(members):
        obstacle = scene.obstacles[group[0]]
        r_max = max(float(np.max(np.hypot(*(corners - c).T)))
                    for c in centre[kind == number]) + unit.radius
        made.append(tabulate_kind(
            obstacle, scene.water, scene.frequency, settings, unit, clearance=clearance,
            reach=r_max, panel_size=panel_size, nodes=nodes, rotations=rotations,
            ripple=ripple, tolerance=tolerance, bar=bar,
            name=f"{scene.name}: {obstacle.name or 'circle'} alone"))
    return assemble_discs(centre, kind, made, nodes=nodes, ripple=ripple,
                          samples=m * rotations)


@dataclass(frozen=True)
class DiscKind:
    """The table of one cylinder kind (radius, material, panel size), alone at the origin.

    Parameters
    ----------
    lo, hi : numpy.ndarray, shape ``(Q,)``
        Its intervals of ``s = ln(r − a − R)``.
    values : numpy.ndarray, shape ``(Q, p, A, M)``
        Fourier coefficients at the nodes (see :class:`DiscTable`), V/A.
    offset : float
        ``a + R``, m.
    period : float
        ``2π / n`` of its panelled circle, rad.
    inner : float
        Smallest tabulated centre distance, m.
    model : BemModel
        The isolated cylinder's direct model (for poses closer than ``inner``).
    solves : int
        Direct poses solved.
    """

    lo: np.ndarray
    hi: np.ndarray
    values: np.ndarray
    offset: float
    period: float
    inner: float
    model: object
    solves: int


def tabulate_kind(obstacle, water, frequency: float, settings: dict, unit: RingSensor, *,
                  clearance: float, reach: float, panel_size: float, nodes: int = 10,
                  rotations: int = 8, ripple: int = 8, tolerance: float = 1e-4, bar=None,
                  name: str | None = None) -> DiscKind:
    """Solve one circle alone (moved to the origin) and tabulate its images.

    Parameters
    ----------
    obstacle : Obstacle
        A circle.
    water : Material
        The water.
    frequency : float
        Hz.
    settings : dict
        Keyword arguments of the direct :class:`~electrolocation.field.bem.BemModel`, with
        the whole scene's ``scene_size``.
    unit : RingSensor
        The ring, with a current of 1 A.
    clearance : float
        Smallest tabulated gap, in panel lengths.
    reach : float
        Largest centre distance tabulated, m.
    panel_size : float
        The scene's panel size, m (the circle's own, if it has one, wins).
    nodes, rotations, ripple, tolerance, bar
        As :func:`build_discs`.
    name : str, optional
        Name of the one-circle scene.

    Returns
    -------
    DiscKind
    """
    from ..bem import BemModel

    radius = obstacle.outline.radius
    own_panel = obstacle.panel_size or panel_size
    cx, cy = obstacle.outline.center
    alone = dataclasses.replace(
        obstacle, geometry=shapely.affinity.translate(obstacle.geometry, -cx, -cy),
        outline=Circle((0.0, 0.0), radius))
    model = BemModel(Scene((alone,), water=water, frequency=frequency,
                           name=name or f"circle r={radius:g} m alone"), **settings)
    offset = radius + unit.radius
    gap = clearance * own_panel
    s_min = math.log(gap)
    s_max = math.log(max(reach - offset, 2.0 * gap))
    period = 2.0 * np.pi / model.panels.count
    lo, hi, values, count = _tabulate(model, unit, offset, s_min, s_max, nodes, rotations,
                                      tolerance, bar, period, ripple,
                                      reach=3.0 * period * radius)
    return DiscKind(lo=lo, hi=hi, values=values, offset=offset, period=period,
                    inner=offset + gap, model=model, solves=count)


def assemble_discs(centre: np.ndarray, kind: np.ndarray, kinds: list[DiscKind], *, nodes: int,
                   ripple: int, samples: int) -> DiscTable:
    """The :class:`DiscTable` of cylinders at ``centre`` of the given kinds.

    Parameters
    ----------
    centre : numpy.ndarray, shape ``(D, 2)``
        Axes, m.
    kind : numpy.ndarray of int, shape ``(D,)``
        Each cylinder's row of ``kinds``.
    kinds : list of DiscKind
        The kinds' tables.
    nodes, ripple, samples : int
        Table shape (for an empty table).

    Returns
    -------
    DiscTable
    """
    first = np.concatenate([[0], np.cumsum([len(k.lo) for k in kinds])]).astype(np.int64)
    return DiscTable(
        centre=centre, kind=kind,
        inner=np.array([kinds[k].inner for k in kind]) if len(kind) else np.zeros(0),
        lo=np.concatenate([k.lo for k in kinds]) if kinds else np.zeros(0),
        hi=np.concatenate([k.hi for k in kinds]) if kinds else np.zeros(0),
        offset=np.array([k.offset for k in kinds]), first=first,
        period=np.array([k.period for k in kinds]),
        values=(np.concatenate([k.values for k in kinds]) if kinds
                else np.zeros((0, nodes, ripple, samples))),
        solves=sum(k.solves for k in kinds),
    )


def _tabulate(model, unit: RingSensor, offset: float, s_min: float, s_max: float, nodes: int,
              rotations: int, tolerance: float, bar, period: float, ripple: int,
              reach: float) -> tuple:
    """Adaptive piecewise-Chebyshev table of one isolated cylinder in ``s = ln(r − a − R)``."""
    from .build import fourier_coefficients

    m = unit.receptors
    count, headings, points, inverse = sampling_plan(m, rotations, nodes)
    pending = list(zip(np.linspace(s_min, s_max, 9)[:-1], np.linspace(s_min, s_max, 9)[1:],
                       strict=True))
    done: list[tuple[float, float, np.ndarray]] = []
    solves = 0
    floor = None
    while pending:
        s = np.array([lo + (hi - lo) * 0.5 * (points + 1.0) for lo, hi in pending])  # (I, p)
        r = offset + np.exp(s.ravel())
        # sensor at angle α_j around the cylinder, relative headings ψ = 2πi/M (θ = α + ψ);
        # beyond ``reach`` the ripple in α (≈ exp(−2π d/h)) is below 10⁻⁸: one angle, repeated
        near = np.repeat(np.array([lo < math.log(reach) for lo, _ in pending]), nodes)
        alpha = period * np.arange(ripple) / ripple
        rr, aa, hh = np.meshgrid(r, alpha, headings, indexing="ij")
        need = np.broadcast_to(near[:, None, None] | (np.arange(ripple) == 0)[None, :, None],
                               rr.shape)
        poses = np.column_stack([(rr * np.cos(aa))[need], (rr * np.sin(aa))[need],
                                 (aa + hh)[need]])
        images = np.empty((*rr.shape, m))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", AccuracyWarning)
            images[need] = model.image(unit, poses)
        far = ~near
        images[far] = images[far][:, :1]
        solves += len(poses)
        if bar is not None:
            bar.update(len(poses))
        samples = images.transpose(0, 1, 3, 2).reshape(
            len(r), ripple, count)
        coefficients = fourier_coefficients(samples).reshape(len(pending), nodes, ripple, count)
        scale = np.ptp(samples, axis=2).min(axis=1).reshape(len(pending), nodes).min(axis=1)
        if floor is None:
            floor = 1e-6 * float(np.ptp(samples, axis=2).max())
        chebyshev = np.einsum("ni,cijh->cnjh", inverse, coefficients)
        tail = (np.abs(chebyshev[:, -1]) + np.abs(chebyshev[:, -2])).sum(axis=-1).max(axis=-1)
        pending = split_intervals(pending, tail > tolerance * np.maximum(scale, floor),
                                  coefficients, done, narrowest=1e-3)
    lo, hi, values = finished_intervals(done)
    return lo, hi, values, solves


def sampling_plan(receptors: int, rotations: int, nodes: int) -> tuple:
    """What an adaptive table samples: headings, Chebyshev nodes and their inverse transform.

    Parameters
    ----------
    receptors : int
        Receptor count ``m``.
    rotations : int
        Headings solved per node; ``m · rotations`` samples of the heading (rotation identity).
    nodes : int
        Chebyshev nodes per interval.

    Returns
    -------
    tuple
        ``(M, headings (rotations,), points (nodes,), inverse (nodes, nodes))``: the sample
        count, the headings solved (rad), the nodes on ``[−1, 1]``, and the matrix from values
        at the nodes to Chebyshev coefficients.
    """
    count = receptors * rotations
    headings = 2.0 * np.pi * np.arange(rotations) / count
    points = chebyshev_points(nodes)
    vandermonde = np.cos(np.arange(nodes)[None, :] * np.arccos(np.clip(points, -1, 1))[:, None])
    return count, headings, points, np.linalg.inv(vandermonde)


def split_intervals(pending: list, coarse: np.ndarray, coefficients: np.ndarray, done: list, *,
                    narrowest: float) -> list:
    """One round of interval refinement: halve the coarse intervals, keep the others.

    Parameters
    ----------
    pending : list of (float, float)
        The intervals of this round.
    coarse : numpy.ndarray of bool, shape ``(len(pending),)``
        Whose trailing coefficients are above the target.
    coefficients : numpy.ndarray
        Values at the nodes, one row per pending interval (what a finished interval keeps).
    done : list
        Finished ``(lo, hi, values)`` are appended to it.
    narrowest : float
        Intervals this narrow are finished whatever their tail.

    Returns
    -------
    list of (float, float)
        The next round's intervals.
    """
    following = []
    for i, (lo, hi) in enumerate(pending):
        if coarse[i] and hi - lo > narrowest:
            middle = 0.5 * (lo + hi)
            following += [(lo, middle), (middle, hi)]
        else:
            done.append((lo, hi, coefficients[i]))
    return following


def finished_intervals(done: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Finished ``(lo, hi, values)`` sorted by ``lo``, as three arrays.

    Parameters
    ----------
    done : list
        What :func:`split_intervals` appended.

    Returns
    -------
    tuple of numpy.ndarray
        ``lo``, ``hi`` (shape ``(Q,)``) and the values (``(Q, …)``).
    """
    done = sorted(done, key=lambda item: item[0])
    return (np.array([d[0] for d in done]), np.array([d[1] for d in done]),
            np.array([d[2] for d in done]))
