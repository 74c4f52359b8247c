"""Random obstacle fields and cluttered corridors: seeded, reproducible, passable by rule.

:func:`generate_scene` draws a scene of the kind the shipped ``obstacle-field``/``tank-field``
(``"field"``: cylinders between two barricades) or ``curved-corridor``/``tank-corridor``
(``"corridor"``: two walls lined with blocks and wedges, free cylinders between them) describe,
at the 1 m scale of Chapter 4 or the tank scale of Chapter 5, and
:meth:`GeneratedScene.toml` writes it in the scene-file format of ``docs/solver.md`` (the CLI,
``electrolocation scene generate``, writes the file; ``docs/environments.md`` documents it).

Every random draw comes from one :class:`numpy.random.Generator` made from the seed, and every
coordinate is drawn on a 0.1 mm grid, so the same arguments give the same file, byte for byte
(with the same package and NumPy versions), and the numbers checked here are exactly those the
file holds.

**The passability rule.** With the vehicle's radius ``r`` (the ring sensor's) and a clearance
margin ``m``, ``min_gap ≥ 2 (r + m)`` (the sensor's diameter plus a margin on each side), and

1. every pair of bodies — two obstacles, an obstacle and a barricade or corridor wall, an
   obstacle and the tank wall — has at least ``min_gap`` of water between them (an object
   standing on a corridor wall is one body with it and is not counted against it);
2. the water of the course (``start_x ≤ x ≤ finish_x``, ``|y| ≤ half_width``) less every body
   grown by ``r + m`` (:func:`passable`, with shapely) has one piece that touches both the start
   line and the finish line.

Rule 1 makes every gap passable; rule 2, which follows from it for these layouts, is checked
anyway. Layouts are drawn by random sequential addition (each obstacle at the first of a batch
of random candidates that keeps rule 1); a layout that cannot be completed, breaks rule 2, or
whose narrowest gap is wider than ``max_narrowest_gap`` is drawn again from the same generator.
Obstacles lie in the band ``band_start ≤ x ≤ finish_x``, clear of the start region before it.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import shapely
from shapely.geometry import LineString, Point, Polygon

from .._validation import (
    check_choice,
    check_int_at_least,
    check_nonnegative,
    check_positive,
)
from ..errors import ParameterError
from .scene import Scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "GENERATOR_VERSION",
    "KINDS",
    "MATERIAL_CASES",
    "SCALES",
    "GeneratedObstacle",
    "GeneratedScene",
    "generate_scene",
    "generator_defaults",
    "passable",
]

#: Version of the drawing procedure, written into every file: a change to how layouts are drawn
#: changes it, so a file names the procedure that made it.
GENERATOR_VERSION = 1
#: What :func:`generate_scene` draws.
KINDS = ("field", "corridor")
#: Material cases (as the built-in scenarios name them: ``field-conductive`` …).
MATERIAL_CASES = ("conductive", "insulating", "mixed")
#: Scales: Chapter 4's simulations (``"1m"``) and Chapter 5's tank (``"tank"``).
SCALES = ("1m", "tank")

_UNIT = 10_000  # grid steps per metre: every coordinate is a whole number of 0.1 mm
_BATCH = 128  # candidate positions drawn at once for one obstacle
_BATCHES = 48  # batches before a layout counts as jammed
_QUAD_SEGS = 256  # shapely buffer segments per quarter circle (error < 2e-6 m here)
_TOLERANCE = 1e-5  # m, grown onto the bodies in passable(): the check errs on the safe side


@dataclass(frozen=True)
class _Scale:
    sensor_radius: float
    margin: float
    start_x: float
    band_start: float
    length: float
    max_finish: float | None  # the tank: the course must end inside the barricades' extent
    walls_x: tuple[float, float] | None  # fixed extent of the walls (tank), else course ± lead
    lead: float
    narrowest: float
    tank: tuple[float, float] | None  # (inner half-size, thickness) of the glass tank
    radius: Mapping[str, tuple[float, float]]
    half_width: Mapping[str, float]
    density: Mapping[str, tuple[float, float]]
    thickness: Mapping[str, float]
    wall_panel: float | None
    wall_roles: Mapping[str, tuple[str, str]]  # kind → (lower, upper) role of the walls
    cases: Mapping[str, Mapping[str, tuple[tuple[str, str], ...]]]  # kind → case → roles


def _roles(**cases: dict[str, str]) -> Mapping[str, tuple[tuple[str, str], ...]]:
    return MappingProxyType({case: tuple(roles.items()) for case, roles in cases.items()})


_SCALES: Mapping[str, _Scale] = MappingProxyType({
    # obstacle-field.toml: 0.1 m cylinders in x 0.6-3.8 m, barricades (8 cm) at y = ±0.95 m
    # from x = -0.4 to 4.4 m, starts at x = 0, finish_x = 4.0 (field-*.toml); the
    # curved-corridor's backing walls are 8 cm thick and 1.1 m apart, its objects narrow it to
    # 0.72 m. Chapter 4's sensor: radius 7.5 cm.
    "1m": _Scale(
        sensor_radius=0.075, margin=0.05, start_x=0.0, band_start=0.4, length=3.6,
        max_finish=None, walls_x=None, lead=0.4, narrowest=0.4, tank=None,
        radius=MappingProxyType({"field": (0.06, 0.14), "corridor": (0.06, 0.14)}),
        half_width=MappingProxyType({"field": 0.95, "corridor": 0.45}),
        density=MappingProxyType({"field": (1.1, 2.2), "corridor": (0.75, 1.5)}),
        thickness=MappingProxyType({"field": 0.08, "corridor": 0.08}), wall_panel=None,
        wall_roles=MappingProxyType({"field": ("lower", "upper"),
                                     "corridor": ("right", "left")}),
        cases=MappingProxyType({
            "field": _roles(
                conductive={"lower": "aluminium", "upper": "aluminium", "centre": "aluminium"},
                insulating={"lower": "wood", "upper": "wood", "centre": "wood"},
                mixed={"lower": "aluminium", "upper": "wood", "centre": "wood"}),
            "corridor": _roles(
                conductive={"left": "aluminium", "right": "aluminium", "middle": "aluminium"},
                insulating={"left": "wood", "right": "wood", "middle": "wood"},
                mixed={"left": "wood", "right": "aluminium", "middle": "aluminium"}),
        }),
    ),
    # tank-field.toml: 15 cm cylinders in x -0.355-0.355 m, barricade plates (1.9 cm, 6 mm
    # panels) at y = ±0.47 m from x = -0.5 to 0.5 m, the glass tank (inner ±0.6 m, modelled
    # 10 cm thick with 3 cm panels); starts at x = -0.5, finish_x = 0.45 (tank-field-*.toml).
    # tank-corridor.toml: 7.5-15 cm cylinders, a corridor about 0.3-0.45 m wide. The rig's
    # sensor: radius 3.75 cm.
    "tank": _Scale(
        sensor_radius=0.0375, margin=0.0125, start_x=-0.5, band_start=-0.4, length=0.85,
        max_finish=0.5, walls_x=(-0.5, 0.5), lead=0.0, narrowest=0.2, tank=(0.6, 0.1),
        radius=MappingProxyType({"field": (0.075, 0.075), "corridor": (0.0375, 0.075)}),
        half_width=MappingProxyType({"field": 0.47, "corridor": 0.25}),
        density=MappingProxyType({"field": (4.4, 8.8), "corridor": (4.0, 8.0)}),
        thickness=MappingProxyType({"field": 0.019, "corridor": 0.019}), wall_panel=0.006,
        wall_roles=MappingProxyType({"field": ("lower_wall", "upper_wall"),
                                     "corridor": ("lower", "upper")}),
        cases=MappingProxyType({
            "field": _roles(
                conductive={"lower": "steel", "upper": "steel", "centre": "steel",
                            "lower_wall": "aluminium", "upper_wall": "aluminium"},
                insulating={"lower": "pvc", "upper": "pvc", "centre": "pvc",
                            "lower_wall": "wood", "upper_wall": "wood"},
                mixed={"lower": "steel", "upper": "pvc", "centre": "steel",
                       "lower_wall": "aluminium", "upper_wall": "wood"}),
            "corridor": _roles(
                conductive={"upper": "steel", "lower": "steel", "middle": "steel"},
                insulating={"upper": "pvc", "lower": "pvc", "middle": "pvc"},
                mixed={"upper": "pvc", "lower": "steel", "middle": "steel"}),
        }),
    ),
})


def _steps(value: float) -> int:
    """A length in whole 0.1 mm steps."""
    return round(value * _UNIT)


def _metres(steps: int | float) -> float:
    return float(steps) / _UNIT


def _fmt(value: float) -> str:
    """A number as written to the file: at most four decimals (0.1 mm), no trailing zeros."""
    text = f"{value:.4f}".rstrip("0")
    text = text + "0" if text.endswith(".") else text
    return "0.0" if text == "-0.0" else text


def generator_defaults(kind: str, scale: str) -> dict[str, object]:
    """The defaults :func:`generate_scene` uses for one kind at one scale.

    Parameters
    ----------
    kind : {"field", "corridor"}
        What to draw (:data:`KINDS`).
    scale : {"1m", "tank"}
        The scale (:data:`SCALES`).

    Returns
    -------
    dict
        ``radius_min``, ``radius_max`` (m), ``density`` (``(low, high)`` per m²), ``min_gap``,
        ``max_narrowest_gap``, ``length``, ``half_width``, ``sensor_radius``, ``margin`` (m),
        and the course's ``start_x``, ``band_start``, ``finish_x`` (m).
    """
    check_choice("kind", kind, KINDS)
    check_choice("scale", scale, SCALES)
    s = _SCALES[scale]
    return {
        "radius_min": s.radius[kind][0], "radius_max": s.radius[kind][1],
        "density": s.density[kind], "min_gap": 2 * (s.sensor_radius + s.margin),
        "max_narrowest_gap": s.narrowest, "length": s.length, "half_width": s.half_width[kind],
        "sensor_radius": s.sensor_radius, "margin": s.margin, "start_x": s.start_x,
        "band_start": s.band_start, "finish_x": s.band_start + s.length,
    }


# -- obstacles ----------------------------------------------------------------------------


@dataclass(frozen=True)
class GeneratedObstacle:
    """One obstacle of a generated scene, as it is written to the file.

    Parameters
    ----------
    name : str
        Its ``name`` in the file.
    shape : {"circle", "rectangle", "polygon", "enclosure"}
        Its ``shape`` in the file.
    material : str
        Its ``material``: a role of the file's ``[roles]`` (the tank's wall: ``"glass"``).
    values : tuple of (str, object)
        The shape's keys in file order, lengths in metres on the 0.1 mm grid: ``center`` and
        ``radius``; ``x`` and ``y``; ``points``; ``x``, ``y`` and ``thickness``.
    fixed : bool, default False
        Part of the frame (barricade, corridor wall, tank), not drawn at random.
    side : {"lower", "upper"}, optional
        For walls and the objects that stand on them: which wall. An object is one body with
        its own wall, and the gap rule does not apply between them.
    panel_size : float, optional
        Its ``panel_size`` in the file, m.
    """

    name: str
    shape: str
    material: str
    values: tuple[tuple[str, object], ...]
    fixed: bool = False
    side: str | None = None
    panel_size: float | None = None

    def value(self, key: str) -> object:
        """The value of one key of :attr:`values`.

        Parameters
        ----------
        key : str
            E.g. ``"center"``.

        Returns
        -------
        object
        """
        return dict(self.values)[key]

    @property
    def core(self) -> tuple[shapely.Geometry, float]:
        """``(geometry, inflate)``: the obstacle is ``geometry`` grown by ``inflate`` (m).

        A circle is its centre grown by its radius (distances to it are exact); any other
        shape is its polygon, grown by nothing.
        """
        if self.shape == "circle":
            return Point(self.value("center")), float(self.value("radius"))
        if self.shape == "rectangle":
            (x0, x1), (y0, y1) = self.value("x"), self.value("y")
            return shapely.box(x0, y0, x1, y1), 0.0
        if self.shape == "polygon":
            return Polygon(self.value("points")), 0.0
        (x0, x1), (y0, y1) = self.value("x"), self.value("y")
        t = float(self.value("thickness"))
        outer = shapely.box(x0 - t, y0 - t, x1 + t, y1 + t)
        return Polygon(outer.exterior.coords, [shapely.box(x0, y0, x1, y1).exterior.coords]), 0.0

    @property
    def geometry(self) -> shapely.Geometry:
        """The cross-section as a shapely polygon (circles with 1,024 vertices on the curve)."""
        core, inflate = self.core
        return core.buffer(inflate, quad_segs=_QUAD_SEGS) if inflate > 0 else core

    def toml(self) -> str:
        """The obstacle's ``[[obstacle]]`` table.

        Returns
        -------
        str
            The table's lines, ending in a newline.
        """
        lines = ["[[obstacle]]", f"name = {json.dumps(self.name)}",
                 f"shape = {json.dumps(self.shape)}"]
        lines += [f"{key} = {_toml_value(value)}" for key, value in self.values]
        lines.append(f"material = {json.dumps(self.material)}")
        if self.panel_size is not None:
            lines.append(f"panel_size = {_fmt(self.panel_size)}")
        return "\n".join(lines) + "\n"


def _toml_value(value: object) -> str:
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return _fmt(float(value))


def _gap(a: GeneratedObstacle, b: GeneratedObstacle) -> float:
    (ga, ia), (gb, ib) = a.core, b.core
    return float(shapely.distance(ga, gb)) - ia - ib


def _counted(a: GeneratedObstacle, b: GeneratedObstacle) -> bool:
    """Whether the gap rule applies to a pair (not two frame parts, nor an object and its wall)."""
    if a.fixed and b.fixed:
        return False
    return not ((a.fixed or b.fixed) and a.side is not None and a.side == b.side)


def passable(geometries: Iterable[shapely.Geometry], *, start_x: float, finish_x: float,
             half_width: float, clearance: float) -> bool:
    """Whether a disc of radius ``clearance`` can go from the start line to the finish line.

    The course is ``start_x ≤ x ≤ finish_x``, ``|y| ≤ half_width`` (where the disc's centre may
    go); the obstacles are grown by ``clearance`` (plus 10 µm, so that the check errs on the
    safe side of shapely's polygonal circles) and taken away from it. The course is passable
    when one piece of what is left touches both lines.

    Parameters
    ----------
    geometries : iterable of shapely geometry
        The obstacles' cross-sections, m.
    start_x, finish_x : float
        The start and finish lines, m (``finish_x > start_x``).
    half_width : float
        Half-width of the course, m.
    clearance : float
        The disc's radius: the vehicle's radius plus any margin to keep, m.

    Returns
    -------
    bool

    Raises
    ------
    ParameterError
        ``finish_x`` not beyond ``start_x``, ``half_width`` not positive or ``clearance``
        negative.
    """
    start_x, finish_x = float(start_x), float(finish_x)
    if not finish_x > start_x:
        raise ParameterError("finish_x", finish_x, f"must be greater than start_x={start_x}")
    w = check_positive("half_width", half_width)
    grow = check_nonnegative("clearance", clearance) + _TOLERANCE
    course = shapely.box(start_x, -w, finish_x, w)
    grown = [shapely.buffer(g, grow, quad_segs=_QUAD_SEGS) for g in geometries]
    free = course.difference(shapely.union_all(grown)) if grown else course
    start = LineString([(start_x, -w), (start_x, w)])
    finish = LineString([(finish_x, -w), (finish_x, w)])
    parts = getattr(free, "geoms", (free,))
    return any(isinstance(p, Polygon) and not p.is_empty and p.intersects(start)
               and p.intersects(finish) for p in parts)


# -- the result -----------------------------------------------------------------------------


@dataclass(frozen=True)
class GeneratedScene:
    """A drawn scene: its obstacles, the parameters that drew it and what it came out as.

    Parameters
    ----------
    kind : {"field", "corridor"}
        What was drawn.
    seed : int
        The seed of the generator.
    parameters : mapping
        Every parameter of :func:`generate_scene`, resolved (defaults filled in, lengths on the
        0.1 mm grid), in the order the file's header lists them.
    roles : tuple of (str, str)
        The file's ``[roles]``: role → material.
    obstacles : tuple of GeneratedObstacle
        The frame (barricades or walls, the tank) first, then the drawn obstacles by x.
    start_x, band_start, finish_x : float
        The start line, where the obstacles begin, and the finish line (a scenario's
        ``finish_x``), m.
    half_width : float
        Half-width of the course (the barricades' or walls' inner faces), m.
    narrowest_gap : float or None
        The narrowest water gap the gap rule counts, m (None without drawn obstacles).
    attempts : int
        Layouts drawn until one kept every rule.
    """

    kind: str
    seed: int
    parameters: Mapping[str, object]
    roles: tuple[tuple[str, str], ...]
    obstacles: tuple[GeneratedObstacle, ...]
    start_x: float
    band_start: float
    finish_x: float
    half_width: float
    narrowest_gap: float | None
    attempts: int

    @property
    def drawn(self) -> tuple[GeneratedObstacle, ...]:
        """The drawn obstacles (not the frame)."""
        return tuple(o for o in self.obstacles if not o.fixed)

    @property
    def count(self) -> int:
        """How many obstacles were drawn."""
        return len(self.drawn)

    @property
    def area(self) -> float:
        """Area of the obstacle band, m²: its length times ``2 half_width``."""
        return (self.finish_x - self.band_start) * 2 * self.half_width

    @property
    def density(self) -> float:
        """Drawn obstacles per m² of the band."""
        return self.count / self.area

    @property
    def name(self) -> str:
        """The scene's ``name``."""
        p = self.parameters
        return f"random-{self.kind}-{p['scale']}-{p['materials']}-seed{self.seed}"

    def command(self) -> list[str]:
        """The ``electrolocation scene generate`` arguments that draw this scene again.

        Every parameter is spelled out, so the command gives the same file whatever the
        defaults become.

        Returns
        -------
        list of str
            The arguments after ``electrolocation`` (without ``--out``).
        """
        p = self.parameters
        args = ["scene", "generate", self.kind, "--seed", str(self.seed),
                "--scale", str(p["scale"]), "--materials", str(p["materials"]),
                "--radius-min", _fmt(p["radius_min"]), "--radius-max", _fmt(p["radius_max"])]
        if p.get("radius_step") is not None:
            args += ["--radius-step", _fmt(p["radius_step"])]
        if p["count"] is not None:
            args += ["--count", str(p["count"])]
        elif isinstance(p["density"], tuple):
            args += ["--density", ":".join(_fmt(v) for v in p["density"])]
        else:
            args += ["--density", _fmt(p["density"])]
        cap = p["max_narrowest_gap"]
        args += ["--min-gap", _fmt(p["min_gap"]), "--max-narrowest-gap",
                 "none" if math.isinf(cap) else _fmt(cap), "--length", _fmt(p["length"]),
                 "--half-width", _fmt(p["half_width"])]
        if not p["barricades"]:
            args.append("--no-barricades")
        args += ["--sensor-radius", _fmt(p["sensor_radius"]), "--margin", _fmt(p["margin"]),
                 "--attempts", str(p["attempts"])]
        return args

    def summary(self) -> str:
        """One line: what was drawn, its density and narrowest gap.

        Returns
        -------
        str
        """
        what = "cylinders" if self.kind == "field" else "obstacles"
        gap = "none" if self.narrowest_gap is None else f"{self.narrowest_gap:.4f} m"
        return (f"{self.kind} ({self.parameters['scale']}, {self.parameters['materials']}): "
                f"{self.count} {what}, {self.density:.3f} per m² over "
                f"{self.finish_x - self.band_start:.4g} m × {2 * self.half_width:.4g} m, "
                f"narrowest water gap {gap} (min_gap {_fmt(self.parameters['min_gap'])} m); "
                f"start x = {_fmt(self.start_x)} m, finish x = {_fmt(self.finish_x)} m")

    def scene(self) -> Scene:
        """The drawn scene, read as its file would be (no file written).

        Returns
        -------
        Scene
            :func:`~electrolocation.scene.files.parse_scene` of :meth:`toml`.
        """
        from .files import parse_scene

        return parse_scene(tomllib.loads(self.toml()), source=f"{self.name} (generated)")

    def toml(self) -> str:
        """The scene file: a comment header with the parameters and the seed, then the scene.

        Returns
        -------
        str
            The file's text (UTF-8, newline line ends).
        """
        p = self.parameters
        clearance = p["sensor_radius"] + p["margin"]
        what = ("obstacle field: cylinders between two barricades" if self.kind == "field"
                else "cluttered corridor: walls lined with blocks and wedges, free cylinders")
        header = [
            f"# Random {what}.",
            f"# Drawn by `electrolocation scene generate` (generator version "
            f"{GENERATOR_VERSION}); the same command gives this file byte for byte:",
            "#   electrolocation " + " ".join(self.command()) + " --out FILE",
            "# Parameters (lengths in m, density in obstacles per m² of the band):",
        ]
        header += [f"#   {key} = {_header_value(value)}" for key, value in p.items()]
        gap = "-" if self.narrowest_gap is None else _fmt(self.narrowest_gap)
        header += [
            f"# Result: {self.count} obstacles, density {self.density:.3f} per m² "
            f"(band x = {_fmt(self.band_start)} to {_fmt(self.finish_x)} m, |y| <= "
            f"{_fmt(self.half_width)} m), narrowest water gap {gap} m, attempt {self.attempts}.",
            f"# Course: start line x = {_fmt(self.start_x)} m, finish line x = "
            f"{_fmt(self.finish_x)} m (a scenario's finish_x).",
            f"# Passable by rule: every two bodies (obstacles, barricades or walls, tank) have "
            f">= {_fmt(p['min_gap'])} m of water",
            f"# between them (>= 2 x (sensor radius {_fmt(p['sensor_radius'])} + margin "
            f"{_fmt(p['margin'])})), and the course less the bodies grown",
            f"# by {_fmt(clearance)} m joins the start line to the finish line.",
            *_roles_note(self.kind, p["scale"]),
        ]
        description = (f"random {self.kind}, {p['scale']} scale, {p['materials']}, seed "
                       f"{self.seed}: {self.count} obstacles, {self.density:.3f} per m²")
        body = [
            f"name = {json.dumps(self.name)}",
            f"description = {json.dumps(description, ensure_ascii=False)}",
            "frequency = 100.0",
            'water = "water"',
            "",
            "[roles]",
            *(f"{role} = {json.dumps(material)}" for role, material in self.roles),
        ]
        tables = [o.toml() for o in self.obstacles]
        return "\n".join(header + body) + "\n\n" + "\n".join(tables)


def _header_value(value: object) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    if isinstance(value, int):
        return str(value)
    if isinstance(value, tuple):
        return "[" + ", ".join(_header_value(v) for v in value) + "]"
    return "none" if math.isinf(value) else _fmt(value)


def _roles_note(kind: str, scale: str) -> tuple[str, ...]:
    if kind == "field":
        walls = "lower_wall, upper_wall" if scale == "tank" else "lower, upper"
        return ("# Material roles: cylinders lower (centre y < 0), upper (y > 0), centre (y = 0); "
                f"barricades {walls};",
                "# mixed: the lower side conducting, the upper side insulating.")
    sides = "lower, upper" if scale == "tank" else "right (lower side), left (upper side)"
    return (f"# Material roles: walls and the objects standing on them {sides}; free cylinders "
            "middle;", "# mixed: the lower side conducting, the upper side insulating.")


# -- drawing ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Plan:
    """The resolved parameters in grid steps (ints) and what the layout needs."""

    kind: str
    scale: _Scale
    r_lo: int
    r_hi: int
    r_step: int  # radii drawn on this grid from r_lo (1: every 0.1 mm)
    min_gap: int
    half_width: int
    band_start: int
    finish: int
    walls: bool
    thickness: int
    lower_role: str
    upper_role: str
    free_role: str | None  # corridor: the free cylinders' role; field: by the sign of y


def _grid_interval(parameter: str, low: float, high: float) -> tuple[int, int]:
    lo, hi = math.ceil(low * _UNIT - 1e-6), math.floor(high * _UNIT + 1e-6)
    if lo > hi:  # an interval narrower than the grid: its value rounded
        lo = hi = _steps(low)
    if lo <= 0:
        raise ParameterError(parameter, low, "must be at least 0.1 mm")
    return lo, hi


def _density(density: object) -> float | tuple[float, float]:
    """One density, or a band ``(low, high)``, per m² (to four decimals)."""
    if not isinstance(density, (tuple, list)):
        return round(check_positive("density", density), 4)
    if len(density) != 2:
        raise ParameterError("density", density, "must be a number or (low, high) per m²")
    low, high = (round(check_positive("density", v), 4) for v in density)
    if high < low:
        raise ParameterError("density", density, "must be (low, high) with high >= low")
    return low, high


def _frame(plan: _Plan, start_x: float) -> list[GeneratedObstacle]:
    s = plan.scale
    frame: list[GeneratedObstacle] = []
    if s.tank is not None:
        inner, thickness = s.tank
        frame.append(GeneratedObstacle(
            "glass tank", "enclosure", "glass",
            (("x", (-inner, inner)), ("y", (-inner, inner)), ("thickness", thickness)),
            fixed=True, panel_size=0.03))
    if plan.walls:
        if s.walls_x is not None:
            x0, x1 = s.walls_x
        else:
            x0, x1 = start_x - s.lead, _metres(plan.finish) + s.lead
        w = _metres(plan.half_width)
        label = "barricade" if plan.kind == "field" else "wall"
        w_t = _metres(plan.half_width + plan.thickness)
        frame.append(GeneratedObstacle(
            f"lower {label}", "rectangle", plan.lower_role,
            (("x", (x0, x1)), ("y", (-w_t, -w))), fixed=True, side="lower",
            panel_size=s.wall_panel))
        frame.append(GeneratedObstacle(
            f"upper {label}", "rectangle", plan.upper_role,
            (("x", (x0, x1)), ("y", (w, w_t))), fixed=True, side="upper",
            panel_size=s.wall_panel))
    return frame


def _uniform_steps(rng: np.random.Generator, low: int, high: int, size: int | None = None):
    """Whole steps uniformly in ``[low, high]``."""
    return rng.integers(low, high + 1, size=size)


def _cylinder(rng: np.random.Generator, plan: _Plan, radius: int,
              ) -> tuple[np.ndarray, np.ndarray]:
    """Candidate centres (steps) of one cylinder: ``(x, y)`` arrays of length ``_BATCH``."""
    reach = plan.half_width - radius - (plan.min_gap if plan.walls else 0)
    x = _uniform_steps(rng, plan.band_start + radius, plan.finish - radius, _BATCH)
    y = _uniform_steps(rng, -reach, reach, _BATCH)
    return x, y


def _attached(rng: np.random.Generator, plan: _Plan, shape: str, size: int, lower: bool,
              ) -> list[tuple[tuple[int, int], ...]]:
    """Candidate outlines (steps) of a block or a wedge standing on one wall."""
    sign = -1 if lower else 1
    base = sign * (plan.half_width + plan.thickness // 2)  # inside the wall: one body with it
    depth = round(size * rng.uniform(1.0, 2.0))
    tip = sign * (plan.half_width - depth)
    if shape == "block":
        width = round(2 * size * rng.uniform(1.0, 2.0))
    else:
        width = round(2 * size * rng.uniform(1.5, 3.0))
        apex = round(width * rng.uniform(0.2, 0.8))
    x0 = _uniform_steps(rng, plan.band_start, plan.finish - width, _BATCH)
    if shape == "block":
        return [((x, base), (x + width, base), (x + width, tip), (x, tip)) for x in x0.tolist()]
    return [((x, base), (x + width, base), (x + apex, tip)) for x in x0.tolist()]


def _gaps_to(cores: np.ndarray, inflate: np.ndarray, body: GeneratedObstacle) -> np.ndarray:
    geometry, grow = body.core
    return shapely.distance(cores, geometry) - inflate - grow


def _place(rng: np.random.Generator, plan: _Plan, others: Sequence[GeneratedObstacle],
           ) -> GeneratedObstacle | None:
    """One obstacle at the first candidate that keeps the gap rule, or None if jammed."""
    if plan.kind == "field":
        shape = "cylinder"
    else:
        shape = ("cylinder", "block", "wedge")[int(rng.integers(3))]
    if plan.r_step == 1:
        size = int(_uniform_steps(rng, plan.r_lo, plan.r_hi))
    else:
        size = plan.r_lo + plan.r_step * int(
            _uniform_steps(rng, 0, (plan.r_hi - plan.r_lo) // plan.r_step))
    lower = bool(rng.integers(2)) if shape != "cylinder" else False
    side = ("lower" if lower else "upper") if shape != "cylinder" else None
    # an object and its own wall are one body: the gap rule does not apply between them
    others = [b for b in others if not (b.fixed and side is not None and b.side == side)]
    gap = plan.min_gap / _UNIT
    circles = [b for b in others if b.shape == "circle"] if shape == "cylinder" else []
    rest = [b for b in others if not circles or b.shape != "circle"]
    if circles:  # cylinder to cylinder: exact distances between centres, in NumPy
        centres = np.array([b.value("center") for b in circles])
        reach = np.array([b.value("radius") for b in circles]) + size / _UNIT + gap
    for _ in range(_BATCHES):
        if shape == "cylinder":
            x, y = _cylinder(rng, plan, size)
            points = np.column_stack([x, y]) / _UNIT
            ok = np.ones(len(points), dtype=bool)
            if circles:
                distance = np.hypot(points[:, None, 0] - centres[None, :, 0],
                                    points[:, None, 1] - centres[None, :, 1])
                ok = np.all(distance >= reach[None, :], axis=1)
            cores = shapely.points(points)
            inflate = np.full(len(x), size / _UNIT)
        else:
            outlines = _attached(rng, plan, shape, size, lower)
            cores = shapely.polygons([[(a / _UNIT, b / _UNIT) for a, b in o] for o in outlines])
            inflate = np.zeros(len(outlines))
            ok = np.ones(len(cores), dtype=bool)
        for body in rest:
            if not ok.any():
                break
            ok &= _gaps_to(cores, inflate, body) >= gap
        if not ok.any():
            continue
        i = int(np.argmax(ok))
        if shape == "cylinder":
            return GeneratedObstacle(
                "", "circle", _cylinder_role(plan, int(y[i])),
                (("center", (_metres(x[i]), _metres(y[i]))), ("radius", _metres(size))))
        points = tuple((_metres(a), _metres(b)) for a, b in outlines[i])
        role = plan.lower_role if lower else plan.upper_role
        values = ((("x", (points[0][0], points[1][0])),
                   ("y", tuple(sorted((points[0][1], points[2][1])))))
                  if shape == "block" else (("points", points),))
        return GeneratedObstacle(shape, "rectangle" if shape == "block" else "polygon", role,
                                 values, side=side)
    return None


def _cylinder_role(plan: _Plan, y: int) -> str:
    if plan.free_role is not None:
        return plan.free_role
    return "lower" if y < 0 else "upper" if y > 0 else "centre"


def _narrowest(bodies: Sequence[GeneratedObstacle]) -> float | None:
    gaps = [_gap(a, b) for i, a in enumerate(bodies) for b in bodies[i + 1:] if _counted(a, b)]
    return min(gaps) if gaps else None


def _named(drawn: list[GeneratedObstacle]) -> list[GeneratedObstacle]:
    def key(o: GeneratedObstacle) -> tuple[float, float]:
        core, inflate = o.core
        xmin, ymin, _, _ = core.bounds
        return xmin - inflate, ymin - inflate

    named = []
    for index, o in enumerate(sorted(drawn, key=key), start=1):
        label = {"circle": "cylinder", "rectangle": "block", "polygon": "wedge"}[o.shape]
        named.append(GeneratedObstacle(f"{label} {index}", o.shape, o.material, o.values,
                                       side=o.side))
    return named


def generate_scene(
    kind: str = "field", *, seed: int, scale: str = "1m", materials: str = "conductive",
    radius_min: float | None = None, radius_max: float | None = None,
    radius_step: float | None = None,
    density: float | tuple[float, float] | None = None, count: int | None = None,
    min_gap: float | None = None, max_narrowest_gap: float | None = None,
    length: float | None = None, barricades: bool = True, half_width: float | None = None,
    sensor_radius: float | None = None, margin: float | None = None, attempts: int = 200,
) -> GeneratedScene:
    """Draw a random obstacle field or cluttered corridor that keeps the passability rule.

    See the module notes for the rule. Defaults depend on the scale
    (:func:`generator_defaults`); every length given is taken to the nearest 0.1 mm.

    Parameters
    ----------
    kind : {"field", "corridor"}, default "field"
        ``"field"``: cylinders between two barricades (``obstacle-field``, ``tank-field``).
        ``"corridor"``: two walls, each lined with blocks and wedges standing on it, and free
        cylinders between them (``curved-corridor``, ``tank-corridor``); a third of the
        obstacles of each kind on average.
    seed : int
        Seed of the one :class:`numpy.random.Generator` every draw comes from (>= 0).
    scale : {"1m", "tank"}, default "1m"
        Chapter 4's simulations (sensor radius 7.5 cm, start x = 0, band from x = 0.4 m,
        finish x = 4.0 m, barricades 1.9 m apart) or Chapter 5's tank (sensor radius
        3.75 cm, start x = -0.5 m, band from x = -0.4 m, finish x = 0.45 m, barricades 0.94 m
        apart, inside the glass tank).
    materials : {"conductive", "insulating", "mixed"}, default "conductive"
        The material case: the file's ``[roles]`` (the built-in scenarios' materials; mixed:
        the lower side conducting, the upper side insulating).
    radius_min, radius_max : float, optional
        Range of the cylinders' radii, m (corridors: also the size of blocks and wedges);
        drawn uniformly. Default 0.06-0.14 m at 1 m scale; 0.075 m (fields) and
        0.0375-0.075 m (corridors) in the tank.
    radius_step : float, optional
        Draw the radii from the grid ``radius_min + k · radius_step`` (``k`` uniform over the
        grid points up to ``radius_max``) instead of every 0.1 mm, m. A few distinct radii let
        models that tabulate each cylinder kind once (``scene_model = "superposed"``) share
        tables across many fields. Default: every 0.1 mm.
    density : float or (float, float), optional
        Obstacles per m² of the band (its length times ``2 half_width``): one value (the
        nearest whole count), or a band ``(low, high)`` from whose whole counts one is drawn
        uniformly (an error if it holds none). Default: fields 1.1-2.2 per m² at 1 m scale
        (the built-in field has 2.2), 4.4-8.8 in the tank; corridors 0.75-1.5 and 4-8.
    count : int, optional
        How many obstacles, instead of ``density``.
    min_gap : float, optional
        The narrowest water gap allowed between any two obstacles, and between an obstacle
        and a barricade, wall or the tank, m; at least ``2 (sensor_radius + margin)``, the
        default (0.25 m at 1 m scale, 0.1 m in the tank).
    max_narrowest_gap : float, optional
        Redraw layouts whose narrowest gap is wider than this, m (``math.inf``: never).
        Default 0.4 m at 1 m scale, 0.2 m in the tank.
    length : float, optional
        Length of the band holding the obstacles, m: it ends at the finish line. Default
        3.6 m (1 m scale), 0.85 m (tank; at most 0.9 m, the barricades' extent).
    barricades : bool, default True
        Fields: the two barricades at ``y = ±half_width``; without them the obstacles still
        keep to ``|y| <= half_width``. Corridors always have their walls.
    half_width : float, optional
        The barricades' (corridor walls') inner faces at ``y = ±half_width``, m. Default 0.95
        (field) and 0.45 (corridor) at 1 m scale; 0.47 and 0.25 in the tank.
    sensor_radius : float, optional
        The vehicle's radius, m (default the scale's sensor: 0.075 or 0.0375).
    margin : float, optional
        Clearance to keep on each side of the vehicle in the narrowest gap, m (default 0.05 at
        1 m scale, 0.0125 in the tank).
    attempts : int, default 200
        Layouts to draw before giving up.

    Returns
    -------
    GeneratedScene

    Raises
    ------
    ParameterError
        Naming the parameter: a value out of range, a combination that leaves no room, or no
        layout keeping the rules in ``attempts`` (naming ``density``/``count``,
        ``max_narrowest_gap`` or ``min_gap``, whichever failed most).
    """
    plan, parameters = _resolve(
        kind, seed=seed, scale=scale, materials=materials, radius_min=radius_min,
        radius_max=radius_max, radius_step=radius_step, density=density, count=count,
        min_gap=min_gap,
        max_narrowest_gap=max_narrowest_gap, length=length, barricades=barricades,
        half_width=half_width, sensor_radius=sensor_radius, margin=margin, attempts=attempts)
    rng = np.random.default_rng(np.random.SeedSequence(parameters["seed"]))
    drawn_count = _count(rng, plan, parameters)
    s = plan.scale
    frame = _frame(plan, s.start_x)
    amount = "density" if parameters["count"] is None else "count"
    failures = {amount: 0, "max_narrowest_gap": 0, "min_gap": 0}
    for attempt in range(1, parameters["attempts"] + 1):
        layout = _layout(rng, plan, frame, drawn_count)
        if layout is None:
            failures[amount] += 1
            continue
        bodies = frame + _named(layout)
        narrowest = _narrowest(bodies) if layout else None
        if narrowest is not None and narrowest > parameters["max_narrowest_gap"]:
            failures["max_narrowest_gap"] += 1
            continue
        if not passable([b.geometry for b in bodies], start_x=s.start_x,
                        finish_x=_metres(plan.finish), half_width=_metres(plan.half_width),
                        clearance=parameters["sensor_radius"] + parameters["margin"]):
            failures["min_gap"] += 1
            continue
        return GeneratedScene(
            kind=plan.kind, seed=parameters["seed"], parameters=parameters,
            roles=s.cases[plan.kind][parameters["materials"]], obstacles=tuple(bodies),
            start_x=s.start_x, band_start=_metres(plan.band_start),
            finish_x=_metres(plan.finish), half_width=_metres(plan.half_width),
            narrowest_gap=narrowest, attempts=attempt)
    worst = max(failures, key=failures.get)
    gap = _fmt(parameters["min_gap"])
    reasons = {
        amount: f"could not place {drawn_count} obstacles with min_gap = {gap} m between them",
        "max_narrowest_gap": "no layout had its narrowest gap within "
                             f"{_fmt(parameters['max_narrowest_gap'])} m",
        "min_gap": "no layout left a passable course",
    }
    tally = ", ".join(f"{k} {v}" for k, v in failures.items())
    raise ParameterError(worst, parameters[worst],
                         f"{reasons[worst]} in {parameters['attempts']} attempts (failures: "
                         f"{tally}); lower the {amount} or min_gap, or allow more attempts")


def _length(name: str, value: float | None, default: float) -> int:
    """A length parameter (or its default) in whole 0.1 mm steps, at least one."""
    steps = _steps(default if value is None else check_positive(name, value))
    if steps <= 0:
        raise ParameterError(name, value, "must be at least 0.1 mm")
    return steps


def _cap(max_narrowest_gap: float | None, default: float, gap: int) -> float:
    if max_narrowest_gap is None:
        cap = _metres(_steps(default))
    elif isinstance(max_narrowest_gap, (int, float)) and max_narrowest_gap == math.inf:
        cap = math.inf
    else:
        cap = _metres(_steps(check_positive("max_narrowest_gap", max_narrowest_gap)))
    if cap < _metres(gap):
        raise ParameterError("max_narrowest_gap", max_narrowest_gap,
                             f"must be at least min_gap = {_fmt(_metres(gap))} m")
    return cap


def _radii(kind: str, s: _Scale, radius_min: float | None, radius_max: float | None,
           ) -> tuple[int, int]:
    low = s.radius[kind][0] if radius_min is None else check_positive("radius_min", radius_min)
    high = s.radius[kind][1] if radius_max is None else check_positive("radius_max", radius_max)
    if radius_max is None and low > high:  # only the lower end given: a range from it
        high = low
    if radius_min is None and low > high:
        low = high
    if high < low:
        raise ParameterError("radius_max", radius_max,
                             f"must be at least radius_min = {_fmt(low)} m")
    return _grid_interval("radius_min", low, high)


def _resolve(kind: str, *, seed: int, scale: str, materials: str, radius_min: float | None,
             radius_max: float | None, radius_step: float | None, density: object,
             count: int | None,
             min_gap: float | None, max_narrowest_gap: float | None, length: float | None,
             barricades: bool, half_width: float | None, sensor_radius: float | None,
             margin: float | None, attempts: int) -> tuple[_Plan, Mapping[str, object]]:
    """Check every parameter (naming it) and resolve the defaults: the plan and the record."""
    kind = check_choice("kind", kind, KINDS)
    scale = check_choice("scale", scale, SCALES)
    materials = check_choice("materials", materials, MATERIAL_CASES)
    seed = check_int_at_least("seed", seed, 0)
    attempts = check_int_at_least("attempts", attempts, 1)
    if not isinstance(barricades, bool):
        raise ParameterError("barricades", barricades, "must be true or false")
    if kind == "corridor" and not barricades:
        raise ParameterError("barricades", barricades,
                             "a corridor's walls are its sides: it always has them")
    s = _SCALES[scale]
    vehicle = _length("sensor_radius", sensor_radius, s.sensor_radius)
    keep = _steps(s.margin if margin is None else check_nonnegative("margin", margin))
    floor_gap = 2 * (vehicle + keep)
    gap = _length("min_gap", min_gap, _metres(floor_gap))
    if gap < floor_gap:
        raise ParameterError("min_gap", min_gap,
                             f"must be at least the vehicle's diameter plus a margin on each "
                             f"side, 2 × (sensor_radius + margin) = {_fmt(_metres(floor_gap))} m,"
                             " so that every gap is passable")
    cap = _cap(max_narrowest_gap, s.narrowest, gap)
    r_lo, r_hi = _radii(kind, s, radius_min, radius_max)
    r_step = 1 if radius_step is None else _length("radius_step", radius_step, radius_step)
    w = _length("half_width", half_width, s.half_width[kind])
    band = _length("length", length, s.length)
    band_start = _steps(s.band_start)
    if s.max_finish is not None and band_start + band > _steps(s.max_finish):
        raise ParameterError("length", length, f"at {scale} scale the band (from x = "
                             f"{_fmt(s.band_start)} m) must end by x = {_fmt(s.max_finish)} m, "
                             f"inside the barricades' extent: at most "
                             f"{_fmt(s.max_finish - s.band_start)} m")
    widest = (6 if kind == "corridor" else 2) * r_hi  # a wedge's base is up to 6 sizes
    if band < widest:
        raise ParameterError("length", length, f"must be at least {_fmt(_metres(widest))} m to "
                             f"hold the largest obstacle (radius_max = {_fmt(_metres(r_hi))} m)")
    thickness = _steps(s.thickness[kind])
    room = r_hi + (gap if barricades else 0)
    if w < room:
        raise ParameterError("half_width", half_width,
                             f"must be at least radius_max{' + min_gap' if barricades else ''} "
                             f"= {_fmt(_metres(room))} m to leave room for a cylinder")
    if s.tank is not None:
        inner = _steps(s.tank[0])
        outer = w + (thickness if barricades else 0)
        if outer > inner - gap:
            raise ParameterError("half_width", half_width,
                                 f"must leave min_gap = {_fmt(_metres(gap))} m to the tank's "
                                 f"wall at y = ±{_fmt(s.tank[0])} m: at most "
                                 f"{_fmt(_metres(inner - gap - outer + w))} m")
    if count is not None and density is not None:
        raise ParameterError("count", count, "give count or density, not both")
    if count is not None:
        count = check_int_at_least("count", count, 0)
        density = None
    else:
        density = _density(s.density[kind] if density is None else density)
    lower_role, upper_role = s.wall_roles[kind]
    plan = _Plan(kind=kind, scale=s, r_lo=r_lo, r_hi=r_hi, r_step=r_step, min_gap=gap, half_width=w,
                 band_start=band_start, finish=band_start + band, walls=barricades,
                 thickness=thickness, lower_role=lower_role, upper_role=upper_role,
                 free_role="middle" if kind == "corridor" else None)
    step = {} if radius_step is None else {"radius_step": _metres(r_step)}  # only when given
    parameters = MappingProxyType({
        "kind": kind, "seed": seed, "scale": scale, "materials": materials,
        "radius_min": _metres(r_lo), "radius_max": _metres(r_hi), **step, "density": density,
        "count": count, "min_gap": _metres(gap), "max_narrowest_gap": cap,
        "length": _metres(band), "barricades": barricades, "half_width": _metres(w),
        "sensor_radius": _metres(vehicle), "margin": _metres(keep), "attempts": attempts,
    })
    return plan, parameters


def _count(rng: np.random.Generator, plan: _Plan, parameters: Mapping[str, object]) -> int:
    """How many obstacles to draw: the count, the nearest to a density, or one from a band."""
    density = parameters["density"]
    if density is None:
        return int(parameters["count"])
    area = _metres(plan.finish - plan.band_start) * 2 * _metres(plan.half_width)
    if not isinstance(density, tuple):
        return round(density * area)
    low = math.ceil(density[0] * area - 1e-9)
    high = math.floor(density[1] * area + 1e-9)
    if low > high:
        raise ParameterError("density", density, f"no whole number of obstacles in the band's "
                             f"{area:.4g} m² has a density in this range")
    return int(_uniform_steps(rng, low, high))


def _layout(rng: np.random.Generator, plan: _Plan, frame: Sequence[GeneratedObstacle],
            count: int) -> list[GeneratedObstacle] | None:
    placed: list[GeneratedObstacle] = []
    for _ in range(count):
        body = _place(rng, plan, [*frame, *placed])
        if body is None:
            return None
        placed.append(body)
    return placed
