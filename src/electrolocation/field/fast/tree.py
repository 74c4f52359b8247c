"""A binary tree of rectangular cells over the tabulated region, and point location in it.

The region is tiled by a grid of equal root rectangles; each cell either is a leaf or is cut in
half across x or across y (cells near straight walls become long strips, cells near curved
obstacles stay square). Location walks every query point down the tree at once, one numpy step
per level.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError

__all__ = ["CellTree"]

#: ``leaf`` value of a cell outside the resolved region (the model falls back there).
UNRESOLVED = -1


@dataclass(frozen=True)
class CellTree:
    """Cells of the tabulation, as flat arrays (read-only after construction).

    Parameters
    ----------
    origin : numpy.ndarray, shape ``(2,)``
        Lower-left corner of the region, m.
    root_size : numpy.ndarray, shape ``(2,)``
        Width and height of one root cell, m.
    root_shape : numpy.ndarray, shape ``(2,)``
        Number of root cells along x and y.
    roots : numpy.ndarray, shape ``(nx · ny,)``
        Tree index of the root cell ``(i, j)`` at ``i · ny + j``.
    axis : numpy.ndarray, shape ``(T,)``
        Cut of each tree cell: 0 across x, 1 across y, −1 for a leaf.
    split : numpy.ndarray, shape ``(T,)``
        Coordinate of the cut, m (unused for leaves).
    children : numpy.ndarray, shape ``(T, 2)``
        Tree indices of the lower and upper halves (−1 for leaves).
    leaf : numpy.ndarray, shape ``(T,)``
        Leaf number of a tabulated leaf, :data:`UNRESOLVED` for a leaf outside the resolved region
        and for inner cells.
    """

    origin: np.ndarray
    root_size: np.ndarray
    root_shape: np.ndarray
    roots: np.ndarray
    axis: np.ndarray
    split: np.ndarray
    children: np.ndarray
    leaf: np.ndarray

    def __post_init__(self) -> None:
        count = len(self.axis)
        for name in ("split", "leaf"):
            if len(getattr(self, name)) != count:
                raise ParameterError(name, len(getattr(self, name)), f"must have length {count}")
        if self.children.shape != (count, 2):
            raise ParameterError("children", self.children.shape, f"must be ({count}, 2)")
        if len(self.roots) != int(np.prod(self.root_shape)):
            raise ParameterError("roots", len(self.roots), "must have one entry per root cell")

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of the tabulated region, m."""
        upper = self.origin + self.root_size * self.root_shape
        return (float(self.origin[0]), float(self.origin[1]), float(upper[0]), float(upper[1]))

    def locate(self, points: np.ndarray) -> np.ndarray:
        """Leaf number of the cell holding each point.

        Parameters
        ----------
        points : numpy.ndarray, shape ``(P, 2)``
            In-plane positions, m.

        Returns
        -------
        numpy.ndarray, shape ``(P,)``
            Leaf numbers; :data:`UNRESOLVED` outside the region or in unresolved cells.
        """
        points = np.asarray(points, dtype=float)
        cell = np.floor((points - self.origin) / self.root_size).astype(np.int64)
        inside = np.all((cell >= 0) & (cell < self.root_shape), axis=1)
        index = np.full(len(points), -1, dtype=np.int64)
        index[inside] = self.roots[cell[inside, 0] * self.root_shape[1] + cell[inside, 1]]
        active = np.flatnonzero(inside)
        while active.size:
            at = index[active]
            axis = self.axis[at]
            inner = axis >= 0
            active, at, axis = active[inner], at[inner], axis[inner]
            if not active.size:
                break
            upper = points[active, axis] >= self.split[at]
            index[active] = self.children[at, upper.astype(np.int64)]
        found = index >= 0
        out = np.full(len(points), UNRESOLVED, dtype=np.int64)
        out[found] = self.leaf[index[found]]
        return out
