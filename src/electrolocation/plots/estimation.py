"""Figures of the estimator comparison: error against sensor noise, one line per estimator."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from ..errors import ParameterError
from ._style import new_figure

__all__ = ["error_against_noise_figure"]


def error_against_noise_figure(noise: np.ndarray, lateral: Mapping[str, np.ndarray],
                               heading: Mapping[str, np.ndarray], *, title: str = "") -> Figure:
    """Settled RMS errors of ``ŷ`` and ``θ̂`` against the noise level, one line per estimator.

    Parameters
    ----------
    noise : array_like, shape ``(L,)``
        White noise per sample, V (drawn in mV; a zero level is drawn at the left edge).
    lateral : mapping of str to array_like, shape ``(L,)``
        RMS error of ``ŷ`` per estimator, m (drawn in mm; NaN: not drawn).
    heading : mapping of str to array_like, shape ``(L,)``
        RMS error of ``θ̂`` per estimator, rad (drawn in degrees).
    title : str, optional
        Figure title.

    Returns
    -------
    Figure
        Two panels, ``ŷ`` left and ``θ̂`` right, logarithmic axes.
    """
    levels = np.asarray(noise, dtype=float).ravel()
    if levels.size == 0 or np.any(levels < 0) or not np.all(np.isfinite(levels)):
        raise ParameterError("noise", levels.tolist(), "must be finite, non-negative levels")
    if set(lateral) != set(heading) or not lateral:
        raise ParameterError("heading", sorted(heading), "must name the same estimators as "
                             "lateral")
    positive = levels[levels > 0]
    floor = positive.min() / 3.0 if positive.size else 1e-4
    x = 1e3 * np.where(levels > 0, levels, floor)
    figure = new_figure(10.0, 4.2)
    axes = figure.subplots(1, 2)
    for ax, values, scale, label in ((axes[0], lateral, 1e3, "settled RMS error of ŷ (mm)"),
                                     (axes[1], heading, float(np.degrees(1.0)),
                                      "settled RMS error of θ̂ (°)")):
        for name, series in values.items():
            series = np.asarray(series, dtype=float).ravel()
            if series.shape != levels.shape:
                raise ParameterError(name, series.shape, f"must have {levels.size} values, "
                                     "one per noise level")
            ax.loglog(x, np.maximum(scale * series, 1e-6), "o-", label=name)
        ax.set_xlabel("noise per sample (mV); leftmost: none")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    if title:
        figure.suptitle(title)
    return figure
