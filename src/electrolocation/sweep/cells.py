"""Expanding a sweep specification into its cells.

The cells of a sweep fill an array whose dimensions are the grid axes (in the spec's order),
then ``sample`` (if the spec has random samples), then ``seed``. A cell's ``id`` is its
row-major position in that array, so a store and a rerun agree on it.
"""

from __future__ import annotations

import itertools
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from ..errors import ConfigError, ElectrolocationError
from ..scenario import Scenario, dump_scenario, load_scenario
from .spec import SampleSpec, SweepSpec

__all__ = ["Cell", "SweepPlan", "plan_sweep", "toml_value"]


def toml_value(value: object) -> str:
    """``value`` as TOML text (what ``--set key=…`` takes).

    Parameters
    ----------
    value : object
        A TOML-representable value (number, string, boolean, array of them).

    Returns
    -------
    str
    """
    text = tomli_w.dumps({"v": value})
    if not text.startswith("v = "):
        raise ConfigError("<sweep>", "", f"{value!r} cannot be an override value (a table?)")
    return text[len("v = "):].strip()


@dataclass(frozen=True)
class Cell:
    """One cell of a sweep: the values it varies and its seed.

    Parameters
    ----------
    id : int
        Row-major position in the sweep's array (the store's key).
    index : tuple of int
        Position along each dimension.
    values : dict of str to object
        The varied keys' values (grid axes and sampled keys).
    seed : int
        The seed coordinate (passed to ``simulation.seed`` and to the pose jitter).
    """

    id: int
    index: tuple[int, ...]
    values: dict[str, object]
    seed: int

    def label(self) -> str:
        """``key=value, …, seed=n`` (for messages)."""
        parts = [f"{key}={value!r}" for key, value in self.values.items()]
        return ", ".join([*parts, f"seed={self.seed}"])


def _draw(samples: SampleSpec) -> dict[str, list]:
    """Draw the sampled keys' values, each from its own generator (seed, key)."""
    drawn: dict[str, list] = {}
    for key in samples.keys():
        rng = np.random.default_rng([samples.seed, zlib.crc32(key.encode("utf-8"))])
        n = samples.count
        if key in samples.uniform:
            low, high = samples.uniform[key]
            drawn[key] = rng.uniform(low, high, n).tolist()
        elif key in samples.log_uniform:
            low, high = samples.log_uniform[key]
            sign = 1.0 if low > 0 else -1.0
            logs = rng.uniform(np.log(abs(low)), np.log(abs(high)), n)
            drawn[key] = (sign * np.exp(logs)).tolist()
        elif key in samples.integers:
            low, high = samples.integers[key]
            drawn[key] = rng.integers(low, high, n, endpoint=True).tolist()
        else:
            options = samples.choice[key]
            drawn[key] = [options[i] for i in rng.integers(0, len(options), n)]
    return drawn


@dataclass(frozen=True)
class SweepPlan:
    """A sweep expanded into cells, with its base scenario resolved.

    Parameters
    ----------
    spec : SweepSpec
        The specification.
    base : str
        The base scenario: a built-in name or an absolute path.
    base_text : str
        The base scenario with the fixed overrides applied, as TOML (defaults filled in).
    dims : tuple of str
        Dimension names: grid axes, ``sample`` if sampled, ``seed``.
    coords : dict
        Coordinates for xarray: name to ``(dims, values)``.
    cells : tuple of Cell
        Every cell, in ``id`` order.
    """

    spec: SweepSpec
    base: str
    base_text: str
    dims: tuple[str, ...]
    coords: dict[str, tuple[tuple[str, ...], list]]
    cells: tuple[Cell, ...] = field(repr=False)

    @property
    def shape(self) -> tuple[int, ...]:
        """Length of each dimension."""
        return tuple(len(self.coords[dim][1]) for dim in self.dims)

    @property
    def digest(self) -> str:
        """SHA-256 of the spec and the resolved base scenario (identifies a sweep's store)."""
        return self.spec.digest(self.base_text)

    def overrides(self, cell: Cell) -> list[str]:
        """Return the ``key=value`` overrides that make ``cell``'s scenario from the base.

        Parameters
        ----------
        cell : Cell
            A cell of this plan.

        Returns
        -------
        list of str
        """
        fixed = [f"{key}={toml_value(value)}" for key, value in self.spec.overrides.items()]
        varied = [f"{key}={toml_value(value)}" for key, value in cell.values.items()]
        return [*fixed, *varied, f"simulation.seed={cell.seed}"]

    def scenario(self, cell: Cell) -> Scenario:
        """Build the complete scenario of ``cell`` (validated; pose jitter applied).

        Parameters
        ----------
        cell : Cell
            A cell of this plan.

        Returns
        -------
        Scenario

        Raises
        ------
        ConfigError
            The cell's values do not make a valid scenario.
        """
        try:
            scenario = load_scenario(self.base, self.overrides(cell))
        except ElectrolocationError as error:
            raise ConfigError(f"sweep {self.spec.name!r}", f"cell {cell.id} ({cell.label()})",
                              str(error)) from None
        jitter = self.spec.jitter
        if jitter is not None:
            rng = np.random.default_rng(cell.seed)
            poses = np.array(scenario.simulation.initial_poses, dtype=float)
            poses = poses + rng.normal(size=poses.shape) * np.array(jitter.initial_poses)
            simulation = scenario.simulation.model_copy(
                update={"initial_poses": [tuple(map(float, pose)) for pose in poses]})
            scenario = scenario.model_copy(update={"simulation": simulation})
        return scenario


def _resolve_base(spec: SweepSpec, folder: Path | None) -> str:
    path = Path(spec.scenario)
    if path.suffix == ".toml" or (folder is not None and (folder / path).exists()):
        if not path.is_absolute():
            path = (folder or Path.cwd()) / path
        return str(path.resolve())
    return spec.scenario


def plan_sweep(spec: SweepSpec, folder: Path | None = None, *, validate: bool = True
               ) -> SweepPlan:
    """Expand ``spec`` into its cells.

    Parameters
    ----------
    spec : SweepSpec
        The specification.
    folder : Path, optional
        The spec file's folder: a relative ``scenario`` path is taken from it (default: the
        working directory).
    validate : bool
        Build every cell's scenario now, so that a bad value fails before anything runs.

    Returns
    -------
    SweepPlan

    Raises
    ------
    ConfigError
        The base scenario, a fixed override, or a cell's values are invalid.
    """
    base = _resolve_base(spec, folder)
    fixed = [f"{key}={toml_value(value)}" for key, value in spec.overrides.items()]
    try:
        base_scenario = load_scenario(base, fixed)
    except ElectrolocationError as error:
        raise ConfigError(f"sweep {spec.name!r}", "set", str(error)) from None
    dims: list[str] = list(spec.axes)
    coords: dict[str, tuple[tuple[str, ...], list]] = {
        key: ((key,), list(values)) for key, values in spec.axes.items()}
    drawn: dict[str, list] = {}
    if spec.samples is not None:
        dims.append("sample")
        coords["sample"] = (("sample",), list(range(spec.samples.count)))
        drawn = _draw(spec.samples)
        coords.update({key: (("sample",), values) for key, values in drawn.items()})
    dims.append("seed")
    seeds = spec.seed_values()
    coords["seed"] = (("seed",), seeds)
    lengths = [len(coords[dim][1]) for dim in dims]
    cells = []
    for cell_id, index in enumerate(itertools.product(*(range(n) for n in lengths))):
        values: dict[str, object] = {}
        for dim, i in zip(dims[:-1], index[:-1], strict=True):
            if dim == "sample":
                values.update({key: column[i] for key, column in drawn.items()})
            else:
                values[dim] = spec.axes[dim][i]
        cells.append(Cell(id=cell_id, index=tuple(index), values=values, seed=seeds[index[-1]]))
    plan = SweepPlan(spec=spec, base=base, base_text=dump_scenario(base_scenario),
                     dims=tuple(dims), coords=coords, cells=tuple(cells))
    if validate:
        for cell in plan.cells:
            plan.scenario(cell)
    return plan
