"""Sweep specifications: TOML files validated into a typed model.

A sweep names a base scenario (a built-in name or a scenario file), grid axes over scenario
values, optional seeded random samples of other values, replicated seeds and fixed overrides::

    scenario = "tunnel"
    seeds = 2
    [axes]
    "controller.double_pole" = [-1.0, -1.5, -2.0, -2.5]
    "vehicle.speed" = [0.10, 0.15, 0.20]
    [set]
    "simulation.duration" = 40.0

Keys are the dotted keys of ``electrolocation run --set``; values are TOML values. Unquoted
dotted keys (``simulation.duration = 40.0``) parse as nested tables and mean the same. Built-in
sweeps live in ``electrolocation/sweeps/*.toml`` and are found by name.
"""

from __future__ import annotations

import hashlib
import json
import sys
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from .._validation import closest
from ..errors import ConfigError, UnknownNameError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "JitterSpec",
    "SampleSpec",
    "SweepSpec",
    "builtin_sweeps",
    "load_sweep_spec",
    "parse_sweep_spec",
]

#: Scalar types an axis or a sampled choice may take (coordinates of the dataset).
Scalar = bool | int | float | str

#: Keys a sweep may not vary: the seed is its own coordinate.
_RESERVED = ("simulation.seed",)


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SampleSpec(_Section):
    """Seeded random samples of scenario values, laid along one ``sample`` dimension.

    Each key is drawn from its own generator, seeded with ``seed`` and the key, so adding a
    key leaves the draws of the others unchanged.

    Parameters
    ----------
    count : int
        Number of samples (length of the ``sample`` dimension).
    seed : int
        Seed of the sampling (not the seed coordinate of the runs).
    uniform : dict of str to (float, float)
        Keys drawn uniformly from ``[low, high)``.
    log_uniform : dict of str to (float, float)
        Keys whose logarithm is uniform: ``low`` and ``high`` of one sign, non-zero.
    integers : dict of str to (int, int)
        Keys drawn uniformly from the integers ``low … high`` (both included).
    choice : dict of str to list
        Keys drawn uniformly from the listed values.
    """

    count: int = Field(ge=1)
    seed: int = Field(0, ge=0)
    uniform: dict[str, tuple[float, float]] = Field(default_factory=dict)
    log_uniform: dict[str, tuple[float, float]] = Field(default_factory=dict)
    integers: dict[str, tuple[int, int]] = Field(default_factory=dict)
    choice: dict[str, list[Scalar]] = Field(default_factory=dict)

    @field_validator("uniform", "integers")
    @classmethod
    def _ordered(cls, value: dict) -> dict:
        for key, (low, high) in value.items():
            if not high > low:
                raise ValueError(f"{key}: needs [low, high] with high > low")
        return value

    @field_validator("log_uniform")
    @classmethod
    def _log(cls, value: dict) -> dict:
        for key, (low, high) in value.items():
            if low == 0 or high == 0 or (low > 0) != (high > 0) or not abs(high) > abs(low):
                raise ValueError(f"{key}: needs [low, high] of one sign, non-zero, "
                                 "|high| > |low|")
        return value

    @field_validator("choice")
    @classmethod
    def _choices(cls, value: dict) -> dict:
        for key, options in value.items():
            if not options:
                raise ValueError(f"{key}: needs at least one value")
        return value

    def keys(self) -> list[str]:
        """Return the sampled keys, in the order their coordinates are laid out (sorted)."""
        return sorted([*self.uniform, *self.log_uniform, *self.integers, *self.choice])


class JitterSpec(_Section):
    """Random perturbation of the scenario's initial poses, drawn from the seed coordinate.

    Parameters
    ----------
    initial_poses : (float, float, float)
        Standard deviations of normal perturbations of ``x`` (m), ``y`` (m) and ``θ`` (rad)
        added to every initial pose. The generator is seeded with the cell's seed only, so
        cells with the same seed share the perturbation (common random numbers).
    """

    initial_poses: tuple[float, float, float]

    @field_validator("initial_poses")
    @classmethod
    def _nonnegative(cls, value: tuple[float, float, float]) -> tuple[float, float, float]:
        if any(not (s >= 0 and s < float("inf")) for s in value):
            raise ValueError("standard deviations must be finite and non-negative")
        return value


class SweepSpec(_Section):
    """A complete, validated sweep specification.

    Parameters
    ----------
    scenario : str
        Base scenario: a built-in name, or a path (relative to the spec file's folder).
    name : str
        Name of the sweep (default: the spec file's stem).
    description : str
        One line on what the sweep studies.
    seeds : int or list of int
        Replicated seeds: a count ``n`` (seeds ``0 … n-1``) or the seeds themselves.
    axes : dict of str to list
        Grid axes: dotted scenario key to the list of its values (scalars, distinct).
    samples : SampleSpec, optional
        Seeded random samples of further keys, along a ``sample`` dimension.
    set : dict of str to object
        Fixed overrides applied to every cell (before the axes).
    jitter : JitterSpec, optional
        Random perturbation of the initial poses, drawn from the seed coordinate.
    plot : list of str
        Metrics drawn by ``electrolocation sweep --figures``.
    """

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    scenario: str
    name: str = ""
    description: str = ""
    seeds: int | list[int] = 1
    axes: dict[str, list[Scalar]] = Field(default_factory=dict)
    samples: SampleSpec | None = None
    overrides: dict[str, Any] = Field(default_factory=dict, alias="set")
    jitter: JitterSpec | None = None
    plot: list[str] = Field(default_factory=lambda: ["converged_fraction"])

    @field_validator("seeds")
    @classmethod
    def _seeds(cls, value: int | list[int]) -> int | list[int]:
        if isinstance(value, int):
            if value < 1:
                raise ValueError("a seed count must be at least 1")
            return value
        if not value:
            raise ValueError("needs at least one seed")
        if any(seed < 0 for seed in value):
            raise ValueError("seeds must be non-negative")
        if len(set(value)) != len(value):
            raise ValueError("seeds must be distinct")
        return value

    @field_validator("axes")
    @classmethod
    def _axes(cls, value: dict[str, list]) -> dict[str, list]:
        for key, values in value.items():
            if not values:
                raise ValueError(f"{key}: an axis needs at least one value")
            kinds = {"str" if isinstance(v, str) else "bool" if isinstance(v, bool)
                     else "number" for v in values}
            if len(kinds) > 1:
                raise ValueError(f"{key}: values must all be numbers, all strings or all "
                                 "booleans")
            if len(set(values)) != len(values):
                raise ValueError(f"{key}: values must be distinct")
        return value

    @field_validator("plot")
    @classmethod
    def _plot(cls, value: list[str]) -> list[str]:
        from .cell import METRICS

        unknown = [name for name in value if name not in METRICS]
        if unknown:
            raise ValueError(f"not metrics: {unknown} (valid: {', '.join(METRICS)})")
        return value

    def seed_values(self) -> list[int]:
        """Return the seed coordinate's values."""
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    def varied_keys(self) -> list[str]:
        """Every key the sweep varies (grid axes, then sampled keys)."""
        return [*self.axes, *(self.samples.keys() if self.samples else [])]

    def as_json(self) -> str:
        """Return the spec as canonical JSON text (sorted keys; as in the dataset's attrs)."""
        return json.dumps(self.model_dump(mode="json", by_alias=True), sort_keys=True)

    def digest(self, base: str) -> str:
        """Return the SHA-256 of the spec together with the resolved base scenario.

        Parameters
        ----------
        base : str
            The base scenario (fixed overrides applied) as TOML text.

        Returns
        -------
        str
            Hexadecimal digest.
        """
        text = json.dumps({"spec": json.loads(self.as_json()), "base": base}, sort_keys=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    """Nested tables → dotted keys (``{"a": {"b": 1}}`` → ``{"a.b": 1}``)."""
    flat: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            flat.update(_flatten(value, f"{dotted}."))
        else:
            flat[dotted] = value
    return flat


def _convert(error: ValidationError, source: str) -> ConfigError:
    first = error.errors()[0]
    location = tuple(first["loc"])
    key = ".".join(str(part) for part in location)
    if first["type"] == "extra_forbidden":
        owner: type[BaseModel] = SampleSpec if location[:1] == ("samples",) else SweepSpec
        if location[:1] == ("jitter",):
            owner = JitterSpec
        valid = sorted(field.alias or name for name, field in owner.model_fields.items())
        suggestion = closest(str(location[-1]), valid)
        hint = f"; did you mean {suggestion!r}?" if suggestion else ""
        return ConfigError(source, key, f"unknown key (valid: {', '.join(valid)}){hint}")
    value = first.get("input")
    shown = "" if isinstance(value, dict | list) else f" (got {value!r})"
    message = first["msg"].removeprefix("Value error, ")
    return ConfigError(source, key, f"{message}{shown}")


def _check_keys(spec: SweepSpec, source: str) -> None:
    seen: dict[str, str] = {}
    groups = [("axes", list(spec.axes)), ("samples", spec.samples.keys() if spec.samples else []),
              ("set", list(spec.overrides))]
    for group, keys in groups:
        for key in keys:
            if key in _RESERVED:
                raise ConfigError(source, f"{group}.{key}",
                                  "the seed is the sweep's own coordinate: use seeds = …")
            if not key or any(not part for part in key.split(".")):
                raise ConfigError(source, f"{group}.{key}", "expected a dotted scenario key")
            if key in seen:
                raise ConfigError(source, f"{group}.{key}",
                                  f"also given in [{seen[key]}]: a key is varied or set once")
            seen[key] = group
    for key in seen:
        for other in seen:
            if other.startswith(f"{key}."):
                raise ConfigError(source, key, f"overlaps {other!r}")
    for key in ("sample", "seed"):
        if key in spec.axes:
            raise ConfigError(source, f"axes.{key}", "reserved dimension name")


def parse_sweep_spec(data: dict, source: str = "<sweep>", *, name: str = "") -> SweepSpec:
    """Validate a sweep specification given as a dictionary (the parsed TOML).

    Parameters
    ----------
    data : dict
        The parsed TOML.
    source : str
        Where it came from (named in errors).
    name : str
        Default for the spec's ``name`` (e.g. the file's stem).

    Returns
    -------
    SweepSpec

    Raises
    ------
    ConfigError
        Unknown keys, bad values, or a key varied or set twice.
    """
    if not isinstance(data, dict):
        raise ConfigError(source, "", "expected a TOML table")
    data = dict(data)
    for table in ("axes", "set"):
        if isinstance(data.get(table), dict):
            data[table] = _flatten(data[table])
    samples = data.get("samples")
    if isinstance(samples, dict):
        data["samples"] = {kind: _flatten(value) if kind in (
            "uniform", "log_uniform", "integers", "choice") and isinstance(value, dict)
            else value for kind, value in samples.items()}
    if name and not data.get("name"):
        data["name"] = name
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as error:
        raise _convert(error, source) from None
    _check_keys(spec, source)
    return spec


def builtin_sweeps() -> list[str]:
    """Names of the shipped sweep specifications.

    Returns
    -------
    list of str
    """
    folder = resources.files("electrolocation") / "sweeps"
    return sorted(p.name[: -len(".toml")] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_sweep_spec(name_or_path: str | Path) -> tuple[SweepSpec, Path | None]:
    """Load a built-in sweep by name, or a sweep file by path.

    Parameters
    ----------
    name_or_path : str or Path
        A built-in name (``electrolocation sweep --list``) or a ``.toml`` file.

    Returns
    -------
    spec : SweepSpec
    folder : Path or None
        The spec file's folder (a relative ``scenario`` path is taken from it); None for a
        built-in sweep.

    Raises
    ------
    ConfigError
        The file is missing, not TOML, or not a valid sweep.
    UnknownNameError
        No built-in sweep of that name.
    """
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ConfigError(str(path), "", "no such sweep file")
        text, source, folder, stem = (path.read_text(encoding="utf-8"), str(path),
                                      path.parent, path.stem)
    else:
        names = builtin_sweeps()
        if str(name_or_path) not in names:
            raise UnknownNameError("sweep", str(name_or_path), names,
                                   closest(str(name_or_path), names))
        resource = resources.files("electrolocation") / "sweeps" / f"{name_or_path}.toml"
        text, source, folder = resource.read_text(encoding="utf-8"), f"sweep '{name_or_path}'", None
        stem = str(name_or_path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(source, "", f"not valid TOML: {error}") from None
    return parse_sweep_spec(data, source, name=stem), folder
