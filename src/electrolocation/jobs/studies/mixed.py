"""Mixed conductive / non-conductive environments, measured with the boundary-element solver.

The reference text makes two claims about environments that mix conductors and insulators:

* a tunnel with one conducting and one non-conducting wall makes the §3.6.2 controller settle
  off the centre line, towards the less conducting wall (§4.3.1.3; 5 cm towards a wooden wall in
  the 23 cm tank tunnel, §5.5.1.3);
* a conductor and an insulator side by side give an image "smaller in magnitude and wider" than
  either alone, which fools the estimator (§4.3.2.3, §5.5.2.3).
This module runs both and tabulates them (``docs/mixed-materials.md``):

* :mod:`~electrolocation.jobs.studies.offset` — **offset against contrast**
  (:func:`~electrolocation.jobs.studies.offset.offset_sweep`): the settled lateral offset ``y*`` of
  the §3.6.2 controller in a straight tunnel with a perfectly conducting upper wall and a lower
  wall of conductivity ``σ_w = c·σ_water``, the estimator designed on the analytic *conducting*
  tunnel and used unchanged;
* :mod:`~electrolocation.jobs.studies.pair` — **juxtaposed pair**
  (:func:`~electrolocation.jobs.studies.pair.pair_study`): two cylinders side by side, the image of
  the pair against the sum of the two single-cylinder images, for a conductor–insulator pair
  and for same-material pairs.

:func:`run_mixed_study` runs both parts (full or quick settings) into a :class:`MixedStudy`,
whose :meth:`MixedStudy.table` gives the numbers as Markdown. The names of the two part modules
and the shared helpers are re-exported here.

Everything runs at DC (``frequency = 0``), so contrasts are real: ``κ = c`` exactly (at the
text's 100 Hz the capacitive parts of water and PVC change κ by less than 10⁻⁴). Lengths in
metres, images in volts, headings in radians.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ...errors import ParameterError
from ._common import FREQUENCY, Progress, conducting_design_estimator, progress_reporter
from .offset import (
    CONTRASTS,
    QUICK_CONTRASTS,
    SIMULATION_TUNNEL,
    TANK_TUNNEL,
    OffsetSweep,
    SettledOffset,
    TunnelGeometry,
    mixed_tunnel_scene,
    offset_sweep,
    settled_offset,
    wall_material,
)
from .pair import GAPS, PAIRS, QUICK_GAPS, PairStudy, pair_scene, pair_study

__all__ = [
    "CONTRASTS",
    "FREQUENCY",
    "GAPS",
    "LATERAL_DISTANCES",
    "PAIRS",
    "QUICK_CONTRASTS",
    "QUICK_GAPS",
    "SIMULATION_TUNNEL",
    "TANK_TUNNEL",
    "MixedStudy",
    "OffsetSweep",
    "PairStudy",
    "SettledOffset",
    "TunnelGeometry",
    "conducting_design_estimator",
    "mixed_tunnel_scene",
    "offset_sweep",
    "pair_scene",
    "pair_study",
    "run_mixed_study",
    "settled_offset",
    "wall_material",
]

#: Lateral distances (m) from the sensor's path to the pair's axis in the study, and the panel
#: size (m) used at each (at most the closest receptor–cylinder distance).
LATERAL_DISTANCES = ((0.08, 0.0025), (0.15, 0.005))
_QUICK_LATERAL_DISTANCES = ((0.08, 0.004), (0.15, 0.008))
# the quick study's tunnels: shorter, thicker plates and coarser panels
_QUICK_TUNNELS = (
    TunnelGeometry("simulation tunnel", 0.5, 0.075, 3.0, 0.14, 0.04),
    TunnelGeometry("tank tunnel", 0.115, 0.0375, 2.0, 0.08, 0.025),
)


@dataclass(frozen=True)
class MixedStudy:
    """Both parts of the mixed-materials study (``docs/mixed-materials.md``).

    Parameters
    ----------
    offsets : tuple of OffsetSweep
        Offset against contrast, one sweep per tunnel geometry.
    pairs : tuple of PairStudy
        The juxtaposed pairs, one study per lateral distance.
    quick : bool
        Whether the quick (coarse) settings were used.
    seconds : float
        Wall time of the whole study, s.
    """

    #: Offset against contrast, one sweep per tunnel geometry.
    offsets: tuple[OffsetSweep, ...]
    #: The juxtaposed pairs, one study per lateral distance.
    pairs: tuple[PairStudy, ...]
    #: Whether the quick (coarse) settings were used.
    quick: bool
    #: Wall time of the whole study, s.
    seconds: float

    def table(self) -> str:
        """The study's numbers as Markdown: the offset table, then one table per pair study."""
        parts = [_offset_table(self.offsets)] + [_pair_table(p) for p in self.pairs]
        return "\n\n".join(parts) + "\n"


def _contrast_label(c: float) -> str:
    if c == 0.0:
        return "0 (perfect insulator)"
    if math.isinf(c):
        return "∞ (perfect conductor)"
    if c == 1.0:
        return "1 (no lower wall)"
    return f"{c:g}"


def _mm(value: float) -> str:
    return "no root" if math.isnan(value) else f"{1e3 * value:+.2f}"


def _fraction(value: float) -> str:
    return "—" if math.isnan(value) else f"{value:+.4f}"


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _offset_table(sweeps: Sequence[OffsetSweep]) -> str:
    header = ["lower wall c = σ_w/σ_water"]
    for sweep in sweeps:
        g = sweep.geometry
        header += [f"{g.name}: y* (mm)", "y*/a"]
    lines = [_row(header), "|" + "---|" * len(header)]
    for i, c in enumerate(sweeps[0].contrasts):
        row = [_contrast_label(c)]
        for sweep in sweeps:
            row += [_mm(sweep.offset[i]), _fraction(sweep.relative_offset[i])]
        lines.append(_row(row))
    for label, attribute in (("analytic Tunnel, insulator below", "analytic_offset"),
                             ("analytic Tunnel, conductor below", "analytic_conducting_offset")):
        row = [label]
        for sweep in sweeps:
            value = getattr(sweep, attribute)
            row += [_mm(value), _fraction(value / sweep.geometry.half_width)]
        lines.append(_row(row))
    notes = []
    for sweep in sweeps:
        g = sweep.geometry
        notes.append(
            f"{g.name}: a = {g.half_width:g} m, R = {g.sensor_radius:g} m; plates {g.length:g} m ×"
            f" {100 * g.thickness:g} cm, {1e3 * g.panel_size:g} mm panels; y searched over "
            f"±{1e3 * g.span:.0f} mm. Largest |θ̂| at θ = 0 on the lateral grid: "
            f"{np.max(sweep.heading_residual):.1e} rad (largest |ŷ| there "
            f"{np.max(np.abs(sweep.estimate[..., 0])):.3g} m)"
        )
    return "\n".join(lines) + "\n\n" + "\n".join(f"* {n}" for n in notes)


def _pair_table(study: PairStudy) -> str:
    mixed = [k for k, (a, b) in enumerate(study.pairs) if a != b]
    same = [k for k, (a, b) in enumerate(study.pairs) if a == b]
    header = ["gap (mm)"]
    for k in mixed:
        label = "+".join(study.pairs[k])
        first = study.pairs[k][0]
        header += [f"{label}: A / A({first})", f"{label}: A / A(sum)",
                   f"{label}: superposition error", f"{label}: peak ŷ / peak ŷ({first})",
                   f"{label}: ŷ width / width({first})"]
    for k in same:
        label = "+".join(study.pairs[k])
        header += [f"{label}: A / A(one)", f"{label}: superposition error",
                   f"{label}: peak ŷ / peak ŷ(one)"]
    lines = [_row(header), "|" + "---|" * len(header)]
    amplitude, single = study.amplitude, study.single_amplitude
    superposed = study.superposed_amplitude
    error = study.superposition_error
    peak, single_peak = study.peak_estimate, study.single_peak_estimate
    width, single_width = study.estimate_width, study.single_estimate_width
    for g, gap in enumerate(study.gaps):
        row = [f"{1e3 * gap:g}"]
        for k in mixed:
            row += [f"{amplitude[k, g] / single[k, g, 0]:.3f}",
                    f"{amplitude[k, g] / superposed[k, g]:.3f}", f"{error[k, g]:.3f}",
                    f"{peak[k, g] / single_peak[k, g, 0]:.3f}",
                    f"{width[k, g] / single_width[k, g, 0]:.3f}"]
        for k in same:
            row += [f"{amplitude[k, g] / single[k, g, 0]:.3f}", f"{error[k, g]:.3f}",
                    f"{peak[k, g] / single_peak[k, g, 0]:.3f}"]
        lines.append(_row(row))
    singles = []
    for name in sorted({n for p in study.pairs for n in p}):
        k, slot = next((k, s) for k, p in enumerate(study.pairs) for s in (0, 1) if p[s] == name)
        singles.append(
            f"{name} alone: A = {1e3 * single[k, 0, slot]:.4g} mV, peak ŷ = "
            f"{1e3 * single_peak[k, 0, slot]:.4g} mm, ŷ width {1e3 * single_width[k, 0, slot]:.0f}"
            " mm"
        )
    note = (
        f"Pair {100 * study.lateral_distance:g} cm beside the path: cylinders of radius "
        f"{100 * study.radius:g} cm, sensor radius {100 * study.sensor_radius:g} cm, pass "
        f"x ∈ [{study.x[0]:g}, {study.x[-1]:g}] m in {study.x.size} poses at θ = 0, "
        f"{1e3 * study.panel_size:g} mm panels. A: largest receptor peak-to-peak at one pose. "
        + "; ".join(singles) + "."
    )
    return note + "\n\n" + "\n".join(lines)


def run_mixed_study(
    *, quick: bool = False, progress: bool | Progress = False,
    geometries: Sequence[TunnelGeometry] | None = None,
) -> MixedStudy:
    """Run both parts of the study.

    Parameters
    ----------
    quick : bool, default False
        Fewer contrasts and gaps, coarser panels and shorter plates (several times faster;
        see ``docs/mixed-materials.md`` for how far its numbers are from the full study's).
    progress : bool or callable, default False
        ``True`` prints one line per step to stderr; a callable receives the lines.
    geometries : sequence of TunnelGeometry, optional
        Tunnels of the offset sweep; default the simulation and the tank tunnel.

    Returns
    -------
    MixedStudy
    """
    if not isinstance(quick, bool):
        raise ParameterError("quick", quick, "must be True or False")
    report = progress_reporter(progress)
    start = time.perf_counter()
    if geometries is None:
        geometries = _QUICK_TUNNELS if quick else (SIMULATION_TUNNEL, TANK_TUNNEL)
    contrasts = QUICK_CONTRASTS if quick else CONTRASTS
    sweeps = tuple(offset_sweep(g, contrasts, points=9 if quick else 17,
                                refinements=1 if quick else 2, progress=report)
                   for g in geometries)
    pairs = tuple(
        pair_study(QUICK_GAPS if quick else GAPS, lateral_distance=distance,
                   poses=21 if quick else 41, panel_size=panel, progress=report)
        for distance, panel in (_QUICK_LATERAL_DISTANCES if quick else LATERAL_DISTANCES)
    )
    return MixedStudy(sweeps, pairs, quick, time.perf_counter() - start)
