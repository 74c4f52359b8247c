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

import math
import warnings
from dataclasses import dataclass

import numpy as np
import shapely

from ..._validation import check_int_at_least, check_nonnegative, check_positive
from ...errors import AccuracyWarning, ParameterError
from ...sensor import RingSensor
from .chebyshev import chebyshev_points, trailing_coefficients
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
    node_clearance : float, default 0.5
        Smallest clearance of the sensor disc from an obstacle at any tabulated point, in panel
        lengths of that obstacle (its own ``panel_size`` or the solver's).
    min_cell : float, optional
        Cells are not halved below this size (m); default the panel size.
    max_cell : float, default 0.4
        Largest (root) cell, m.
    margin : float, default 0.15
        The region is the scene's bounds widened by this much on every side, m.
    batch : int, default 128
        Poses per call of the direct solver while building (memory of its right-hand sides).
    """

    nodes: int = 7
    rotations: int = 2
    tolerance: float = 1e-2
    node_clearance: float = 0.5
    min_cell: float | None = None
    max_cell: float = 0.4
    margin: float = 0.15
    batch: int = 128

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
        Number of direct poses solved to build it.
    """

    tree: CellTree
    leaf_lo: np.ndarray
    leaf_hi: np.ndarray
    leaf_nodes: np.ndarray
    leaf_error: np.ndarray
    node_values: np.ndarray
    node_positions: np.ndarray
    solves: int

    @property
    def harmonics(self) -> int:
        """Number of stored angular samples ``M`` (``M/2`` the highest harmonic)."""
        return int(self.node_values.shape[1])

    @property
    def nbytes(self) -> int:
        """Memory held by the arrays, bytes."""
        arrays = [self.leaf_lo, self.leaf_hi, self.leaf_nodes, self.leaf_error, self.node_values,
                  self.node_positions, self.tree.roots, self.tree.axis, self.tree.split,
                  self.tree.children, self.tree.leaf]
        return int(sum(a.nbytes for a in arrays))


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


class _Builder:
    """Mutable state of one build (kept local to :func:`build_table`)."""

    def __init__(self, bem, sensor: RingSensor, settings: FastSettings, panel_size: float,
                 progress: bool) -> None:
        self.bem = bem
        self.unit = RingSensor(receptors=sensor.receptors, radius=sensor.radius, current=1.0)
        self.settings = settings
        self.progress = progress
        self.min_cell = panel_size if settings.min_cell is None else settings.min_cell
        self.clearance = settings.node_clearance * np.array(
            [panel_size if o.panel_size is None else o.panel_size for o in bem.scene.obstacles])
        self.axis: list[int] = []
        self.split: list[float] = []
        self.children: list[list[int]] = []
        self.leaf: list[int] = []
        self.keys: dict[tuple[int, int], int] = {}
        self.values: list[np.ndarray] = []
        self.positions: list[np.ndarray] = []
        self.scale: list[np.ndarray] = []
        self.angular: list[np.ndarray] = []
        self.leaves: list[tuple[np.ndarray, np.ndarray, np.ndarray, float]] = []
        self.solves = 0
        self.points = chebyshev_points(settings.nodes)
        self.geometries = np.array([o.geometry for o in bem.scene.obstacles], dtype=object)
        self.bar = None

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

    def classify(self, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per cell: fully tabulable (exact min clearance ≥ limit), and hopeless (max < limit)."""
        radius = self.unit.radius
        if not len(self.geometries):
            full = np.ones(len(lo), dtype=bool)
            return full, ~full
        boxes = shapely.box(lo[:, 0], lo[:, 1], hi[:, 0], hi[:, 1])
        gap = shapely.distance(boxes[:, None], self.geometries[None, :]) - radius
        full = np.all(gap >= self.clearance[None, :], axis=1)
        centre = shapely.points(0.5 * (lo + hi))
        half = 0.5 * np.hypot(*(hi - lo).T)
        # the largest clearance in the cell is at most the centre's distance + half diagonal
        # (inside an obstacle the distance to its polygon is 0, an upper bound too)
        upper = shapely.distance(centre[:, None], self.geometries[None, :]) + half[:, None]
        hopeless = np.any(upper - radius < self.clearance[None, :], axis=1)
        return full, hopeless & ~full

    def node_rows(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Rows of the nodes of cells ``(C, p, p)``, solving the new ones in one batch."""
        p = self.settings.nodes
        u = 0.5 * (self.points + 1.0)
        x = lo[:, 0, None] + (hi[:, 0] - lo[:, 0])[:, None] * u[None, :]
        y = lo[:, 1, None] + (hi[:, 1] - lo[:, 1])[:, None] * u[None, :]
        xy = np.stack(np.broadcast_arrays(x[:, :, None], y[:, None, :]), axis=-1)
        flat = xy.reshape(-1, 2)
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

    def solve(self, points: np.ndarray) -> None:
        rotations = self.settings.rotations
        m = self.unit.receptors
        count = m * rotations
        headings = 2.0 * np.pi * np.arange(rotations) / count
        poses = np.column_stack([np.repeat(points, rotations, axis=0),
                                 np.tile(headings, len(points))])
        images = np.empty((len(poses), m))
        for first in range(0, len(poses), self.settings.batch):
            part = slice(first, first + self.settings.batch)
            with warnings.catch_warnings():
                # nodes between node_clearance and one panel length: the direct model warns
                # there, and the fast model is compared with exactly that model
                warnings.simplefilter("ignore", AccuracyWarning)
                images[part] = self.bem.image(self.unit, poses[part])
            if self.bar is not None:
                self.bar.update(len(poses[part]))
        self.solves += len(poses)
        # sample i = k·K + j is receptor k of heading j: the angle 2π(j + kK)/M
        samples = images.reshape(len(points), rotations, m).transpose(0, 2, 1).reshape(
            len(points), count)
        coefficients = fourier_coefficients(samples)
        half = count // 2
        self.values.extend(coefficients)
        self.positions.extend(points)
        self.scale.extend(samples.max(axis=1) - samples.min(axis=1))
        tail = np.abs(coefficients[:, half]) + np.abs(coefficients[:, half - 1])
        if half > 1:
            tail = tail + np.abs(coefficients[:, -1])
        self.angular.extend(tail)

    def run(self, bounds: tuple[float, float, float, float]) -> Table:
        settings = self.settings
        xmin, ymin, xmax, ymax = bounds
        size = np.array([xmax - xmin, ymax - ymin])
        shape = np.maximum(1, np.ceil(size / settings.max_cell - 1e-9)).astype(np.int64)
        root_size = size / shape
        roots = []
        pending = []
        for i in range(shape[0]):
            for j in range(shape[1]):
                index = self.new_cell()
                roots.append(index)
                lo = np.array([xmin, ymin]) + root_size * [i, j]
                pending.append((index, lo, lo + root_size))
        if self.progress:
            from tqdm.auto import tqdm

            self.bar = tqdm(desc=f"fast model of {self.bem.scene.name!r}", unit="pose",
                            leave=False)
        try:
            while pending:
                pending = self.round(pending)
        finally:
            if self.bar is not None:
                self.bar.close()
        tree = CellTree(
            origin=np.array([xmin, ymin]), root_size=root_size, root_shape=shape,
            roots=np.array(roots, dtype=np.int64), axis=np.array(self.axis, dtype=np.int8),
            split=np.array(self.split), children=np.array(self.children, dtype=np.int64),
            leaf=np.array(self.leaf, dtype=np.int64),
        )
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
                     positions, self.solves)

    def round(self, pending: list) -> list:
        index = np.array([c[0] for c in pending])
        lo = np.array([c[1] for c in pending])
        hi = np.array([c[2] for c in pending])
        full, hopeless = self.classify(lo, hi)
        extent = hi - lo
        longest = extent.argmax(axis=1)
        following = []
        mixed = ~full & ~hopeless
        for c in np.flatnonzero(mixed):
            if extent[c, longest[c]] > self.min_cell * (1 + 1e-9):
                following += self.halve(int(index[c]), lo[c], hi[c], int(longest[c]))
        tabulate = np.flatnonzero(full)
        if not tabulate.size:
            return following
        rows = self.node_rows(lo[tabulate], hi[tabulate])
        values = np.array(self.values)[rows]  # (C, p, p, M)
        scale = np.array(self.scale)[rows].reshape(len(tabulate), -1).min(axis=1)
        angular = np.array(self.angular)[rows].reshape(len(tabulate), -1).max(axis=1)
        along_x, along_y = trailing_coefficients(values)
        floor = 1e-9 * max(float(np.max(self.scale)), 1e-300)
        scale = np.maximum(scale, floor)
        tolerance = self.settings.tolerance
        for n, c in enumerate(tabulate):
            error = np.array([along_x[n], along_y[n]]) / scale[n]
            order = np.argsort(-error)
            cut = next((int(a) for a in order if error[a] > tolerance
                        and extent[c, a] > self.min_cell * (1 + 1e-9)), None)
            if cut is not None:
                following += self.halve(int(index[c]), lo[c], hi[c], cut)
                continue
            estimate = max(float(error.max()), float(angular[n] / scale[n]))
            if estimate > tolerance:
                # cannot be refined further (or the angular series is too short there, which
                # halving does not cure): left to the direct solve
                continue
            self.leaf[int(index[c])] = len(self.leaves)
            self.leaves.append((lo[c], hi[c], rows[n], estimate))
        return following


def build_table(bem, sensor: RingSensor, settings: FastSettings, *, panel_size: float,
                bounds: tuple[float, float, float, float] | None = None,
                progress: bool = False) -> Table:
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
    return _Builder(bem, sensor, settings, panel_size, progress).run((xmin, ymin, xmax, ymax))
