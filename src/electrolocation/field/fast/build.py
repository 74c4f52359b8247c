"""Building the table of a fast scene model from batched boundary-element solves.

What is tabulated
-----------------
For the ring sensor, receptor ``k`` of a sensor at ``(x, y, θ)`` sits at the absolute angle
``φ = θ + γ_k`` and sees the source at the centre and the other receptors at ``φ + γ_l``: the set
of receptor angles is the same for every receptor, because the ``γ_l = 2πl/m`` are equally
spaced. So the image is exactly ``Φ_k(x, y, θ) = g(x, y, θ + γ_k)`` with one scalar function
``g(x, y, φ)``: the image of receptor 0 of a sensor whose receptor 0 points at ``φ``. No
``(R/d)^m`` truncation enters: the electrode layout is invariant under rotations by ``2π/m``, and
those are all that is used. One BEM solve at ``(x, y, θ)`` gives ``g`` at the ``m`` angles
``θ + γ_k``; ``K`` solves at ``θ = 2πj/(mK)`` give it at ``M = mK`` equally spaced angles, i.e.
its Fourier series up to harmonic ``M/2``.

Where it is tabulated
---------------------
The region (the scene's bounds, widened by a margin) is tiled by cells, each with ``p × p``
Chebyshev nodes (:mod:`.chebyshev`). A cell is tabulated only where every point in it leaves the
sensor disc at least ``node_clearance`` from every obstacle (an exact shapely distance of the
cell's rectangle), so the interpolant never reaches the singularity of ``g`` where a receptor
touches a boundary. Cells that straddle that limit are halved down to ``min_cell`` and left
unresolved there (the model falls back to the direct solve). Tabulated cells are halved across x
or y, whichever the trailing Chebyshev coefficients of their node values name, until the
estimated error is below ``tolerance`` times the smallest peak-to-peak image at the cell's nodes.
Each round of refinement is one batch of BEM solves over all new nodes.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass

import numpy as np
import shapely

from ..._validation import check_int_at_least, check_nonnegative, check_positive
from ...errors import AccuracyWarning, ParameterError
from ...sensor import RingSensor
from .chebyshev import chebyshev_points, trailing_coefficients
from .discs import DiscTable, build_discs, disc_obstacles
from .tree import UNRESOLVED, CellTree

__all__ = ["FastSettings", "Table", "build_table"]


@dataclass(frozen=True)
class FastSettings:
    """How finely a fast scene model is tabulated.

    Parameters
    ----------
    nodes : int, default 7
        Chebyshev points per axis and cell ``p`` (polynomial degree ``p − 1``).
    rotations : int, default 2
        Headings ``K`` solved per node: ``g`` is known at ``M = mK`` angles, harmonics up to
        ``M/2``.
    tolerance : float, default 1e-2
        Target of the estimated interpolation error (trailing Chebyshev coefficients: an
        estimate, not a bound; measured errors were mostly several times smaller) relative to the
        smallest peak-to-peak image at a cell's nodes. A cell whose estimate still exceeds this
        at ``min_cell``, or whose angular series is too short (the two highest harmonics above
        this), is left to the direct solve.
    node_clearance : float, default 1.3
        Smallest clearance of the sensor disc from an obstacle at any tabulated point, in panel
        lengths of that obstacle (its own ``panel_size`` or the solver's). Closer, the direct
        model's images carry a panel-scale ripple along the boundary (about ``exp(−2π d/h)``:
        measured 1.9 % of the peak-to-peak at one panel on the ``field-*`` barricades), which a
        smooth table does not follow; at 1.3 panels it is about 0.3 %. At 1.0 a pose of the
        ``single-plate`` window of ``docs/solver.md`` was off by 2.6 %; at 1.3, 0.17 % at most.
        Poses closer are solved directly.
    min_cell : float, optional
        Cells are not halved below this size (m); default the panel size.
    max_cell : float, default 0.4
        Largest (root) cell, m.
    margin : float, default 0.15
        The region is the scene's bounds widened by this much on every side, m.
    batch : int, default 512
        Poses per call of the direct solver while building (memory of its right-hand sides).
    discs : bool, default True
        Split off the scene's separate circles (:mod:`.discs`): their isolated images are
        tabulated in polar coordinates, the rest of the image is tabulated on collars around
        them (polar cells) and on the rectangular tree elsewhere.
    collar : float, default 0.1
        Largest radial width of a collar, m (narrower where another obstacle is closer).
    disc_rotations, disc_ripple, disc_nodes : int, default 8, 8, 10
        Headings per node, angles around the circle per panel period, and Chebyshev nodes per
        radial interval of the isolated cylinders' tables.
    disc_tolerance : float, default 1e-4
        Target error of those tables, relative to their smallest peak-to-peak image.
    """

    nodes: int = 7
    rotations: int = 2
    tolerance: float = 1e-2
    node_clearance: float = 1.3
    min_cell: float | None = None
    max_cell: float = 0.4
    margin: float = 0.15
    batch: int = 512
    discs: bool = True
    collar: float = 0.1
    disc_rotations: int = 8
    disc_ripple: int = 8
    disc_nodes: int = 10
    disc_tolerance: float = 1e-4

    def __post_init__(self) -> None:
        object.__setattr__(self, "nodes", check_int_at_least("nodes", self.nodes, 3))
        object.__setattr__(self, "rotations", check_int_at_least("rotations", self.rotations, 1))
        object.__setattr__(self, "tolerance", check_positive("tolerance", self.tolerance))
        object.__setattr__(self, "node_clearance",
                           check_positive("node_clearance", self.node_clearance))
        if self.min_cell is not None:
            object.__setattr__(self, "min_cell", check_positive("min_cell", self.min_cell))
        object.__setattr__(self, "max_cell", check_positive("max_cell", self.max_cell))
        object.__setattr__(self, "margin", check_nonnegative("margin", self.margin))
        object.__setattr__(self, "batch", check_int_at_least("batch", self.batch, 1))
        object.__setattr__(self, "discs", bool(self.discs))
        object.__setattr__(self, "collar", check_nonnegative("collar", self.collar))
        for name, least in (("disc_rotations", 1), ("disc_ripple", 1), ("disc_nodes", 3)):
            object.__setattr__(self, name, check_int_at_least(name, getattr(self, name), least))
        object.__setattr__(self, "disc_tolerance",
                           check_positive("disc_tolerance", self.disc_tolerance))



@dataclass(frozen=True)
class Table:
    """The arrays of a built model (what the cache stores).

    Parameters
    ----------
    tree : CellTree
        The cells.
    leaf_lo, leaf_hi : numpy.ndarray, shape ``(L, 2)``
        Corners of the tabulated leaves, m.
    leaf_nodes : numpy.ndarray, shape ``(L, p, p)``
        Row of ``node_values`` of each Chebyshev node ``[leaf, x node, y node]``.
    leaf_error : numpy.ndarray, shape ``(L,)``
        Estimated interpolation error of each leaf relative to its smallest peak-to-peak image
        (positional and angular estimates, the larger).
    node_values : numpy.ndarray, shape ``(N, M)``
        Fourier coefficients of ``g`` per ampere of source current (V/A):
        ``[a_0 … a_{M/2}, b_1 … b_{M/2−1}]`` of ``g(φ) = Σ a_n cos nφ + b_n sin nφ``.
    node_positions : numpy.ndarray, shape ``(N, 2)``
        Where the nodes are, m.
    solves : int
        Number of direct poses solved to build it (of the whole scene).
    discs : DiscTable, optional
        The isolated cylinders whose images are added to the tabulated rest.
    collars : tuple of CellTree
        Trees of the collars, in coordinates ``(α, r)`` about ``collar_centre``.
    collar_centre : numpy.ndarray, shape ``(C, 2)``
        Centres of the collars, m.
    collar_inner, collar_outer : numpy.ndarray, shape ``(C,)``
        Radii between which each collar serves poses, m.

    Leaves of the rectangular tree have ``leaf_lo``/``leaf_hi`` in ``(x, y)``; leaves of a
    collar in its ``(α, r)``.
    """

    tree: CellTree
    leaf_lo: np.ndarray
    leaf_hi: np.ndarray
    leaf_nodes: np.ndarray
    leaf_error: np.ndarray
    node_values: np.ndarray
    node_positions: np.ndarray
    solves: int
    discs: DiscTable | None = None
    collars: tuple = ()
    collar_centre: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    collar_inner: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))
    collar_outer: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    @property
    def harmonics(self) -> int:
        """Number of stored angular samples ``M`` (``M/2`` the highest harmonic)."""
        return int(self.node_values.shape[1])

    @property
    def nbytes(self) -> int:
        """Memory held by the arrays, bytes."""
        arrays = [self.leaf_lo, self.leaf_hi, self.leaf_nodes, self.leaf_error, self.node_values,
                  self.node_positions, self.collar_centre, self.collar_inner, self.collar_outer]
        for tree in (self.tree, *self.collars):
            arrays += [tree.roots, tree.axis, tree.split, tree.children, tree.leaf]
        return int(sum(a.nbytes for a in arrays)) + (self.discs.nbytes if self.discs else 0)


def fourier_coefficients(samples: np.ndarray) -> np.ndarray:
    """Real Fourier coefficients of equally spaced periodic samples.

    Parameters
    ----------
    samples : numpy.ndarray, shape ``(..., M)``
        ``g(2πi/M)`` for ``i = 0 … M−1`` (``M`` even).

    Returns
    -------
    numpy.ndarray, shape ``(..., M)``
        ``[a_0 … a_{M/2}, b_1 … b_{M/2−1}]``, same units as ``samples``, such that the
        trigonometric interpolant is ``Σ a_n cos nφ + b_n sin nφ``.
    """
    count = samples.shape[-1]
    if count % 2:
        raise ParameterError("samples", samples.shape, "need an even number of angles")
    spectrum = np.fft.rfft(samples, axis=-1) / count
    a = 2.0 * spectrum.real
    a[..., 0] *= 0.5
    a[..., -1] *= 0.5
    b = -2.0 * spectrum.imag[..., 1:-1]
    return np.concatenate([a, b], axis=-1)


@dataclass(frozen=True)
class _Chart:
    """Coordinates of one tree: ``(x, y)`` (``centre`` None) or ``(α, r)`` about ``centre``."""

    centre: tuple[float, float] | None = None
    inner: float = 0.0
    outer: float = 0.0
    own: int = -1

    def to_xy(self, uv: np.ndarray) -> np.ndarray:
        if self.centre is None:
            return uv
        return np.column_stack([self.centre[0] + uv[:, 1] * np.cos(uv[:, 0]),
                                self.centre[1] + uv[:, 1] * np.sin(uv[:, 0])])

    def polygons(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        if self.centre is None:
            return shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
        t = np.linspace(0.0, 1.0, 17)
        out = []
        for a, b in zip(lo, hi, strict=True):
            angle = a[0] + (b[0] - a[0]) * t
            ring = np.concatenate([
                np.column_stack([angle, np.full_like(t, a[1])]),
                np.column_stack([angle[::-1], np.full_like(t, b[1])])])
            out.append(shapely.Polygon(self.to_xy(ring)))
        return np.array(out, dtype=object)

    def metres(self, extent: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Extents of cells in metres (arc length at the outer radius for α)."""
        if self.centre is None:
            return extent
        return np.column_stack([extent[:, 0] * hi[:, 1], extent[:, 1]])


class _Builder:
    """Mutable state of one build (kept local to :func:`build_table`)."""

    def __init__(self, bem, sensor: RingSensor, settings: FastSettings, panel_size: float,
                 progress: bool, baseline=None) -> None:
        self.bem = bem
        self.baseline = baseline
        self.unit = RingSensor(receptors=sensor.receptors, radius=sensor.radius, current=1.0)
        self.settings = settings
        self.progress = progress
        self.min_cell = panel_size if settings.min_cell is None else settings.min_cell
        self.clearance = settings.node_clearance * np.array(
            [panel_size if o.panel_size is None else o.panel_size for o in bem.scene.obstacles])
        self.keys: dict[tuple[int, int], int] = {}
        self.values: list[np.ndarray] = []
        self.positions: list[np.ndarray] = []
        self.scale: list[np.ndarray] = []
        self.angular: list[np.ndarray] = []
        self.leaves: list[tuple[np.ndarray, np.ndarray, np.ndarray, float]] = []
        self.solves = 0
        self.points = chebyshev_points(settings.nodes)
        self.geometries = np.array([o.geometry for o in bem.scene.obstacles], dtype=object)
        self.collars: list[_Chart] = []
        self._blocked = None
        self.bar = None
        self._reset_tree()

    def _reset_tree(self) -> None:
        self.axis: list[int] = []
        self.split: list[float] = []
        self.children: list[list[int]] = []
        self.leaf: list[int] = []

    def new_cell(self) -> int:
        self.axis.append(-1)
        self.split.append(0.0)
        self.children.append([-1, -1])
        self.leaf.append(UNRESOLVED)
        return len(self.axis) - 1

    def halve(self, index: int, lo: np.ndarray, hi: np.ndarray, axis: int) -> list:
        middle = 0.5 * (lo[axis] + hi[axis])
        first, second = self.new_cell(), self.new_cell()
        self.axis[index], self.split[index] = axis, middle
        self.children[index] = [first, second]
        upper_lo, lower_hi = lo.copy(), hi.copy()
        upper_lo[axis] = middle
        lower_hi[axis] = middle
        return [(first, lo, lower_hi), (second, upper_lo, hi)]

    def classify(self, chart: _Chart, lo: np.ndarray,
                 hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per cell: fully tabulable, and not to be tabulated.

        Tabulable: the exact minimum clearance is at least the limit. Not to be tabulated: some
        obstacle is too close everywhere in it, or (on the rectangular tree) a collar holds it.
        """
        radius = self.unit.radius
        if not len(self.geometries):
            full = np.ones(len(lo), dtype=bool)
            return full, ~full
        cells = chart.polygons(lo, hi)
        gap = shapely.distance(cells[:, None], self.geometries[None, :]) - radius
        if chart.own >= 0:
            gap[:, chart.own] = np.inf  # r ≥ inner keeps the clearance from its own cylinder
        full = np.all(gap >= self.clearance[None, :], axis=1)
        centre = shapely.centroid(cells)
        half = shapely.hausdorff_distance(centre, cells)  # ≥ the farthest point of the cell
        upper = shapely.distance(centre[:, None], self.geometries[None, :]) + half[:, None]
        if chart.own >= 0:
            upper[:, chart.own] = np.inf
        hopeless = np.any(upper - radius < self.clearance[None, :], axis=1)
        if chart.centre is None and self.collars:
            # nothing to tabulate where every point is served by a collar or too close to an
            # obstacle (the thin lens between a collar and a nearby wall, say)
            hopeless |= shapely.covered_by(cells, self.blocked())
        return full & ~hopeless, hopeless

    def blocked(self):
        """The collars' disks and every obstacle's zone closer than its clearance limit."""
        if self._blocked is None:
            radius = self.unit.radius
            zones = [shapely.buffer(g, radius + c, quad_segs=32)
                     for g, c in zip(self.geometries, self.clearance, strict=True)]
            # polygons of the disks drawn inside the true circles: never claims a point the
            # collar does not serve
            disks = [shapely.Point(*collar.centre).buffer(collar.outer * np.cos(np.pi / 256),
                                                          quad_segs=64)
                     for collar in self.collars]
            self._blocked = shapely.union_all(zones + disks)
            shapely.prepare(self._blocked)
        return self._blocked

    def separating_axes(self, chart: _Chart, lo: np.ndarray, hi: np.ndarray,
                        metres: np.ndarray) -> np.ndarray:
        """The axis to halve each cell that straddles the clearance limit across (−1: none).

        The halving whose two halves leave the most area decided (tabulable or not to be
        tabulated): across a straight wall that is the cut parallel to it, so cells along walls
        become strips instead of squares of ``min_cell`` (each of which costs a full set of
        nodes). Ties go to the longer side. A cut parallel to the limit is allowed down to a
        quarter of ``min_cell``: such strips are few.
        """
        count = len(lo)
        score = np.full((count, 2), -1.0)
        middle = 0.5 * (lo + hi)
        for axis in (0, 1):
            upper_lo, lower_hi = lo.copy(), hi.copy()
            upper_lo[:, axis] = middle[:, axis]
            lower_hi[:, axis] = middle[:, axis]
            full_a, hopeless_a = self.classify(chart, lo, lower_hi)
            full_b, hopeless_b = self.classify(chart, upper_lo, hi)
            decided = (full_a | hopeless_a).astype(float) + (full_b | hopeless_b)
            score[:, axis] = decided + 1e-3 * (metres[:, axis] >= metres[:, 1 - axis])
        axes = score.argmax(axis=1)
        limit = np.where(score.max(axis=1) >= 1.0, 0.25, 1.0) * self.min_cell * (1 + 1e-9)
        chosen = metres[np.arange(count), axes]
        fallback = 1 - axes
        axes = np.where(chosen > limit, axes,
                        np.where(metres[np.arange(count), fallback] > self.min_cell * (1 + 1e-9),
                                 fallback, -1))
        return axes

    def node_rows(self, chart: _Chart, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Rows of the nodes of cells ``(C, p, p)``, solving the new ones in one batch."""
        p = self.settings.nodes
        u = 0.5 * (self.points + 1.0)
        x = lo[:, 0, None] + (hi[:, 0] - lo[:, 0])[:, None] * u[None, :]
        y = lo[:, 1, None] + (hi[:, 1] - lo[:, 1])[:, None] * u[None, :]
        uv = np.stack(np.broadcast_arrays(x[:, :, None], y[:, None, :]), axis=-1)
        flat = chart.to_xy(uv.reshape(-1, 2))
        keys = np.round(flat / 1e-9).astype(np.int64)
        rows = np.empty(len(flat), dtype=np.int64)
        new_points = []
        pending: dict[tuple[int, int], int] = {}
        for i, key in enumerate(map(tuple, keys.tolist())):
            row = self.keys.get(key)
            if row is None:
                row = pending.get(key)
                if row is None:
                    row = len(self.values) + len(new_points)
                    pending[key] = row
                    new_points.append(flat[i])
            rows[i] = row
        if new_points:
            self.solve(np.array(new_points))
            self.keys.update(pending)
        return rows.reshape(len(lo), p, p)

    def direct(self, poses: np.ndarray) -> np.ndarray:
        """Images per ampere of poses ``(P, 3)`` from the direct model, in batches."""
        images = np.empty((len(poses), self.unit.receptors))
        for first in range(0, len(poses), self.settings.batch):
            part = slice(first, first + self.settings.batch)
            with warnings.catch_warnings():
                # the fast model is compared with exactly the direct model, warnings and all
                warnings.simplefilter("ignore", AccuracyWarning)
                images[part] = self.bem.image(self.unit, poses[part])
            if self.bar is not None:
                self.bar.update(len(poses[part]))
        self.solves += len(poses)
        if self.baseline is not None:
            return images, images - self.baseline(self.unit, poses)
        return images, images

    def solve(self, points: np.ndarray) -> None:
        """Tabulate new nodes, one heading first.

        The other headings are solved only where the ``m`` angles of one solve leave more than
        a quarter of the tolerance in their two highest harmonics.
        """
        rotations = self.settings.rotations
        m = self.unit.receptors
        count = m * rotations
        half = count // 2
        headings = 2.0 * np.pi * np.arange(rotations) / count
        first_full, first_rest = self.direct(np.column_stack([points, np.zeros(len(points))]))
        coarse = fourier_coefficients(first_rest)                    # harmonics ≤ m/2
        scale = first_full.max(axis=1) - first_full.min(axis=1)
        tail = np.abs(coarse[:, m // 2]) + np.abs(coarse[:, m // 2 - 1]) + np.abs(coarse[:, -1])
        coefficients = np.zeros((len(points), count))
        coefficients[:, : m // 2 + 1] = coarse[:, : m // 2 + 1]
        coefficients[:, half + 1: half + m // 2] = coarse[:, m // 2 + 1:]
        more = np.flatnonzero(tail > 0.25 * self.settings.tolerance * np.maximum(scale, 1e-300))
        if rotations > 1 and more.size:
            poses = np.column_stack([np.repeat(points[more], rotations - 1, axis=0),
                                     np.tile(headings[1:], more.size)])
            full, rest = self.direct(poses)
            # sample i = k·K + j is receptor k of heading j: the angle 2π(j + kK)/M
            samples_full = np.concatenate([first_full[more, None, :],
                                           full.reshape(more.size, rotations - 1, m)], axis=1)
            samples_rest = np.concatenate([first_rest[more, None, :],
                                           rest.reshape(more.size, rotations - 1, m)], axis=1)
            samples_full = samples_full.transpose(0, 2, 1).reshape(more.size, count)
            samples_rest = samples_rest.transpose(0, 2, 1).reshape(more.size, count)
            coefficients[more] = fourier_coefficients(samples_rest)
            scale[more] = samples_full.max(axis=1) - samples_full.min(axis=1)
            fine = np.abs(coefficients[more, half]) + np.abs(coefficients[more, half - 1])
            if half > 1:
                fine = fine + np.abs(coefficients[more, -1])
            tail[more] = fine
        self.values.extend(coefficients)
        self.positions.extend(points)
        self.scale.extend(scale)
        self.angular.extend(tail)

    def grow(self, chart: _Chart, origin: np.ndarray, root_size: np.ndarray,
             shape: np.ndarray) -> CellTree:
        """Grow the tree of one chart from its grid of root cells."""
        self._reset_tree()
        roots, pending = [], []
        for i in range(shape[0]):
            for j in range(shape[1]):
                index = self.new_cell()
                roots.append(index)
                lo = origin + root_size * [i, j]
                pending.append((index, lo, lo + root_size))
        while pending:
            pending = self.round(chart, pending)
        return CellTree(
            origin=np.asarray(origin, dtype=float), root_size=np.asarray(root_size, dtype=float),
            root_shape=np.asarray(shape, dtype=np.int64), roots=np.array(roots, dtype=np.int64),
            axis=np.array(self.axis, dtype=np.int8), split=np.array(self.split),
            children=np.array(self.children, dtype=np.int64),
            leaf=np.array(self.leaf, dtype=np.int64),
        )

    def plan_collars(self, discs: DiscTable, indices: list[int],
                     bounds: tuple[float, float, float, float]) -> None:
        """Plan one collar per isolated cylinder near the region, as wide as others allow."""
        radius = self.unit.radius
        region = shapely.box(*bounds)
        for d, index in enumerate(indices):
            if shapely.distance(region, shapely.Point(*discs.centre[d])) >= (
                    float(discs.inner[d]) + self.settings.collar):
                continue
            centre = shapely.Point(*discs.centre[d])
            others = [j for j in range(len(self.geometries)) if j != index]
            room = np.inf
            if others:
                room = float(np.min(shapely.distance(centre, self.geometries[others])
                                    - radius - self.clearance[others]))
            outer = min(float(discs.inner[d]) + self.settings.collar, room)
            if outer - float(discs.inner[d]) >= 2.0 * self.min_cell:
                self.collars.append(_Chart(tuple(discs.centre[d]), float(discs.inner[d]),
                                           outer, index))

    def run(self, bounds: tuple[float, float, float, float],
            discs: DiscTable | None = None, indices: list[int] | None = None) -> Table:
        settings = self.settings
        xmin, ymin, xmax, ymax = bounds
        if discs is not None and discs.count:
            self.plan_collars(discs, indices, bounds)
        if self.progress:
            from tqdm.auto import tqdm

            self.bar = tqdm(desc=f"fast model of {self.bem.scene.name!r}", unit="pose",
                            leave=False)
        try:
            collars = []
            for collar in self.collars:
                sectors = max(4, int(np.ceil(2.0 * np.pi * collar.outer / settings.max_cell)))
                collars.append(self.grow(
                    collar, np.array([-np.pi, collar.inner]),
                    np.array([2.0 * np.pi / sectors, collar.outer - collar.inner]),
                    np.array([sectors, 1])))
            size = np.array([xmax - xmin, ymax - ymin])
            shape = np.maximum(1, np.ceil(size / settings.max_cell - 1e-9)).astype(np.int64)
            tree = self.grow(_Chart(), np.array([xmin, ymin]), size / shape, shape)
        finally:
            if self.bar is not None:
                self.bar.close()
        p, count = settings.nodes, self.unit.receptors * settings.rotations
        if self.leaves:
            leaf_lo, leaf_hi, leaf_nodes, leaf_error = (np.array(v) for v in zip(*self.leaves,
                                                                                 strict=True))
        else:
            leaf_lo = leaf_hi = np.zeros((0, 2))
            leaf_nodes, leaf_error = np.zeros((0, p, p), dtype=np.int64), np.zeros(0)
        values = np.array(self.values) if self.values else np.zeros((0, count))
        positions = np.array(self.positions) if self.positions else np.zeros((0, 2))
        return Table(tree, leaf_lo, leaf_hi, leaf_nodes.astype(np.int32), leaf_error, values,
                     positions, self.solves, discs=discs, collars=tuple(collars),
                     collar_centre=np.array([c.centre for c in self.collars]).reshape(-1, 2),
                     collar_inner=np.array([c.inner for c in self.collars]),
                     collar_outer=np.array([c.outer for c in self.collars]))

    def round(self, chart: _Chart, pending: list) -> list:
        index = np.array([c[0] for c in pending])
        lo = np.array([c[1] for c in pending])
        hi = np.array([c[2] for c in pending])
        full, hopeless = self.classify(chart, lo, hi)
        extent = hi - lo
        metres = chart.metres(extent, hi)
        following = []
        mixed = np.flatnonzero(~full & ~hopeless)
        if mixed.size:
            axes = self.separating_axes(chart, lo[mixed], hi[mixed], metres[mixed])
            for c, axis in zip(mixed, axes, strict=True):
                if axis >= 0:
                    following += self.halve(int(index[c]), lo[c], hi[c], int(axis))
        tabulate = np.flatnonzero(full)
        if not tabulate.size:
            return following
        rows = self.node_rows(chart, lo[tabulate], hi[tabulate])
        values = np.array(self.values)[rows]  # (C, p, p, M)
        floor = 1e-9 * max(float(np.max(self.scale)), 1e-300)
        node_scale = np.maximum(np.array(self.scale)[rows].reshape(len(tabulate), -1), floor)
        scale = node_scale.min(axis=1)
        # the angular series' error at a node, relative to that node's own peak-to-peak
        angular = (np.array(self.angular)[rows].reshape(len(tabulate), -1)
                   / node_scale).max(axis=1)
        along_x, along_y = trailing_coefficients(values)
        tolerance = self.settings.tolerance
        for n, c in enumerate(tabulate):
            error = np.array([along_x[n], along_y[n]]) / scale[n]
            order = np.argsort(-error)
            cut = next((int(a) for a in order if error[a] > tolerance
                        and metres[c, a] > self.min_cell * (1 + 1e-9)), None)
            if cut is not None:
                following += self.halve(int(index[c]), lo[c], hi[c], cut)
                continue
            estimate = max(float(error.max()), float(angular[n]))
            if estimate > tolerance:
                # cannot be refined further (or the angular series is too short there, which
                # halving does not cure): left to the direct solve
                continue
            self.leaf[int(index[c])] = len(self.leaves)
            self.leaves.append((lo[c], hi[c], rows[n], estimate))
        return following


def build_table(bem, sensor: RingSensor, settings: FastSettings, *, panel_size: float,
                bounds: tuple[float, float, float, float] | None = None,
                progress: bool = False, bem_settings: dict | None = None) -> Table:
    """Tabulate ``g`` for a scene (see the module docstring).

    Parameters
    ----------
    bem : BemModel
        The direct model whose images are tabulated (ring electrodes).
    sensor : RingSensor
        Receptor count and ring radius (the current does not matter: values are per ampere).
    settings : FastSettings
        Resolution.
    panel_size : float
        The direct model's panel size, m (obstacles may set their own).
    bounds : tuple of float, optional
        ``(xmin, ymin, xmax, ymax)`` of the region in metres; default the scene's bounds
        widened by ``settings.margin``.
    progress : bool, default False
        Show a progress bar (poses solved).
    bem_settings : dict, optional
        Keyword arguments that reproduce ``bem``: needed to solve the isolated cylinders
        (``settings.discs``); without them the scene is tabulated as a whole.

    Returns
    -------
    Table
    """
    if bem.electrodes != "ring":
        raise ParameterError("electrodes", bem.electrodes,
                             "the fast scene model tabulates the ring sensor only")
    if bounds is None:
        xmin, ymin, xmax, ymax = bem.scene.bounds
        margin = settings.margin
        bounds = (xmin - margin, ymin - margin, xmax + margin, ymax + margin)
    xmin, ymin, xmax, ymax = (float(v) for v in bounds)
    if not (math.isfinite(xmin + ymin + xmax + ymax) and xmax > xmin and ymax > ymin):
        raise ParameterError("bounds", bounds, "must be finite with xmax > xmin, ymax > ymin")
    panel_size = check_positive("panel_size", panel_size)
    bounds = (xmin, ymin, xmax, ymax)
    discs = indices = baseline = None
    if settings.discs and bem_settings is not None:
        indices = disc_obstacles(bem.scene)
        if indices:
            discs = build_discs(bem.scene, sensor, bem_settings,
                                clearance=settings.node_clearance, bounds=bounds,
                                nodes=settings.disc_nodes, rotations=settings.disc_rotations,
                                ripple=settings.disc_ripple, tolerance=settings.disc_tolerance)
            baseline = discs.image
    builder = _Builder(bem, sensor, settings, panel_size, progress, baseline=baseline)
    return builder.run(bounds, discs, indices)
