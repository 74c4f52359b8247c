"""Figure of the mixed-materials study (:mod:`electrolocation.jobs.studies.mixed`).

Conductors are grey and insulators brown, as in the dissertation's figures; a conductor–
insulator pair is drawn in purple.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from ..errors import ParameterError
from ._style import CONDUCTOR_COLOUR, INSULATOR_COLOUR, new_figure

__all__ = ["MIXED_COLOUR", "mixed_study_figure"]

#: Colour of a conductor–insulator pair.
MIXED_COLOUR = "tab:purple"
_GEOMETRY_STYLES = (("tab:blue", "o"), ("tab:orange", "s"), ("tab:green", "^"))
_MATERIAL_COLOURS = {"aluminium": CONDUCTOR_COLOUR, "steel": CONDUCTOR_COLOUR,
                     "pvc": INSULATOR_COLOUR, "wood": INSULATOR_COLOUR, "glass": INSULATOR_COLOUR}


def _pair_colour(pair: tuple[str, str]) -> str:
    if pair[0] != pair[1]:
        return MIXED_COLOUR
    colour = _MATERIAL_COLOURS.get(pair[0], "tab:red")
    return "0.25" if colour == CONDUCTOR_COLOUR else colour


def _contrast_positions(contrasts: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The x positions on a log axis: 0 and ∞ placed one decade beyond the finite contrasts."""
    finite = contrasts[np.isfinite(contrasts) & (contrasts > 0)]
    low = finite.min() / 10 if finite.size else 1e-1
    high = finite.max() * 10 if finite.size else 1e1
    positions = np.where(contrasts == 0, low, np.where(np.isinf(contrasts), high, contrasts))
    return positions, low, high


def _draw_offsets(ax: Axes, sweeps: tuple[Any, ...]) -> None:
    low = high = None
    for sweep, (colour, marker) in zip(sweeps, _GEOMETRY_STYLES, strict=False):
        x, low, high = _contrast_positions(sweep.contrasts)
        g = sweep.geometry
        ax.plot(x, sweep.relative_offset, marker=marker, color=colour,
                label=f"{g.name} (a = {g.half_width:g} m, R = {g.sensor_radius:g} m)")
        ax.plot([low], [sweep.analytic_offset / g.half_width], marker=marker, color=colour,
                markerfacecolor="none", markersize=12, linestyle="none")
        missing = x[np.isnan(sweep.offset)]
        for position in missing:
            ax.axvline(position, color="0.6", linestyle=":", linewidth=1)
    ax.set_xscale("log")
    if low is not None:
        ticks = [low, *[10.0**k for k in range(int(math.log10(low)) + 1,
                                               round(math.log10(high)))], high]
        ax.set_xticks(ticks)
        ax.set_xticklabels(["0"] + [f"$10^{{{round(math.log10(t))}}}$" for t in ticks[1:-1]]
                           + ["∞"], fontsize=8)
    ax.set_xticks([], minor=True)
    lowest = np.nanmin([np.nanmin(sweep.relative_offset) for sweep in sweeps])
    if np.isfinite(lowest) and lowest < 0:
        ax.set_ylim(1.6 * lowest, 0.1 * abs(lowest))  # room for the legend below the data
    ax.axhline(0.0, color="0.3", linewidth=0.6)
    ax.set_xlabel("lower-wall contrast c = σ_w / σ_water  (upper wall: aluminium)")
    ax.set_ylabel("settled offset y* / a  (< 0: towards the lower wall)")
    ax.set_title("(A) settled offset against contrast", fontsize=10)
    ax.plot([], [], marker="o", color="0.3", markerfacecolor="none", markersize=12,
            linestyle="none", label="analytic mixed tunnel (c = 0)")
    ax.plot([], [], color="0.6", linestyle=":", label="no root (c = 1: one wall)")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)


def _draw_estimates(ax: Axes, sweep: Any) -> None:
    g = sweep.geometry
    y = sweep.lateral / g.half_width
    chosen = [i for i, c in enumerate(sweep.contrasts)
              if c in (0.0, 1e-2, 1.0, 10.0, 1e2) or math.isinf(c)]
    colours = {0.0: INSULATOR_COLOUR, math.inf: CONDUCTOR_COLOUR}
    cycle = iter(("tab:red", "tab:green", "tab:cyan", "tab:olive", "tab:pink"))
    scale = np.max(np.abs(sweep.estimate[..., 0]))
    limit = 0.25 * scale
    for i in chosen:
        c = sweep.contrasts[i]
        colour = colours.get(c) or next(cycle)
        label = "0 (insulator)" if c == 0 else "∞ (conductor)" if math.isinf(c) else f"{c:g}"
        ax.plot(y, sweep.estimate[i, :, 0], color=colour, label=f"c = {label}")
        if not math.isnan(sweep.offset[i]):
            ax.plot(sweep.offset[i] / g.half_width, 0.0, "o", color=colour, markersize=4)
    ax.axhline(0.0, color="0.3", linewidth=0.6)
    ax.axvline(0.0, color="0.3", linewidth=0.6)
    ax.set_ylim(-limit, limit)
    ax.set_xlabel("lateral position y / a  (θ = 0)")
    ax.set_ylabel("ŷ (m), mixed estimator designed on the conducting tunnel")
    ax.set_title(f"(B) ŷ(y) in the {g.name}; dots: roots y*", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)


def _draw_pair_layout(ax: Axes, pairs: tuple[Any, ...]) -> None:
    study = pairs[0]
    gap = study.gaps[0]
    centre = study.radius + gap / 2
    k = next((k for k, p in enumerate(study.pairs) if p[0] != p[1]), 0)
    for x, name in zip((-centre, centre), study.pairs[k], strict=True):
        for p in pairs:
            colour = _MATERIAL_COLOURS.get(name, "tab:red")
            ax.add_patch(Circle((x, p.lateral_distance), study.radius, facecolor=colour,
                                edgecolor="0.2", linewidth=0.6, alpha=1.0 if p is study else 0.35))
    ax.plot(study.x, np.zeros_like(study.x), color="tab:blue", linewidth=1)
    ax.add_patch(Circle((0.0, 0.0), study.sensor_radius, facecolor="none", edgecolor="tab:blue"))
    ax.annotate("sensor path, θ = 0", (study.x[0], 0.0), xytext=(0, -14),
                textcoords="offset points", fontsize=8, color="tab:blue")
    for p in pairs:
        ax.annotate(f"{100 * p.lateral_distance:g} cm", (centre + study.radius, p.lateral_distance),
                    xytext=(6, -3), textcoords="offset points", fontsize=8)
    ax.set_aspect("equal")
    ax.set_xlim(study.x[0], study.x[-1])
    top = max(p.lateral_distance for p in pairs) + 2 * study.radius
    ax.set_ylim(-2.5 * study.sensor_radius, top)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"(C) pair layout (gap {1e3 * gap:g} mm shown; aluminium grey, PVC brown)",
                 fontsize=10)


def _draw_pass(ax: Axes, study: Any, quantity: str, title: str) -> None:
    g = 0
    receptor = study.pair_images.shape[-1] // 4  # γ = 90°: facing the pair
    mixed = next((k for k, p in enumerate(study.pairs) if p[0] != p[1]), 0)

    def series(kind: str, k: int, slot: int | None = None) -> np.ndarray:
        if quantity == "image":
            if kind == "pair":
                return 1e3 * study.pair_images[k, g, :, receptor]
            if kind == "sum":
                return 1e3 * study.single_images[k, g].sum(axis=0)[:, receptor]
            return 1e3 * study.single_images[k, g, slot, :, receptor]
        if kind == "pair":
            return 1e3 * study.pair_estimate[k, g, :, 0]
        if kind == "sum":
            return 1e3 * study.superposed_estimate[k, g, :, 0]
        return 1e3 * study.single_estimate[k, g, slot, :, 0]

    for k, pair in enumerate(study.pairs):
        ax.plot(study.x, series("pair", k), color=_pair_colour(pair), linewidth=1.8 if k == mixed
                else 1.0, label=f"{'+'.join(pair)} pair")
    for slot, name in enumerate(study.pairs[mixed]):
        ax.plot(study.x, series("single", mixed, slot), linestyle="--",
                color=_MATERIAL_COLOURS.get(name, "tab:red"), label=f"{name} alone")
    ax.plot(study.x, series("sum", mixed), linestyle=":", color="k",
            label=f"{'+'.join(study.pairs[mixed])}: sum of singles")
    ax.axhline(0.0, color="0.3", linewidth=0.6)
    ax.set_xlabel("sensor x (m)")
    ax.set_ylabel("image at γ = 90° (mV)" if quantity == "image" else "ŷ (mm)")
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)


def _draw_superposition(ax: Axes, pairs: tuple[Any, ...]) -> None:
    styles = ("-", "--", "-.", ":")
    for study, style in zip(pairs, styles, strict=False):
        for k, pair in enumerate(study.pairs):
            ax.plot(1e3 * study.gaps, study.superposition_error[k], linestyle=style,
                    marker="o", markersize=3, color=_pair_colour(pair),
                    label=f"{'+'.join(pair)}, {100 * study.lateral_distance:g} cm")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("gap between the cylinders (mm)")
    ax.set_ylabel("‖pair − (single₁ + single₂)‖ / ‖pair‖")
    ax.set_title("(F) superposition error against gap", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3, which="both")


def mixed_study_figure(study: Any) -> Figure:
    """Six panels of the mixed-materials study.

    Offset against contrast, ŷ(y) curves, the pair layout, the image along a pass at the
    nearest lateral distance and ŷ along a pass at the farthest (both at the smallest gap), and
    the superposition error against the gap.

    Parameters
    ----------
    study : MixedStudy
        The study (:func:`~electrolocation.jobs.studies.mixed.run_mixed_study`).

    Returns
    -------
    Figure
        The figure.

    Raises
    ------
    ParameterError
        If ``study`` is not a mixed study.
    """
    if not all(hasattr(study, name) for name in ("offsets", "pairs")):
        raise ParameterError("study", type(study).__name__,
                             "must be a MixedStudy (run_mixed_study())")
    figure = new_figure(16.0, 9.0)
    axes = figure.subplots(2, 3)
    _draw_offsets(axes[0, 0], study.offsets)
    _draw_estimates(axes[0, 1], study.offsets[-1])
    _draw_pair_layout(axes[0, 2], study.pairs)
    near, far = study.pairs[0], study.pairs[-1]
    _draw_pass(axes[1, 0], near, "image",
               f"(D) image along the pass, {100 * near.lateral_distance:g} cm, gap "
               f"{1e3 * near.gaps[0]:g} mm")
    _draw_pass(axes[1, 1], far, "estimate",
               f"(E) ŷ along the pass, {100 * far.lateral_distance:g} cm, gap "
               f"{1e3 * far.gaps[0]:g} mm")
    _draw_superposition(axes[1, 2], study.pairs)
    mode = "quick settings" if study.quick else "full settings"
    figure.suptitle(f"Mixed conductive / insulating environments (BEM 2.5d, DC; {mode})")
    return figure
