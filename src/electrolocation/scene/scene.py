"""A scene: obstacles in water at a source frequency, with clearance and collision queries."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely

from .._validation import as_finite_array, check_nonnegative
from ..errors import GeometryError, ParameterError
from ..geometry import Pose, as_pose
from ..materials import PRESETS, Material
from .obstacle import Obstacle

__all__ = ["DEFAULT_FREQUENCY", "Scene"]

#: The dissertation's source frequency (Hz), §4.2.1.
DEFAULT_FREQUENCY = 100.0


def _label(index: int, obstacle: Obstacle) -> str:
    return f"obstacle {index} ({obstacle.name!r})" if obstacle.name else f"obstacle {index}"


def _check_pairs(obstacles: tuple[Obstacle, ...]) -> None:
    """Obstacles of different materials must have water between them."""
    if len(obstacles) < 2:
        return
    geometries = np.array([o.geometry for o in obstacles], dtype=object)
    tree = shapely.STRtree(geometries)
    left, right = tree.query(geometries, predicate="intersects")
    for i, j in zip(left.tolist(), right.tolist(), strict=True):
        if i >= j or obstacles[i].material == obstacles[j].material:
            continue
        overlap = obstacles[i].geometry.intersection(obstacles[j].geometry).area
        what = f"overlap (common area {overlap:.3g} m²)" if overlap > 0 else "touch"
        raise GeometryError(
            "obstacles",
            f"{_label(i, obstacles[i])}, {_label(j, obstacles[j])}",
            f"obstacles of different materials ({obstacles[i].material.name}, "
            f"{obstacles[j].material.name}) {what}; leave water between them (obstacles of the "
            "same material may overlap and are merged)",
        )


@dataclass(frozen=True)
class Scene:
    """Z-invariant obstacles in water.

    Parameters
    ----------
    obstacles : sequence of Obstacle
        May be empty (then every electric image is zero). Obstacles of different materials
        must not overlap or touch; those of one material may, and count as one body.
    water : Material
        The surrounding medium.
    frequency : float, default 100
        Source frequency in Hz (0 for DC); sets the complex admittivities ``σ + iωε₀ε_r``.
    name : str
        Label used in reports and plots.
    material_set : str
        Which material data set the scene's materials came from (recorded with results).
    """

    obstacles: tuple[Obstacle, ...] = ()
    water: Material = field(default=PRESETS["water"])
    frequency: float = DEFAULT_FREQUENCY
    name: str = "scene"
    material_set: str = "presets"

    def __post_init__(self) -> None:
        obstacles = tuple(self.obstacles)
        for index, obstacle in enumerate(obstacles):
            if not isinstance(obstacle, Obstacle):
                raise ParameterError(f"obstacles[{index}]", obstacle, "must be an Obstacle")
        object.__setattr__(self, "obstacles", obstacles)
        object.__setattr__(self, "frequency", check_nonnegative("frequency", self.frequency))
        if not isinstance(self.water, Material):
            raise ParameterError("water", self.water, "must be a Material")
        if self.water.admittivity(self.frequency) == 0:
            raise ParameterError(
                "water", self.water, "the water must conduct (σ > 0) or the frequency be > 0"
            )
        _check_pairs(obstacles)

    # -- materials ------------------------------------------------------------------------

    @property
    def water_admittivity(self) -> complex:
        """Complex admittivity of the water at the scene's frequency, S/m."""
        return self.water.admittivity(self.frequency)

    def contrast(self, obstacle: Obstacle) -> complex:
        """Admittivity contrast ``κ = γ_obstacle / γ_water`` at the scene's frequency.

        Parameters
        ----------
        obstacle : Obstacle
            An obstacle (usually one of :attr:`obstacles`); only its material enters.

        Returns
        -------
        complex
            κ, dimensionless.
        """
        return obstacle.material.contrast(self.water, self.frequency)

    def is_conductive(self, obstacle: Obstacle) -> bool:
        """Whether the obstacle conducts better than the water (``|κ| > 1``).

        Parameters
        ----------
        obstacle : Obstacle
            An obstacle (usually one of :attr:`obstacles`); only its material enters.

        Returns
        -------
        bool
        """
        return abs(self.contrast(obstacle)) > 1.0

    # -- geometry -------------------------------------------------------------------------

    @property
    def is_empty(self) -> bool:
        """Whether the scene has no obstacles."""
        return not self.obstacles

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(xmin, ymin, xmax, ymax)`` of all obstacles in metres (zeros if empty)."""
        if self.is_empty:
            return (0.0, 0.0, 0.0, 0.0)
        box = np.array([o.geometry.bounds for o in self.obstacles])
        return (box[:, 0].min(), box[:, 1].min(), box[:, 2].max(), box[:, 3].max())

    @property
    def size(self) -> float:
        """Diagonal of :attr:`bounds` in metres."""
        xmin, ymin, xmax, ymax = self.bounds
        return float(np.hypot(xmax - xmin, ymax - ymin))

    def signed_distance(self, points: object) -> np.ndarray:
        """Distance in metres from in-plane points to the nearest obstacle.

        Parameters
        ----------
        points : array_like, shape ``(..., 2)``
            In-plane points ``(x, y)``, m.

        Returns
        -------
        numpy.ndarray, shape ``(...)``
            Positive in the water, negative inside an obstacle (minus the distance to its
            boundary), zero on a boundary; ``+inf`` for an empty scene.
        """
        xy = as_finite_array("points", points, last_dim=2)
        shape = xy.shape[:-1]
        flat = xy.reshape(-1, 2)
        if self.is_empty:
            return np.full(shape, np.inf)
        geometries = np.array([o.geometry for o in self.obstacles], dtype=object)
        where = shapely.points(flat)
        distance = shapely.distance(where[:, None], geometries[None, :]).min(axis=1)
        inside = np.zeros(len(flat), dtype=bool)
        for geometry in geometries:
            inside |= shapely.contains_xy(geometry, flat[:, 0], flat[:, 1])
        if np.any(inside):
            boundaries = shapely.boundary(geometries)
            depth = shapely.distance(where[inside][:, None], boundaries[None, :]).min(axis=1)
            distance[inside] = -depth
        return distance.reshape(shape)

    def clearance(self, poses: Pose | object, radius: float) -> np.ndarray:
        """Gap in metres between a disc of ``radius`` at each pose and the nearest obstacle.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Poses (m, m, rad); only the centre ``(x, y)`` enters.
        radius : float
            Disc radius in metres (≥ 0), e.g. the sensor's ring radius.

        Returns
        -------
        numpy.ndarray, shape ``(...)``
            Negative where the disc overlaps an obstacle; ``+inf`` for an empty scene.
        """
        radius = check_nonnegative("radius", radius)
        pose = as_pose(poses)
        centre = np.stack([pose.x, pose.y], axis=-1)
        return self.signed_distance(centre) - radius

    def collides(self, poses: Pose | object, radius: float) -> np.ndarray:
        """Whether a disc of ``radius`` at each pose overlaps or touches an obstacle, ``(...)``.

        Parameters
        ----------
        poses : Pose or array_like, shape ``(..., 3)``
            Poses (m, m, rad); only the centre ``(x, y)`` enters.
        radius : float
            Disc radius in metres (≥ 0).

        Returns
        -------
        ndarray of bool, shape ``(...)``
            True where :meth:`clearance` is ≤ 0.
        """
        return self.clearance(poses, radius) <= 0.0

    def nearest_obstacle(self, points: object) -> np.ndarray:
        """Index of the nearest obstacle for each point, shape ``(...)`` (−1 if empty).

        Distances are to each obstacle's boundary, so a point inside an obstacle, or in the
        water of an enclosure, gets the obstacle whose boundary is nearest.

        Parameters
        ----------
        points : array_like, shape ``(..., 2)``
            In-plane points ``(x, y)``, m.

        Returns
        -------
        ndarray of int, shape ``(...)``
            Indices into :attr:`obstacles`.
        """
        xy = as_finite_array("points", points, last_dim=2)
        if self.is_empty:
            return np.full(xy.shape[:-1], -1)
        geometries = np.array([o.geometry for o in self.obstacles], dtype=object)
        where = shapely.points(xy.reshape(-1, 2))
        distance = shapely.distance(where[:, None], shapely.boundary(geometries)[None, :])
        return distance.argmin(axis=1).reshape(xy.shape[:-1])

    def mirrored(self) -> Scene:
        """The scene reflected in the x axis (y → −y)."""
        return Scene(
            tuple(o.mirrored() for o in self.obstacles),
            self.water,
            self.frequency,
            f"{self.name} (mirrored)",
            self.material_set,
        )

    def describe(self) -> str:
        """A few lines summarising the scene (obstacles, materials, contrasts)."""
        gamma = self.water_admittivity
        lines = [
            f"scene {self.name!r}: {len(self.obstacles)} obstacle(s) in {self.water.name} "
            f"(σ = {self.water.conductivity:g} S/m, ε_r = {self.water.relative_permittivity:g})"
            f" at {self.frequency:g} Hz; materials from {self.material_set!r}",
            f"  water admittivity γ = {gamma.real:.4g} + {gamma.imag:.4g}i S/m",
        ]
        for index, obstacle in enumerate(self.obstacles):
            kappa = self.contrast(obstacle)
            xmin, ymin, xmax, ymax = obstacle.geometry.bounds
            kind = "enclosure" if obstacle.is_enclosure else type(
                obstacle.outline).__name__.lower() if obstacle.outline else "polygon"
            lines.append(
                f"  [{index}] {obstacle.name or '(unnamed)'}: {kind} of {obstacle.material.name}, "
                f"x {xmin:.4g}…{xmax:.4g} m, y {ymin:.4g}…{ymax:.4g} m, "
                f"area {obstacle.geometry.area:.4g} m², κ = {kappa.real:.4g}{kappa.imag:+.3g}i"
            )
        return "\n".join(lines)
