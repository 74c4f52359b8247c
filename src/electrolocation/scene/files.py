"""TOML scene files and the scenes shipped with the package.

A scene file (see ``docs/solver.md`` for the full format and examples)::

    name = "plates-tunnel"
    frequency = 100.0             # Hz
    material_set = "presets"      # or "table-4.2"
    water = "water"               # a material name, or an inline table

    [[obstacle]]
    name = "upper plate"
    shape = "rectangle"           # rectangle, wall, circle, ellipse, polygon, enclosure
    x = [-1.5, 1.5]
    y = [0.15, 0.16]
    material = "aluminium"

Every table is checked: unknown keys are rejected with the nearest valid key, values are checked
for type and range, and every error names the file, the key (``obstacle[1].radius``) and the
value. Relative ``file`` paths of ``[[bitmap]]`` entries are relative to the scene file.

Material roles let one geometry serve several material cases: a ``[roles]`` table maps role
names to materials (``left = "aluminium"``), obstacles name a role as their ``material``, and
:func:`load_scene` (or a scenario's ``environment.roles``) can reassign roles without editing the
file — e.g. the same corridor all conducting, all insulating, or conducting on one side only.
"""

from __future__ import annotations

import dataclasses
import sys
from collections.abc import Callable, Mapping
from importlib import resources
from pathlib import Path

from .._validation import check_choice, closest
from ..errors import ConfigError, ElectrolocationError, UnknownNameError
from ..materials import Material, get_material
from . import builders
from .bitmap import obstacles_from_bitmap
from .obstacle import Obstacle
from .scene import DEFAULT_FREQUENCY, Scene

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["SHAPE_KEYS", "load_scene", "parse_scene", "shipped_scenes"]

_TOP_KEYS = ("name", "description", "frequency", "material_set", "water", "materials",
             "roles", "obstacle", "bitmap")
_COMMON_KEYS = ("shape", "name", "material", "perfect_conductor", "panel_size")
#: Keys of each obstacle shape, beyond ``shape``, ``name``, ``material``, ``perfect_conductor``.
SHAPE_KEYS = {
    "rectangle": ("x", "y", "angle"),
    "wall": ("start", "end", "thickness"),
    "circle": ("center", "radius"),
    "ellipse": ("center", "semi_axes", "angle"),
    "polygon": ("points", "holes"),
    "enclosure": ("x", "y", "thickness"),
}
_REQUIRED = {
    "rectangle": ("x", "y"), "wall": ("start", "end", "thickness"),
    "circle": ("center", "radius"), "ellipse": ("center", "semi_axes"),
    "polygon": ("points",), "enclosure": ("x", "y", "thickness"),
}
_BITMAP_KEYS = ("file", "scale", "material", "origin", "threshold", "min_area", "simplify",
                "name", "perfect_conductor")
_MATERIAL_KEYS = ("name", "conductivity", "relative_permittivity")


class _Table:
    """A TOML table being read, remembering the file and the dotted key path."""

    def __init__(self, source: str, path: str, data: object) -> None:
        self.source = source
        self.path = path
        if not isinstance(data, Mapping):
            raise ConfigError(source, path, f"must be a table, got {type(data).__name__}")
        self.data = data

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str) -> ConfigError:
        value = self.data.get(name)
        return ConfigError(self.source, self.key(name), f"{value!r}: {message}")

    def reject_unknown(self, allowed: tuple[str, ...], what: str) -> None:
        for name in self.data:
            if name not in allowed:
                hint = closest(name, allowed)
                suggestion = f"; did you mean {hint!r}?" if hint else ""
                raise ConfigError(
                    self.source, self.key(name),
                    f"unknown key for {what} (valid: {', '.join(allowed)}){suggestion}",
                )

    def require(self, names: tuple[str, ...], what: str) -> None:
        for name in names:
            if name not in self.data:
                raise ConfigError(self.source, self.key(name), f"missing (required for {what})")

    def number(self, name: str, default: float | None = None) -> float | None:
        if name not in self.data:
            return default
        value = self.data[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(name, "must be a number")
        return float(value)

    def text(self, name: str, default: str | None = None) -> str | None:
        if name not in self.data:
            return default
        if not isinstance(self.data[name], str):
            raise self.error(name, "must be a string")
        return self.data[name]

    def flag(self, name: str) -> bool | None:
        if name not in self.data:
            return None
        if not isinstance(self.data[name], bool):
            raise self.error(name, "must be true or false")
        return self.data[name]

    def raw(self, name: str, default: object = None) -> object:
        return self.data.get(name, default)


def _material(table: _Table, name: str, custom: Mapping[str, Material], material_set: str,
              default: str | None = None) -> Material:
    spec = table.raw(name, default)
    if spec is None:
        raise ConfigError(table.source, table.key(name), "missing (a material name or table)")
    if isinstance(spec, str):
        if spec in custom:
            return custom[spec]
        try:
            return get_material(spec, material_set=material_set)
        except UnknownNameError as error:
            choices = sorted({*error.choices, *custom})
            hint = closest(spec, choices)
            suggestion = f"; did you mean {hint!r}?" if hint else ""
            raise ConfigError(
                table.source, table.key(name),
                f"{spec!r}: unknown material in {material_set!r} (valid: {', '.join(choices)})"
                f"{suggestion}",
            ) from None
    inline = _Table(table.source, table.key(name), spec)
    return _material_table(inline, default_name=f"{table.path or 'water'} material")


def _material_table(table: _Table, default_name: str) -> Material:
    table.reject_unknown(_MATERIAL_KEYS, "a material")
    table.require(("conductivity",), "a material")
    try:
        return Material(
            table.text("name", default_name),
            table.number("conductivity"),
            table.number("relative_permittivity", 1.0),
        )
    except ElectrolocationError as error:
        raise ConfigError(table.source, table.path, str(error)) from None


def _call(table: _Table, build: Callable[[], object]) -> object:
    try:
        return build()
    except ConfigError:
        raise
    except ElectrolocationError as error:
        raise ConfigError(table.source, table.path, str(error)) from None


def _obstacle(table: _Table, material: Material) -> Obstacle:
    shape = table.text("shape")
    if shape is None:
        raise ConfigError(table.source, table.key("shape"),
                          f"missing (one of {', '.join(SHAPE_KEYS)})")
    if shape not in SHAPE_KEYS:
        hint = closest(shape, SHAPE_KEYS)
        suggestion = f"; did you mean {hint!r}?" if hint else ""
        raise table.error("shape", f"unknown shape (valid: {', '.join(SHAPE_KEYS)}){suggestion}")
    table.reject_unknown(_COMMON_KEYS + SHAPE_KEYS[shape], f"a {shape}")
    table.require(_REQUIRED[shape], f"a {shape}")
    for key in ("radius", "thickness", "angle", "panel_size"):
        table.number(key)  # type check before the builder sees it
    name = table.text("name", "")
    flag = table.flag("perfect_conductor")
    get = table.raw
    makers = {
        "rectangle": lambda: builders.rectangle(get("x"), get("y"), material, name,
                                                angle=table.number("angle", 0.0),
                                                perfect_conductor=flag),
        "wall": lambda: builders.wall(get("start"), get("end"), table.number("thickness"),
                                      material, name, perfect_conductor=flag),
        "circle": lambda: builders.circle(get("center"), table.number("radius"), material, name,
                                          perfect_conductor=flag),
        "ellipse": lambda: builders.ellipse(get("center"), get("semi_axes"), material, name,
                                            angle=table.number("angle", 0.0),
                                            perfect_conductor=flag),
        "polygon": lambda: builders.polygon(get("points"), material, name,
                                            holes=get("holes", ()), perfect_conductor=flag),
        "enclosure": lambda: builders.enclosure(get("x"), get("y"), table.number("thickness"),
                                                material, name or "tank wall",
                                                perfect_conductor=flag),
    }
    obstacle = _call(table, makers[shape])
    size = table.number("panel_size")
    if size is None:
        return obstacle
    return _call(table, lambda: dataclasses.replace(obstacle, panel_size=size))


def _bitmaps(table: _Table, material: Material, base: Path | None) -> tuple[Obstacle, ...]:
    table.reject_unknown(_BITMAP_KEYS, "a bitmap")
    table.require(("file", "scale", "material"), "a bitmap")
    path = Path(table.text("file"))
    if not path.is_absolute() and base is not None:
        path = base / path
    return _call(table, lambda: obstacles_from_bitmap(
        path, scale=table.number("scale"), material=material,
        origin=table.raw("origin", (0.0, 0.0)), threshold=table.number("threshold", 0.5),
        min_area=table.number("min_area"), simplify=table.number("simplify"),
        name=table.text("name", path.stem), perfect_conductor=table.flag("perfect_conductor"),
    ))


def _array_of_tables(top: _Table, name: str) -> list[_Table]:
    entries = top.raw(name, [])
    if not isinstance(entries, list):
        raise top.error(name, f"must be an array of tables ([[{name}]])")
    return [_Table(top.source, f"{name}[{i}]", entry) for i, entry in enumerate(entries)]


def _roles(top: _Table, custom: Mapping[str, Material], material_set: str,
           overrides: Mapping[str, object]) -> dict[str, Material]:
    declared = top.raw("roles", {})
    if not isinstance(declared, Mapping):
        raise top.error("roles", "must be a table of role = material")
    for role in overrides:
        if role not in declared:
            names = sorted(declared)
            hint = closest(str(role), names)
            suggestion = f"; did you mean {hint!r}?" if hint else ""
            raise ConfigError(top.source, f"roles.{role}",
                              f"no such material role (the scene has: {', '.join(names) or 'none'})"
                              f"{suggestion}")
    table = _Table(top.source, "roles", {**declared, **overrides})
    return {role: _material(table, role, custom, material_set) for role in table.data}


def parse_scene(data: Mapping[str, object], *, source: str = "<scene>",
                base: Path | None = None, roles: Mapping[str, object] | None = None) -> Scene:
    """Build a :class:`Scene` from the parsed contents of a scene file.

    Parameters
    ----------
    data : mapping
        The TOML document as a dictionary.
    source : str
        Name of the file, for error messages.
    base : pathlib.Path, optional
        Folder that relative bitmap paths are relative to.
    roles : mapping, optional
        Material for some of the file's ``[roles]`` (a material name or a table).

    Raises
    ------
    ConfigError
        Naming the file, the key and the value, for any problem.
    """
    top = _Table(source, "", data)
    top.reject_unknown(_TOP_KEYS, "a scene")
    material_set = top.text("material_set", "presets")
    try:
        check_choice("material_set", material_set, ("presets", "table-4.2"))
    except UnknownNameError as error:
        raise ConfigError(source, "material_set", str(error)) from None
    custom: dict[str, Material] = {}
    materials = _Table(source, "materials", top.raw("materials", {}))
    for key, spec in materials.data.items():
        custom[key] = _material_table(_Table(source, f"materials.{key}", spec), key)
    custom.update(_roles(top, dict(custom), material_set, roles or {}))
    water = _material(top, "water", custom, material_set, default="water")
    obstacles: list[Obstacle] = []
    for table in _array_of_tables(top, "obstacle"):
        obstacles.append(_obstacle(table, _material(table, "material", custom, material_set)))
    for table in _array_of_tables(top, "bitmap"):
        obstacles.extend(_bitmaps(table, _material(table, "material", custom, material_set),
                                  base))
    frequency = top.number("frequency", DEFAULT_FREQUENCY)
    return _call(top, lambda: Scene(tuple(obstacles), water, frequency,
                                    top.text("name", source), material_set))


def _shipped() -> resources.abc.Traversable:
    return resources.files("electrolocation") / "scenes"


def shipped_scenes() -> list[str]:
    """Names of the scenes shipped with the package (``src/electrolocation/scenes/*.toml``)."""
    return sorted(p.name[:-5] for p in _shipped().iterdir() if p.name.endswith(".toml"))


def load_scene(source: str | Path, *, roles: Mapping[str, object] | None = None) -> Scene:
    """Load a scene from a TOML file or by the name of a shipped scene.

    Parameters
    ----------
    source : str or pathlib.Path
        A path to a ``.toml`` file, or a shipped name such as ``"plates-tunnel"``
        (see :func:`shipped_scenes`).
    roles : mapping, optional
        Reassign the scene's material roles, e.g. ``{"left": "wood"}``.

    Raises
    ------
    ConfigError
        If the file is malformed (naming file, key and value).
    UnknownNameError
        If ``source`` is neither an existing file nor a shipped name (with the nearest name).
    """
    path = Path(source)
    if path.is_file():
        text, label, base = path.read_bytes(), str(path), path.parent
    else:
        names = shipped_scenes()
        if str(source) not in names:
            if path.suffix == ".toml" or path.parent != Path("."):
                raise UnknownNameError("scene", str(source), ["an existing .toml file", *names],
                                       closest(path.stem, names))
            raise UnknownNameError("scene", str(source), names, closest(str(source), names))
        with resources.as_file(_shipped()) as folder:
            entry = Path(folder) / f"{source}.toml"
            return _parse_bytes(entry.read_bytes(), f"{source} (shipped)", Path(folder), roles)
    return _parse_bytes(text, label, base, roles)


def _parse_bytes(text: bytes, label: str, base: Path,
                 roles: Mapping[str, object] | None = None) -> Scene:
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ConfigError(label, "", f"not valid TOML: {error}") from None
    return parse_scene(data, source=label, base=base, roles=roles)
