"""Builders for obstacles and for the environments of Chapter 4 (Figure 4.1).

Obstacle builders return :class:`~electrolocation.scene.obstacle.Obstacle`; environment builders
return a :class:`~electrolocation.scene.scene.Scene`. Lengths are in metres, angles in radians.
Chapter 4's environments come in three cases (§4.2.1): all obstacles conducting, all
non-conducting, or mixed (conducting on one side, non-conducting on the other).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from shapely import affinity
from shapely.geometry import Polygon

from .._validation import as_finite_array, check_choice, check_int_at_least, check_positive
from ..errors import GeometryError
from ..materials import PRESETS, Material
from .obstacle import CIRCLE_SEGMENTS, Circle, Ellipse, Obstacle
from .scene import DEFAULT_FREQUENCY, Scene

__all__ = [
    "CASES",
    "circle",
    "cluttered_corridor",
    "ellipse",
    "enclosure",
    "obstacle_field",
    "plates_tunnel",
    "polygon",
    "rectangle",
    "single_plate",
    "wall",
]

#: Material cases of Chapter 4's environments.
CASES = ("conducting", "insulating", "mixed")


def _interval(parameter: str, values: Sequence[float]) -> tuple[float, float]:
    array = as_finite_array(parameter, values)
    if array.shape != (2,) or not array[1] > array[0]:
        raise GeometryError(parameter, values, "must be [min, max] with max > min (metres)")
    return float(array[0]), float(array[1])


def _point(parameter: str, values: Sequence[float]) -> tuple[float, float]:
    array = as_finite_array(parameter, values)
    if array.shape != (2,):
        raise GeometryError(parameter, values, "must be a point [x, y] in metres")
    return float(array[0]), float(array[1])


def rectangle(
    x: Sequence[float], y: Sequence[float], material: Material, name: str = "",
    *, angle: float = 0.0, perfect_conductor: bool | None = None,
) -> Obstacle:
    """A box ``x[0] ≤ x ≤ x[1]``, ``y[0] ≤ y ≤ y[1]``, turned by ``angle`` about its centre.

    A board, a plate, a brick: axis-aligned when ``angle`` is 0.

    Parameters
    ----------
    x, y : (float, float)
        Extent ``[min, max]`` along x and y before turning, m (``max > min``).
    material : Material
        What the obstacle is made of.
    name : str, default ""
        Label for reports, plots and error messages.
    angle : float, default 0.0
        Counter-clockwise rotation about the box's centre, rad.
    perfect_conductor : bool, optional
        Treat it as a perfect conductor (``True``), never (``False``), or by its contrast with
        the water (``None``; see :class:`~electrolocation.scene.obstacle.Obstacle`).

    Returns
    -------
    Obstacle
    """
    x0, x1 = _interval("x", x)
    y0, y1 = _interval("y", y)
    shape = Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
    if angle:
        shape = affinity.rotate(shape, float(angle), origin="centroid", use_radians=True)
    return Obstacle(shape, material, name, perfect_conductor=perfect_conductor)


def wall(
    start: Sequence[float], end: Sequence[float], thickness: float, material: Material,
    name: str = "", *, perfect_conductor: bool | None = None,
) -> Obstacle:
    """A straight wall of ``thickness`` centred on the segment from ``start`` to ``end``.

    Parameters
    ----------
    start, end : (float, float)
        Ends of the wall's centre line, m (distinct; the wall has square ends there).
    thickness : float
        Thickness across the centre line, m (> 0).
    material : Material
        What the obstacle is made of.
    name : str, default ""
        Label for reports, plots and error messages.
    perfect_conductor : bool, optional
        Treat it as a perfect conductor (``True``), never (``False``), or by its contrast with
        the water (``None``; see :class:`~electrolocation.scene.obstacle.Obstacle`).

    Returns
    -------
    Obstacle
    """
    a = np.array(_point("start", start))
    b = np.array(_point("end", end))
    thickness = check_positive("thickness", thickness)
    length = float(np.hypot(*(b - a)))
    if length == 0.0:
        raise GeometryError("end", list(end), "a wall needs start and end apart (zero length)")
    normal = np.array([-(b - a)[1], (b - a)[0]]) / length * thickness / 2
    shape = Polygon([a - normal, b - normal, b + normal, a + normal])
    return Obstacle(shape, material, name, perfect_conductor=perfect_conductor)


def circle(
    center: Sequence[float], radius: float, material: Material, name: str = "",
    *, perfect_conductor: bool | None = None,
) -> Obstacle:
    """A circular cylinder.

    Parameters
    ----------
    center : (float, float)
        Centre, m.
    radius : float
        Radius, m (> 0).
    material : Material
        What the obstacle is made of.
    name : str, default ""
        Label for reports, plots and error messages.
    perfect_conductor : bool, optional
        Treat it as a perfect conductor (``True``), never (``False``), or by its contrast with
        the water (``None``; see :class:`~electrolocation.scene.obstacle.Obstacle`).

    Returns
    -------
    Obstacle
        With the exact circle as its ``outline`` (the solver panels the true curve).
    """
    outline = Circle(_point("center", center), check_positive("radius", radius))
    shape = Polygon(outline.points(CIRCLE_SEGMENTS))
    return Obstacle(shape, material, name, outline, perfect_conductor)


def ellipse(
    center: Sequence[float], semi_axes: Sequence[float], material: Material, name: str = "",
    *, angle: float = 0.0, perfect_conductor: bool | None = None,
) -> Obstacle:
    """An elliptic cylinder with semi-axes ``(a, b)``, the first turned by ``angle``.

    Parameters
    ----------
    center : (float, float)
        Centre, m.
    semi_axes : (float, float)
        Semi-axes ``(a, b)``, m (> 0).
    material : Material
        What the obstacle is made of.
    name : str, default ""
        Label for reports, plots and error messages.
    angle : float, default 0.0
        Angle of the ``a`` axis from +x, rad (counter-clockwise).
    perfect_conductor : bool, optional
        Treat it as a perfect conductor (``True``), never (``False``), or by its contrast with
        the water (``None``; see :class:`~electrolocation.scene.obstacle.Obstacle`).

    Returns
    -------
    Obstacle
        With the exact ellipse as its ``outline`` (the solver panels the true curve).
    """
    axes = as_finite_array("semi_axes", semi_axes)
    if axes.shape != (2,):
        raise GeometryError("semi_axes", semi_axes, "must be [a, b] in metres")
    a = check_positive("semi_axes[0]", axes[0])
    b = check_positive("semi_axes[1]", axes[1])
    outline = Ellipse(_point("center", center), (a, b), float(angle))
    shape = Polygon(outline.points(CIRCLE_SEGMENTS))
    return Obstacle(shape, material, name, outline, perfect_conductor)


def polygon(
    points: Sequence[Sequence[float]], material: Material, name: str = "",
    *, holes: Sequence[Sequence[Sequence[float]]] = (), perfect_conductor: bool | None = None,
) -> Obstacle:
    """A polygon from its vertices (``(n, 2)``, metres; either orientation), with optional holes.

    Parameters
    ----------
    points : array_like, shape ``(n, 2)``
        The shell's vertices, m (``n ≥ 3``; the ring need not be closed).
    material : Material
        What the obstacle is made of.
    name : str, default ""
        Label for reports, plots and error messages.
    holes : sequence of array_like, shape ``(k, 2)``, optional
        Rings of vertices (m) of holes in the shell; holes hold water.
    perfect_conductor : bool, optional
        Treat it as a perfect conductor (``True``), never (``False``), or by its contrast with
        the water (``None``; see :class:`~electrolocation.scene.obstacle.Obstacle`).

    Returns
    -------
    Obstacle
    """
    shell = as_finite_array("points", points, last_dim=2)
    if shell.ndim != 2 or len(shell) < 3:
        raise GeometryError("points", points, "a polygon needs at least three vertices [x, y]")
    rings = [as_finite_array(f"holes[{i}]", hole, last_dim=2) for i, hole in enumerate(holes)]
    return Obstacle(Polygon(shell, rings), material, name, perfect_conductor=perfect_conductor)


def enclosure(
    x: Sequence[float], y: Sequence[float], thickness: float, material: Material,
    name: str = "tank wall", *, perfect_conductor: bool | None = None,
) -> Obstacle:
    """A rectangular wall of ``thickness`` around the water region ``x × y`` (a tank).

    Parameters
    ----------
    x, y : (float, float)
        Extent ``[min, max]`` of the water inside, m; the wall lies outside it.
    thickness : float
        Wall thickness, m (> 0).
    material : Material
        What the wall is made of.
    name : str, default "tank wall"
        Label for reports, plots and error messages.
    perfect_conductor : bool, optional
        Treat it as a perfect conductor (``True``), never (``False``), or by its contrast with
        the water (``None``; see :class:`~electrolocation.scene.obstacle.Obstacle`).

    Returns
    -------
    Obstacle
        One obstacle with a hole (an enclosure).
    """
    x0, x1 = _interval("x", x)
    y0, y1 = _interval("y", y)
    t = check_positive("thickness", thickness)
    outer = [(x0 - t, y0 - t), (x1 + t, y0 - t), (x1 + t, y1 + t), (x0 - t, y1 + t)]
    inner = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    return Obstacle(Polygon(outer, [inner]), material, name, perfect_conductor=perfect_conductor)


def _case_materials(case: str, conductor: Material, insulator: Material) -> tuple[Material, ...]:
    check_choice("case", case, CASES)
    return {
        "conducting": (conductor, conductor),
        "insulating": (insulator, insulator),
        "mixed": (conductor, insulator),  # (lower / right side, upper / left side)
    }[case]


def plates_tunnel(
    half_width: float = 0.15, *, length: float = 3.0, thickness: float = 0.01,
    upper: Material = PRESETS["aluminium"], lower: Material | None = None,
    water: Material = PRESETS["water"], frequency: float = DEFAULT_FREQUENCY,
    name: str = "plates-tunnel",
) -> Scene:
    """A straight tunnel of two plates (Figure 4.1A).

    Inner faces at ``y = ±half_width``, ``x`` from ``−length/2`` to ``length/2``.

    Parameters
    ----------
    half_width : float, default 0.15
        Half-width ``a`` of the tunnel, m (the plates' inner faces at ``y = ±a``).
    length : float, default 3.0
        Length of the plates along x, m.
    thickness : float, default 0.01
        Thickness of the plates, m.
    upper : Material, default aluminium
        Material of the plate at ``y > 0``.
    lower : Material, optional
        Material of the plate at ``y < 0`` (default ``upper``).
    water : Material, default water
        The surrounding water.
    frequency : float, default 100
        Working frequency, Hz.
    name : str, default "plates-tunnel"
        The scene's name.

    Returns
    -------
    Scene
    """
    a = check_positive("half_width", half_width)
    half = check_positive("length", length) / 2
    t = check_positive("thickness", thickness)
    lower = upper if lower is None else lower
    obstacles = (
        rectangle((-half, half), (a, a + t), upper, "upper plate"),
        rectangle((-half, half), (-a - t, -a), lower, "lower plate"),
    )
    return Scene(obstacles, water, frequency, name)


def single_plate(
    *, length: float = 3.0, thickness: float = 0.01, material: Material = PRESETS["aluminium"],
    water: Material = PRESETS["water"], frequency: float = DEFAULT_FREQUENCY,
    name: str = "single-plate",
) -> Scene:
    """One plate with its face on ``y = 0`` (the analytic wall), the sensor at ``y > 0``.

    Parameters
    ----------
    length : float, default 3.0
        Length of the plate along x (centred on ``x = 0``), m.
    thickness : float, default 0.01
        Thickness of the plate (below ``y = 0``), m.
    material : Material, default aluminium
        What the plate is made of.
    water : Material, default water
        The surrounding water.
    frequency : float, default 100
        Working frequency, Hz.
    name : str, default "single-plate"
        The scene's name.

    Returns
    -------
    Scene
    """
    half = check_positive("length", length) / 2
    t = check_positive("thickness", thickness)
    return Scene((rectangle((-half, half), (-t, 0.0), material, "plate"),), water, frequency, name)


def cluttered_corridor(
    case: str = "conducting", *, half_width: float = 0.25, length: float = 2.4,
    thickness: float = 0.01, conductor: Material = PRESETS["aluminium"],
    insulator: Material = PRESETS["wood"], water: Material = PRESETS["water"],
    frequency: float = DEFAULT_FREQUENCY,
) -> Scene:
    """A corridor lined with objects of different shapes (Figure 4.1B).

    Two walls at ``y = ±half_width``; a large block L1 standing on the lower wall and a large
    wedge L2 hanging from the upper wall (each overlapping its wall, so that the two merge into
    one body, and protruding 40 % of the half-width); two small cylinders near the middle that
    can be passed on either side. At the default size and 1 cm panels the boundary-element
    model has about 1,000 panels. For ``"mixed"``, everything on the lower side is
    conducting and everything on the upper side insulating (§4.3.2.3).

    Parameters
    ----------
    case : {"conducting", "insulating", "mixed"}, default "conducting"
        Material case (§4.2.1; :data:`CASES`).
    half_width : float, default 0.25
        Half-width ``a`` of the corridor, m (the walls' inner faces at ``y = ±a``).
    length : float, default 2.4
        Length of the walls along x (centred on ``x = 0``), m.
    thickness : float, default 0.01
        Thickness of the walls, m.
    conductor : Material, default aluminium
        Material of the conducting obstacles.
    insulator : Material, default wood
        Material of the non-conducting obstacles.
    water : Material, default water
        The surrounding water.
    frequency : float, default 100
        Working frequency, Hz.

    Returns
    -------
    Scene
    """
    a = check_positive("half_width", half_width)
    half = check_positive("length", length) / 2
    t = check_positive("thickness", thickness)
    low, up = _case_materials(case, conductor, insulator)
    obstacles = (
        rectangle((-half, half), (-a - t, -a), low, "lower wall"),
        rectangle((-half, half), (a, a + t), up, "upper wall"),
        rectangle((-0.55 * half, -0.35 * half), (-a - t / 2, -0.6 * a), low, "L1"),
        polygon([(0.25 * half, a + t / 2), (0.6 * half, a + t / 2), (0.45 * half, 0.6 * a)],
                up, "L2"),
        circle((-0.05 * half, -0.3 * a), 0.12 * a, low, "small cylinder 1"),
        circle((0.1 * half, 0.3 * a), 0.12 * a, up, "small cylinder 2"),
    )
    return Scene(obstacles, water, frequency, f"cluttered-corridor ({case})")


def obstacle_field(
    case: str = "conducting", *, rows: int = 3, columns: int = 4, spacing: float = 0.3,
    radius: float = 0.04, barricade_gap: float = 0.15, thickness: float = 0.01,
    conductor: Material = PRESETS["aluminium"], insulator: Material = PRESETS["wood"],
    water: Material = PRESETS["water"], frequency: float = DEFAULT_FREQUENCY,
) -> Scene:
    """A structured field of equal cylinders between two barricade walls (Figure 4.1C).

    Cylinders on a staggered grid (alternate columns shifted by half a spacing) so that every
    cylinder is about ``spacing`` from its neighbours; walls ``barricade_gap`` beyond the outer
    rows, of the material of the cylinders next to them. For ``"mixed"``, cylinders with
    ``y < 0`` conduct and those with ``y ≥ 0`` insulate.

    Parameters
    ----------
    case : {"conducting", "insulating", "mixed"}, default "conducting"
        Material case (§4.2.1; :data:`CASES`).
    rows, columns : int, default 3 and 4
        Size of the grid (≥ 1 each), centred on the origin.
    spacing : float, default 0.3
        Distance between neighbouring columns and rows, m.
    radius : float, default 0.04
        Radius of the cylinders, m (``2 · radius < spacing``).
    barricade_gap : float, default 0.15
        Gap between the outermost cylinders and each barricade wall, m.
    thickness : float, default 0.01
        Thickness of the barricade walls, m.
    conductor : Material, default aluminium
        Material of the conducting obstacles.
    insulator : Material, default wood
        Material of the non-conducting obstacles.
    water : Material, default water
        The surrounding water.
    frequency : float, default 100
        Working frequency, Hz.

    Returns
    -------
    Scene
    """
    rows = check_int_at_least("rows", rows, 1)
    columns = check_int_at_least("columns", columns, 1)
    spacing = check_positive("spacing", spacing)
    radius = check_positive("radius", radius)
    if not 2 * radius < spacing:
        raise GeometryError("radius", radius, f"cylinders overlap: need 2·radius < spacing "
                                              f"({spacing:g} m)")
    low, up = _case_materials(case, conductor, insulator)
    obstacles = []
    xs = (np.arange(columns) - (columns - 1) / 2) * spacing
    for j, x in enumerate(xs):
        shift = 0.25 * spacing if j % 2 else -0.25 * spacing
        for i in range(rows):
            y = (i - (rows - 1) / 2) * spacing + shift
            material = low if y < 0 else up
            obstacles.append(circle((x, y), radius, material, f"cylinder {j},{i}"))
    edge = (rows - 1) / 2 * spacing + 0.25 * spacing + radius + check_positive(
        "barricade_gap", barricade_gap)
    t = check_positive("thickness", thickness)
    extent = (xs[0] - spacing, xs[-1] + spacing)
    obstacles.append(rectangle(extent, (-edge - t, -edge), low, "lower barricade"))
    obstacles.append(rectangle(extent, (edge, edge + t), up, "upper barricade"))
    return Scene(tuple(obstacles), water, frequency, f"obstacle-field ({case})")
