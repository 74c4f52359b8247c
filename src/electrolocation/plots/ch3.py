"""Counterparts of the Chapter-3 figures: extraction functions (Figure 3.1)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..wfi import Design
from ._style import new_figure

__all__ = ["extraction_figure"]


def extraction_figure(design: Design, title: str) -> Figure:
    """Designed state-extraction functions against their sinusoidal approximations.

    Each approximation is scaled to the least-squares fit of the designed function, so the
    shapes can be compared; the legend gives the correlation coefficient.

    Parameters
    ----------
    design : Design
        The WFI design; ``sin γ`` / ``sin 4γ`` are compared when it is on absolute-valued
        images (``rectify``), else ``sin γ`` / ``sin 2γ``.
    title : str
        Figure title.

    Returns
    -------
    Figure
        Two panels, the y- and θ-extraction functions.
    """
    gamma = design.basis.gamma
    fine = np.linspace(0.0, 2.0 * np.pi, 361)
    orders = (1, 4) if design.rectify else (1, 2)
    figure = new_figure(11.0, 4.0)
    axes = figure.subplots(1, 2)
    labels = ("(A) y-extraction function", "(B) θ-extraction function")
    for ax, function, order, label in zip(axes, design.extraction, orders, labels, strict=True):
        basis = np.sin(order * gamma)
        scale = function @ basis / (basis @ basis)
        correlation = np.corrcoef(function, basis)[0, 1]
        ax.plot(np.degrees(gamma), function, "o-", label="designed (Eq. 3.5)")
        ax.plot(np.degrees(fine), scale * np.sin(order * fine), "--",
                label=f"{scale:.3g}·sin {order}γ (r = {correlation:.4f})")
        ax.set_xlabel("receptor angle γ (deg)")
        ax.set_xticks(np.arange(0, 361, 45))
        ax.set_title(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("weight (m/(V·rad) for y, 1/V for θ)")
    figure.suptitle(title)
    return figure
