"""Settled offset of a mixed tunnel against the contrast of its walls (BEM, 2.5d).

A straight tunnel of two long, thick plates
(:func:`~electrolocation.scene.builders.plates_tunnel`): the upper wall (``y = +a``) a perfect
conductor, the lower (``y = −a``) of conductivity ``σ_w = c·σ_water``
(:func:`mixed_tunnel_scene`). The estimator is the one of the text: the §3.6.2 absolute-image
strategy (``sin γ``, ``sin 4γ``) designed on the analytic *conducting* tunnel of the same width
and used unchanged on the mixed one
(:func:`~electrolocation.jobs.studies.mixed.conducting_design_estimator`). The settled lateral
offset is the root ``y*`` of ``ŷ(y, θ = 0) = 0`` (:func:`settled_offset`): by the
front-back symmetry of a straight tunnel ``θ̂ = 0`` at ``θ = 0`` for every ``y`` (checked, see
:attr:`OffsetSweep.heading_residual`), so ``(y*, 0)`` is the steady state of any controller
that drives both estimates to zero. :func:`offset_sweep` measures ``y*`` against ``c`` for one
:class:`TunnelGeometry` (:data:`SIMULATION_TUNNEL`, :data:`TANK_TUNNEL`).

Part of the mixed-materials study (:mod:`electrolocation.jobs.studies.mixed`,
``docs/mixed-materials.md``). Lengths in metres, headings in radians.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator
from scipy.optimize import brentq

from ..._validation import check_int_at_least, check_positive
from ...errors import GeometryError, ParameterError
from ...field.analytic import Tunnel
from ...field.base import FieldModel
from ...field.bem import BemModel
from ...field.bem.model import THIN_INSULATOR
from ...geometry import Pose
from ...materials import PRESETS, Material
from ...scene.builders import plates_tunnel
from ...scene.scene import Scene
from ...sensor import RingSensor
from ...wfi import Estimator
from ._common import FREQUENCY, WATER, Progress, conducting_design_estimator, progress_reporter

__all__ = [
    "CONTRASTS",
    "QUICK_CONTRASTS",
    "SIMULATION_TUNNEL",
    "TANK_TUNNEL",
    "OffsetSweep",
    "SettledOffset",
    "TunnelGeometry",
    "mixed_tunnel_scene",
    "offset_sweep",
    "settled_offset",
    "wall_material",
]

#: Contrasts ``c = σ_w / σ_water`` of the lower wall in the full study (``0``: a perfect
#: insulator; ``inf``: a perfect conductor, i.e. the conducting tunnel; ``1``: no lower wall).
CONTRASTS = (0.0, 1e-4, 1e-3, 1e-2, 1e-1, 0.3, 1.0, 3.0, 10.0, 1e2, 1e3, 1e4, math.inf)
#: Contrasts of the quick study.
QUICK_CONTRASTS = (0.0, 1e-2, 1.0, 1e2, math.inf)


@dataclass(frozen=True)
class TunnelGeometry:
    """A straight plates tunnel, the sensor in it and the boundary discretisation.

    Parameters
    ----------
    name : str
        Label for tables and figures.
    half_width : float
        Half-width ``a`` (m): inner faces of the plates at ``y = ±a``.
    sensor_radius : float
        Ring radius ``R`` of the sensor (m).
    length : float
        Length of the plates along x (m); the sensor sits at ``x = 0``, mid-length.
    thickness : float
        Thickness of each plate (m); insulating plates need at least three panels
        (``docs/solver.md``).
    panel_size : float
        Largest boundary panel (m).
    """

    name: str
    half_width: float
    sensor_radius: float
    length: float
    thickness: float
    panel_size: float

    def __post_init__(self) -> None:
        for name in ("half_width", "sensor_radius", "length", "thickness", "panel_size"):
            object.__setattr__(self, name, check_positive(name, getattr(self, name)))
        if self.span <= 0.0:
            raise GeometryError(
                "sensor_radius", self.sensor_radius,
                f"leaves no room in a tunnel of half-width {self.half_width:g} m: receptors must "
                f"stay two panels ({2 * self.panel_size:g} m) from the walls",
            )
        # the solver's thickness estimate of a plate, 2·area/perimeter (BemModel warns below)
        estimate = self.length * self.thickness / (self.length + self.thickness)
        if estimate < THIN_INSULATOR * self.panel_size:
            raise ParameterError(
                "thickness", self.thickness,
                f"must be at least {THIN_INSULATOR:g} panels ({THIN_INSULATOR * self.panel_size:g}"
                " m, as 2·area/perimeter): thinner insulating plates are inaccurate in the BEM "
                "(docs/solver.md)",
            )

    @property
    def span(self) -> float:
        """Largest ``|y|`` (m) searched: receptors stay two panels from the walls."""
        return self.half_width - self.sensor_radius - 2.0 * self.panel_size

    @property
    def sensor(self) -> RingSensor:
        """The ring sensor (16 receptors)."""
        return RingSensor(radius=self.sensor_radius)


#: The dissertation's simulation tunnel (1 m wide, sensor radius 7.5 cm, §4.3.1).
SIMULATION_TUNNEL = TunnelGeometry("simulation tunnel", 0.5, 0.075, 4.0, 0.1, 0.02)
#: The tank tunnel (23 cm wide, the rig's 3.75 cm sensor, §5.5.1).
TANK_TUNNEL = TunnelGeometry("tank tunnel", 0.115, 0.0375, 3.0, 0.06, 0.015)


def _check_contrast(contrast: object) -> float:
    if isinstance(contrast, bool):
        raise ParameterError("contrast", contrast, "must be a real number ≥ 0 (or inf)")
    try:
        value = float(contrast)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError("contrast", contrast, "must be a real number ≥ 0 (or inf)") from None
    if math.isnan(value) or value < 0.0:
        raise ParameterError("contrast", contrast, "must be ≥ 0 (0: insulator, inf: conductor)")
    return value


def wall_material(contrast: float) -> Material:
    """The lower wall's material for a contrast ``c = σ_w / σ_water`` (≥ 0, ``inf`` allowed).

    ``inf`` gives aluminium (a perfect conductor to the solver); otherwise a material of
    conductivity ``c · σ_water`` (at DC its permittivity does not enter).

    Parameters
    ----------
    contrast : float
        ``c = σ_w / σ_water`` (≥ 0; ``inf`` for a perfect conductor).

    Returns
    -------
    Material
        The wall's material.

    Raises
    ------
    ParameterError
        If ``contrast`` is not a real number ≥ 0.
    """
    c = _check_contrast(contrast)
    if math.isinf(c):
        return PRESETS["aluminium"]
    return Material(f"σ = {c:g} σ_water", c * WATER.conductivity)


def mixed_tunnel_scene(geometry: TunnelGeometry, contrast: float) -> Scene:
    """The plates tunnel of ``geometry``: aluminium above (``y = +a``), contrast ``c`` below.

    ``c = 1`` leaves only the upper wall (the lower is indistinguishable from the water).

    Parameters
    ----------
    geometry : TunnelGeometry
        The tunnel's half-width, plate length and thickness.
    contrast : float
        Contrast ``c = σ_w / σ_water`` of the lower wall (≥ 0, ``inf`` allowed).

    Returns
    -------
    Scene
        The tunnel in water at the study's frequency.
    """
    material = wall_material(contrast)
    scene = plates_tunnel(
        geometry.half_width, length=geometry.length, thickness=geometry.thickness,
        upper=PRESETS["aluminium"], lower=material, water=WATER, frequency=FREQUENCY,
        name=f"mixed tunnel, lower wall {material.name}",
    )
    if material.conductivity == WATER.conductivity:
        # the solver cannot classify a body of contrast exactly 1: leave it out
        scene = Scene(scene.obstacles[:1], WATER, FREQUENCY, "mixed tunnel, no lower wall")
    return scene



@dataclass(frozen=True)
class SettledOffset:
    """Where ``ŷ(y, θ = 0)`` vanishes on the line ``x = 0`` of a straight tunnel.

    Parameters
    ----------
    offset : float
        The settled offset ``y*``, m: the stable root (``∂ŷ/∂y > 0``) nearest the centre; NaN
        when there is none in the searched range.
    roots : tuple of float
        Every root found, m, stable or not, ascending.
    lateral : ndarray, shape ``(Y,)``
        Lateral positions of the bracketing grid, m.
    estimate : ndarray, shape ``(Y, 2)``
        Estimates ``(ŷ, θ̂)`` on the grid at ``θ = 0`` (m, rad).
    """

    #: The settled offset ``y*`` (m): the stable root (``∂ŷ/∂y > 0``) nearest the centre;
    #: NaN when there is none in the searched range.
    offset: float
    #: Every root found (m), stable or not, ascending.
    roots: tuple[float, ...]
    #: Lateral positions of the bracketing grid, shape ``(Y,)``, m.
    lateral: np.ndarray
    #: Estimates ``(ŷ, θ̂)`` on the grid at ``θ = 0``, shape ``(Y, 2)`` (m, rad).
    estimate: np.ndarray


def settled_offset(
    model: FieldModel, sensor: RingSensor, estimator: Estimator, *, span: float,
    points: int = 17, refinements: int = 2,
) -> SettledOffset:
    """Roots of ``ŷ(y) = 0`` at ``x = 0``, ``θ = 0`` for ``|y| ≤ span``.

    ``ŷ`` is evaluated on ``points`` equally spaced lateral positions (one batch). Each sign
    change is bracketed more tightly by ``refinements`` further batches of ``points`` poses
    inside the bracket (a BEM call costs about the same for 1 pose as for 17, so batches beat
    one-pose iterations), and the root is then found with Brent's method
    (:func:`scipy.optimize.brentq`) on the shape-preserving cubic (PCHIP) through the last
    batch. With the defaults the bracket shrinks by 16³: 6 µm in the 1 m tunnel.

    Parameters
    ----------
    model : FieldModel
        Analytic or BEM model of a straight tunnel along x.
    sensor : RingSensor
        The sensor.
    estimator : Estimator
        Images → estimates ``(ŷ, θ̂)``.
    span : float
        Half-range of the search (m); receptors must stay inside the tunnel.
    points : int, default 17
        Poses per batch (≥ 3).
    refinements : int, default 2
        Bracket-refining batches per root (≥ 0).

    Returns
    -------
    SettledOffset
        The settled offset, every root, and the first batch's grid and estimates.
    """
    span = check_positive("span", span)
    points = check_int_at_least("points", points, 3)
    refinements = check_int_at_least("refinements", refinements, 0)

    def evaluate(lateral: np.ndarray) -> np.ndarray:
        zeros = np.zeros_like(lateral)
        return estimator(model.image(sensor, Pose(zeros, lateral, zeros)))

    lateral = np.linspace(-span, span, points)
    estimate = evaluate(lateral)
    y_hat = estimate[:, 0]
    roots: list[float] = []
    stable: list[float] = []
    for i in range(points - 1):
        lo, hi = y_hat[i], y_hat[i + 1]
        if not (lo * hi < 0.0 or lo == 0.0):
            continue
        root = _refine_root(evaluate, lateral[i : i + 2], y_hat[i : i + 2], points, refinements)
        roots.append(root)
        if hi > lo:
            stable.append(root)
    if y_hat[-1] == 0.0:
        roots.append(float(lateral[-1]))
    offset = min(stable, key=abs) if stable else math.nan
    return SettledOffset(offset, tuple(sorted(set(roots))), lateral, estimate)


def _refine_root(evaluate: Callable[[np.ndarray], np.ndarray], grid: np.ndarray,
                 values: np.ndarray, points: int, refinements: int) -> float:
    """Shrink the bracket of a sign change by batches, then Brent's method on a PCHIP.

    The bracket ``grid[[0, 1]]`` (``ŷ`` = ``values``) is narrowed by batches of ``points`` poses;
    Brent's method then runs on the PCHIP through the last batch.
    """
    lower, upper = float(grid[0]), float(grid[1])
    for _ in range(refinements):
        if values[0] == 0.0:
            return lower
        grid = np.linspace(lower, upper, points)
        values = evaluate(grid)[:, 0]
        change = np.flatnonzero(values[:-1] * values[1:] <= 0.0)
        j = int(change[0]) if change.size else 0
        lower, upper = float(grid[j]), float(grid[j + 1])
    if values[0] == 0.0 and lower == grid[0]:
        return lower
    curve = PchipInterpolator(grid, values)
    if curve(lower) * curve(upper) > 0.0:  # pragma: no cover - PCHIP keeps the data's signs
        return lower
    return float(brentq(curve, lower, upper, xtol=1e-6 * (upper - lower)))


@dataclass(frozen=True)
class OffsetSweep:
    """Settled offset in a mixed tunnel against the lower wall's contrast (one geometry).

    Parameters
    ----------
    geometry : TunnelGeometry
        The tunnel and sensor.
    contrasts : ndarray, shape ``(C,)``
        Contrasts ``c = σ_w / σ_water`` of the lower wall.
    offset : ndarray, shape ``(C,)``
        Settled offset ``y*``, m (< 0: towards the lower wall); NaN where no stable root.
    root_count : ndarray, shape ``(C,)``
        Number of roots of ``ŷ`` in the searched range.
    lateral : ndarray, shape ``(Y,)``
        Lateral grid, m.
    estimate : ndarray, shape ``(C, Y, 2)``
        ``(ŷ, θ̂)`` on the grid at ``θ = 0`` (m, rad).
    analytic_offset : float
        ``y*`` of the analytic mixed tunnel (conductor above, insulator below), m.
    analytic_conducting_offset : float
        ``y*`` of the analytic conducting tunnel (0 up to the root tolerance), m.
    setup_seconds : ndarray, shape ``(C,)``
        BEM set-up time per contrast, s.
    seconds : float
        Wall time of the sweep, s.
    """

    geometry: TunnelGeometry
    #: Contrasts ``c = σ_w / σ_water`` of the lower wall, shape ``(C,)``.
    contrasts: np.ndarray
    #: Settled offset ``y*`` (m; < 0: towards the lower wall), NaN where no stable root,
    #: shape ``(C,)``.
    offset: np.ndarray
    #: Number of roots of ``ŷ`` in the searched range, shape ``(C,)``.
    root_count: np.ndarray
    #: Lateral grid (m), shape ``(Y,)``.
    lateral: np.ndarray
    #: ``(ŷ, θ̂)`` on the grid at ``θ = 0``, shape ``(C, Y, 2)`` (m, rad).
    estimate: np.ndarray
    #: ``y*`` of the analytic mixed tunnel (conductor above, insulator below), m.
    analytic_offset: float
    #: ``y*`` of the analytic conducting tunnel (0 up to the root tolerance), m.
    analytic_conducting_offset: float
    #: BEM set-up time per contrast, shape ``(C,)``, s.
    setup_seconds: np.ndarray
    #: Wall time of the sweep, s.
    seconds: float

    @property
    def relative_offset(self) -> np.ndarray:
        """``y* / a``, shape ``(C,)``."""
        return self.offset / self.geometry.half_width

    @property
    def heading_residual(self) -> np.ndarray:
        """``max |θ̂|`` over the lateral grid at ``θ = 0`` (rad), shape ``(C,)``.

        The front-back symmetry makes it zero up to discretisation and design rounding.
        """
        return np.max(np.abs(self.estimate[..., 1]), axis=-1)


def offset_sweep(
    geometry: TunnelGeometry, contrasts: Sequence[float] = CONTRASTS, *, points: int = 17,
    refinements: int = 2, progress: bool | Progress | None = None,
) -> OffsetSweep:
    """Settled offset ``y*`` (BEM, 2.5d) for each contrast of the lower wall.

    Parameters
    ----------
    geometry : TunnelGeometry
        The tunnel and sensor.
    contrasts : sequence of float
        ``c = σ_w / σ_water`` (≥ 0; ``inf`` for a perfect conductor).
    points, refinements : int
        Batch size and bracket refinements of :func:`settled_offset`.
    progress : bool or callable, optional
        ``True`` prints one line per contrast to stderr; a callable receives the lines.
    """
    if not isinstance(geometry, TunnelGeometry):
        raise ParameterError("geometry", geometry, "must be a TunnelGeometry")
    values = np.array([_check_contrast(c) for c in contrasts], dtype=float)
    if values.size == 0:
        raise ParameterError("contrasts", contrasts, "needs at least one contrast")
    report = progress_reporter(progress)
    start = time.perf_counter()
    sensor = geometry.sensor
    estimator = conducting_design_estimator(sensor, geometry.half_width)
    offsets, counts, estimates, setup = [], [], [], []
    for c in values:
        model = BemModel(mixed_tunnel_scene(geometry, c), panel_size=geometry.panel_size)
        found = settled_offset(model, sensor, estimator, span=geometry.span, points=points,
                               refinements=refinements)
        offsets.append(found.offset)
        counts.append(len(found.roots))
        estimates.append(found.estimate)
        setup.append(model.setup_seconds)
        report(f"{geometry.name}: c = {c:g}: y* = {1e3 * found.offset:.2f} mm "
               f"({len(found.roots)} root(s); set-up {model.setup_seconds:.1f} s)")
    analytic = {
        kind: settled_offset(
            Tunnel(half_width=geometry.half_width, upper="conductor", lower=kind, medium=WATER),
            sensor, estimator, span=geometry.span, points=points, refinements=2,
        ).offset
        for kind in ("insulator", "conductor")
    }
    return OffsetSweep(
        geometry=geometry, contrasts=values, offset=np.array(offsets),
        root_count=np.array(counts), lateral=found.lateral, estimate=np.array(estimates),
        analytic_offset=analytic["insulator"], analytic_conducting_offset=analytic["conductor"],
        setup_seconds=np.array(setup), seconds=time.perf_counter() - start,
    )
