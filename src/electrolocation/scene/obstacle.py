"""Obstacles: z-invariant prisms given as shapely polygons, each with a material.

An obstacle is an infinitely tall prism (the water column is tall compared with the sensing
range, ``docs/physics.md``) whose cross-section is a valid shapely ``Polygon`` of positive area. A
polygon with holes is an *enclosure*: a tank wall around water, the water lying in the holes.
Circles and ellipses also keep their exact outline, so that the boundary-element solver can place
its panel end points on the true curve and clearance queries need no polygon approximation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import shapely
import shapely.validation
from shapely.geometry import Polygon
from shapely.geometry.polygon import orient

from .._validation import check_positive
from ..errors import GeometryError, ParameterError
from ..materials import Material

__all__ = ["CIRCLE_SEGMENTS", "Circle", "Ellipse", "Obstacle", "check_polygon"]

#: Vertices of the polygon that stands for a circle or an ellipse in shapely queries (its
#: inscribed-polygon error is below 10⁻⁴ of the radius).
CIRCLE_SEGMENTS = 256


@dataclass(frozen=True)
class Circle:
    """Exact outline of a circular cylinder: centre ``(x, y)`` and radius, in metres.

    Parameters
    ----------
    center : (float, float)
        Centre ``(x, y)``, m.
    radius : float
        Radius, m.
    """

    center: tuple[float, float]
    radius: float

    def points(self, count: int) -> np.ndarray:
        """``count`` points on the circle, counter-clockwise from angle 0, shape ``(count, 2)``.

        Parameters
        ----------
        count : int
            Number of points, at equal angular steps.

        Returns
        -------
        ndarray, shape ``(count, 2)``
            The points, m.
        """
        angle = 2.0 * np.pi * np.arange(count) / count
        return np.column_stack(
            [self.center[0] + self.radius * np.cos(angle),
             self.center[1] + self.radius * np.sin(angle)]
        )

    @property
    def perimeter(self) -> float:
        """Circumference in metres."""
        return 2.0 * np.pi * self.radius

    def mirrored(self) -> Circle:
        """The outline reflected in the x axis (y → −y)."""
        return Circle((self.center[0], -self.center[1]), self.radius)


@dataclass(frozen=True)
class Ellipse:
    """Exact outline of an elliptic cylinder.

    ``semi_axes = (a, b)`` in metres along the ellipse's own axes, the first axis turned by
    ``angle`` radians counter-clockwise from +x.

    Parameters
    ----------
    center : (float, float)
        Centre ``(x, y)``, m.
    semi_axes : (float, float)
        Semi-axes ``(a, b)``, m.
    angle : float, default 0.0
        Angle of the ``a`` axis from +x, rad (counter-clockwise).
    """

    center: tuple[float, float]
    semi_axes: tuple[float, float]
    angle: float = 0.0

    def points(self, count: int) -> np.ndarray:
        """``count`` points at equal steps of the parametric angle, shape ``(count, 2)``.

        The steps are in the parameter ``t`` of ``(a cos t, b sin t)``, so that the points are
        those of the elliptic-coordinate grid (``ν = t``) the exact series of
        :mod:`electrolocation.field.bem.exact` uses.

        Parameters
        ----------
        count : int
            Number of points, counter-clockwise from ``t = 0`` (the end of the ``a`` axis).

        Returns
        -------
        ndarray, shape ``(count, 2)``
            The points, m.
        """
        t = 2.0 * np.pi * np.arange(count) / count
        a, b = self.semi_axes
        c, s = np.cos(self.angle), np.sin(self.angle)
        local = np.column_stack([a * np.cos(t), b * np.sin(t)])
        return np.column_stack(
            [self.center[0] + c * local[:, 0] - s * local[:, 1],
             self.center[1] + s * local[:, 0] + c * local[:, 1]]
        )

    @property
    def perimeter(self) -> float:
        """Circumference in metres (Ramanujan's second approximation, relative error < 10⁻⁹)."""
        a, b = self.semi_axes
        h = ((a - b) / (a + b)) ** 2
        return float(np.pi * (a + b) * (1 + 3 * h / (10 + np.sqrt(4 - 3 * h))))

    def mirrored(self) -> Ellipse:
        """The outline reflected in the x axis (y → −y)."""
        return Ellipse((self.center[0], -self.center[1]), self.semi_axes, -self.angle)


def check_polygon(parameter: str, geometry: object) -> Polygon:
    """Return ``geometry`` as an oriented shapely ``Polygon`` or raise :class:`GeometryError`.

    Exterior rings are made counter-clockwise and holes clockwise, so that the outward normal of
    every boundary segment (pointing from the material into the water) is the tangent turned by
    −90°.

    Parameters
    ----------
    parameter : str
        The name to report in errors (e.g. ``"obstacle 'wall'"``).
    geometry : object
        The cross-section to check, m.

    Returns
    -------
    shapely.geometry.Polygon
        The polygon, oriented.

    Raises
    ------
    GeometryError
        If the geometry is not a polygon, has non-finite coordinates, is invalid (for example
        self-intersecting, with GEOS' explanation) or has zero area.
    """
    if not isinstance(geometry, Polygon):
        kind = type(geometry).__name__
        raise GeometryError(parameter, kind, "must be a shapely Polygon (split multi-part shapes)")
    if geometry.is_empty:
        raise GeometryError(parameter, "POLYGON EMPTY", "the shape is empty")
    coordinates = shapely.get_coordinates(geometry)
    if not np.all(np.isfinite(coordinates)):
        raise GeometryError(parameter, "non-finite coordinates", "coordinates must be finite")
    if not Polygon(geometry.exterior).area > 0.0:
        raise GeometryError(parameter, geometry.wkt[:60], "the shape has zero area")
    if not geometry.is_valid:
        reason = shapely.validation.explain_validity(geometry)
        raise GeometryError(
            parameter, geometry.wkt[:60], f"invalid polygon ({reason}); self-intersecting rings "
            "or holes outside the shell are not allowed"
        )
    if not geometry.area > 0.0:
        raise GeometryError(parameter, geometry.wkt[:60], "the shape has zero area")
    return orient(geometry, sign=1.0)


@dataclass(frozen=True)
class Obstacle:
    """A z-invariant obstacle: cross-section, material and name.

    Parameters
    ----------
    geometry : shapely.geometry.Polygon
        Cross-section in metres. Holes hold water (an enclosure such as a tank wall).
    material : Material
        What the obstacle is made of.
    name : str
        Label for reports, plots and error messages.
    outline : Circle or Ellipse, optional
        The exact curve the polygon approximates, if there is one.
    perfect_conductor : bool, optional
        Treat the obstacle as a perfect (floating) conductor whatever its material (``True``),
        never (``False``), or when its admittivity contrast with the water is at least 10⁶
        (``None``, the default; see :mod:`electrolocation.field.bem.panels`).
    panel_size : float, optional
        Largest boundary panel (m) for this obstacle, overriding the solver's ``panel_size``
        (e.g. coarse panels on the far walls of a tank); obstacles merged into one body use the
        smallest of their sizes.
    """

    geometry: Polygon
    material: Material
    name: str = ""
    outline: Circle | Ellipse | None = None
    perfect_conductor: bool | None = field(default=None)
    panel_size: float | None = None

    def __post_init__(self) -> None:
        label = f"obstacle {self.name!r}" if self.name else "obstacle"
        object.__setattr__(self, "geometry", check_polygon(label, self.geometry))
        if not isinstance(self.material, Material):
            raise ParameterError("material", self.material, "must be a Material")
        if self.perfect_conductor not in (None, True, False):
            raise ParameterError("perfect_conductor", self.perfect_conductor, "must be a bool")
        if self.panel_size is not None:
            object.__setattr__(self, "panel_size", check_positive("panel_size", self.panel_size))
        if isinstance(self.outline, Circle):
            check_positive("radius", self.outline.radius)
        elif isinstance(self.outline, Ellipse):
            for value in self.outline.semi_axes:
                check_positive("semi_axes", value)
        elif self.outline is not None:
            raise ParameterError("outline", self.outline, "must be a Circle, an Ellipse or None")

    @property
    def is_enclosure(self) -> bool:
        """Whether the obstacle has holes (water inside it, like a tank wall)."""
        return len(self.geometry.interiors) > 0

    def mirrored(self) -> Obstacle:
        """The obstacle reflected in the x axis (y → −y)."""
        geometry = shapely.transform(self.geometry, lambda xy: xy * np.array([1.0, -1.0]))
        outline = None if self.outline is None else self.outline.mirrored()
        return Obstacle(geometry, self.material, self.name, outline, self.perfect_conductor,
                        self.panel_size)
