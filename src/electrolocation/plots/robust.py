"""Figures of the robustness study (§3.3.2).

μ against frequency (Figure 3.3), the power-law fits of C(a), and the simulated convergence,
settling time and clearance against width.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from ..errors import ParameterError
from ._style import new_figure

__all__ = ["fits_figure", "mu_figure", "width_figure"]


def mu_figure(curves: Sequence[tuple[str, Any]], title: str = "") -> Figure:
    """μ upper bound against frequency for one or more loops, peaks marked (Figure 3.3).

    Parameters
    ----------
    curves : sequence of (label, ComplexMargin)
        The loops to draw, each with its legend label.
    title : str
        Axes title; default a description of the perturbations.

    Returns
    -------
    Figure
        The figure.
    """
    figure = new_figure(8.0, 4.5)
    ax = figure.subplots()
    for label, margin in curves:
        positive = margin.frequencies > 0
        (line,) = ax.semilogx(margin.frequencies[positive], margin.mu[positive],
                              label=f"{label}: μ_peak = {margin.mu_peak:.4f} at "
                              f"{margin.peak_frequency:.3g} rad/s → {100 * margin.margin:.2f} %")
        if margin.peak_frequency > 0:
            ax.plot(margin.peak_frequency, margin.mu_peak, "o", color=line.get_color())
    ax.set_xlabel("frequency ω (rad/s)")
    ax.set_ylabel("μ upper bound")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(title or "structured singular value, independent complex element "
                 "perturbations")
    return figure


def fits_figure(report: Any) -> Figure:
    """|C_e(a)| of each fitted element with its power law; points given zero weight crossed.

    Parameters
    ----------
    report : RobustnessReport
        The analysis (its ``fits``); y-elements on the left, θ-elements on the right.

    Returns
    -------
    Figure
        The figure.
    """
    figure = new_figure(10.0, 4.5)
    columns = {0: [], 1: []}
    for item in report.fits:
        columns[item.element.column].append(item)
    axes = figure.subplots(1, 2)
    fine = np.geomspace(report.half_widths[0], report.half_widths[-1], 200)
    units = ("V·rad/m", "V")
    for column, ax in enumerate(axes):
        for item in columns[column]:
            data = np.abs(report.matrices[:, item.element.row, item.element.column])
            (line,) = ax.loglog(report.half_widths, data, "o", ms=4)
            ax.loglog(fine, np.abs(item.fit(fine)), "-", color=line.get_color(),
                      label=f"{item.element.label}: B = {item.fit.exponent:.3f}")
            out = item.fit.outliers
            if out.size:
                ax.loglog(report.half_widths[out], data[out], "x", color="red", ms=8)
        ax.axvline(report.nominal_half_width, color="0.5", ls=":", lw=1)
        ax.set_xlabel("half-width a (m)")
        ax.set_ylabel(f"|C| ({units[column]})")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    axes[0].set_title("(A) y column")
    axes[1].set_title("(B) θ column")
    figure.suptitle("power-law fits A·a^B (robust bisquare; ×: zero weight); dotted: a_m")
    return figure


def width_figure(report: Any) -> Figure:
    """Simulated outcomes, worst settling time and clearance against Δa/a_m, margins marked.

    Parameters
    ----------
    report : RobustnessReport
        The analysis, run with simulations.

    Returns
    -------
    Figure
        Three panels.

    Raises
    ------
    ParameterError
        If the report has no simulations.
    """
    sim = report.simulated
    if sim is None:
        raise ParameterError("report", "without simulations", "analyse with simulate=True")
    figure = new_figure(12.0, 4.2)
    ax_frac, ax_settle, ax_clear = figure.subplots(1, 3)
    ratio = 100 * sim.ratio
    ax_frac.plot(ratio, sim.fraction("settled"), "o-", label="settled")
    ax_frac.plot(ratio, sim.converging.mean(axis=1), "s--", label="settled or converging")
    ax_frac.plot(ratio, sim.fraction("collided"), "x:", color="red", label="collided")
    margins = [("(a)", report.complex_independent.margin, "C2"),
               ("(b)", report.real_repeated.margin, "C3")]
    for name, value, colour in margins:
        if np.isfinite(value):
            for sign in (-1, 1):
                ax_frac.axvline(sign * 100 * value, color=colour, lw=1, ls="-.",
                                label=f"{name} ±{100 * value:.1f} %" if sign > 0 else None)
    sampled = report.linear_sweep.sampled_edges or (None, None)
    for k, edge in enumerate(sampled):
        if edge is not None:
            ax_frac.axvline(100 * edge, color="C4", lw=1, ls="--",
                            label="(c) sampled loop lost" if k == 0 or sampled[0] is None
                            else None)
    ax_frac.set_ylim(-0.05, 1.05)
    ax_frac.set_ylabel("fraction of runs")
    ax_frac.set_title("(A) convergence")
    ax_frac.legend(fontsize=7)
    ax_settle.plot(ratio, sim.worst_settling_time, "o-")
    ax_settle.set_ylabel("worst settling time (s)")
    ax_settle.set_title(f"(B) settling (NaN: not settled in {sim.duration:g} s)")
    ax_clear.plot(ratio, 1e3 * sim.min_clearance.min(axis=1), "o-")
    ax_clear.set_ylabel("minimum clearance (mm)")
    ax_clear.set_title("(C) closest approach to a wall")
    for ax in (ax_frac, ax_settle, ax_clear):
        ax.set_xlabel("Δa/a_m (%)")
        ax.grid(alpha=0.3)
        ax.axvline(0.0, color="0.5", lw=0.8)
    figure.suptitle(f"nominal design (a_m = {report.nominal_half_width:g} m) in tunnels of "
                    "other widths")
    return figure
