"""Figures of parameter sweeps: heatmaps over two axes, curves with confidence intervals.

The functions take plain arrays or :class:`xarray.DataArray` s (a sweep dataset's variables)
and return figures; they read and write nothing.
"""

from __future__ import annotations

import matplotlib
import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy import stats

from ..errors import ParameterError
from ._style import new_figure

__all__ = ["curve_figure", "draw_curve", "draw_heatmap", "heatmap_figure", "mean_ci",
           "samples_figure", "sweep_figure"]


def mean_ci(values: np.ndarray, axis: int = -1, confidence: float = 0.95
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and Student-t confidence interval of the mean along ``axis``.

    NaN values (undefined metrics, failed cells) are left out. An infinite value (a settling
    time of a run that never settles) makes the mean infinite and the interval NaN. Where
    fewer than two values remain the interval is NaN (and the mean too where none remain).

    Parameters
    ----------
    values : array_like
        Samples (e.g. a metric over seeds).
    axis : int
        The axis of the replicates.
    confidence : float
        Confidence level, in (0, 1).

    Returns
    -------
    mean, low, high : numpy.ndarray
        Shaped like ``values`` without ``axis``.
    """
    if not 0 < confidence < 1:
        raise ParameterError("confidence", confidence, "must be in (0, 1)")
    data = np.moveaxis(np.asarray(values, dtype=float), axis, -1)
    finite = np.isfinite(data)
    count = finite.sum(axis=-1)
    total = np.where(finite, data, 0.0).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(count > 0, total / np.maximum(count, 1), np.nan)
        squares = np.where(finite, (data - mean[..., None]) ** 2, 0.0).sum(axis=-1)
        sem = np.sqrt(squares / np.maximum(count - 1, 1) / np.maximum(count, 1))
    quantile = stats.t.ppf(0.5 + confidence / 2, np.maximum(count - 1, 1))
    half = np.where(count >= 2, quantile * sem, np.nan)
    high_inf, low_inf = (data == np.inf).any(axis=-1), (data == -np.inf).any(axis=-1)
    mean = np.where(high_inf, np.inf, np.where(low_inf, -np.inf, mean))
    mean = np.where(high_inf & low_inf, np.nan, mean)
    half = np.where(high_inf | low_inf, np.nan, half)
    return mean, mean - half, mean + half


def _label(data: xr.DataArray) -> str:
    units = data.attrs.get("units")
    return f"{data.name} ({units})" if units and units != "1" else str(data.name)


def draw_heatmap(ax: Axes, values: np.ndarray, x_values: np.ndarray, y_values: np.ndarray, *,
                 x_label: str = "", y_label: str = "", label: str = "",
                 annotate: bool = True) -> object:
    """Draw ``values[j, i]`` at ``(x_values[i], y_values[j])`` as a table of coloured cells.

    Non-finite cells are drawn grey. The axes are categorical (one cell per value), so
    string, unevenly spaced and boolean coordinates all work.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    values : array_like, shape ``(len(y_values), len(x_values))``
        The cell values.
    x_values, y_values : array_like
        The coordinates along the columns and rows.
    x_label, y_label, label : str
        Axis labels and the colour bar's label.
    annotate : bool
        Write each finite value in its cell.

    Returns
    -------
    matplotlib.image.AxesImage
    """
    values = np.asarray(values, dtype=float)
    x_values, y_values = np.asarray(x_values), np.asarray(y_values)
    if values.shape != (y_values.size, x_values.size):
        raise ParameterError("values", values.shape,
                             f"needs shape ({y_values.size}, {x_values.size}) (y, x)")
    masked = np.ma.masked_invalid(values)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="0.8")
    image = ax.imshow(masked, origin="lower", aspect="auto", cmap=cmap,
                      interpolation="nearest")
    ax.set_xticks(range(x_values.size), [f"{v:g}" if isinstance(v, float | np.floating)
                                         else str(v) for v in x_values])
    ax.set_yticks(range(y_values.size), [f"{v:g}" if isinstance(v, float | np.floating)
                                         else str(v) for v in y_values])
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.figure.colorbar(image, ax=ax, label=label)
    if annotate and values.size <= 400:
        finite = values[np.isfinite(values)]
        middle = 0.5 * (finite.min() + finite.max()) if finite.size else 0.0
        for (j, i), value in np.ndenumerate(values):
            text = f"{value:.3g}" if np.isfinite(value) else ("∞" if value > 0 else "–")
            ax.text(i, j, text, ha="center", va="center", fontsize=7,
                    color="white" if np.isfinite(value) and value < middle else "black")
    return image


def draw_curve(ax: Axes, x_values: np.ndarray, replicates: np.ndarray, *, label: str = "",
               confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Draw the mean over replicates against ``x_values``, with its confidence band.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw.
    x_values : array_like, shape ``(n,)``
        Abscissae (numbers).
    replicates : array_like, shape ``(n, r)``
        The values of ``r`` replicates (seeds) at each abscissa.
    label : str
        Legend label of the line.
    confidence : float
        Confidence level of the band.

    Returns
    -------
    mean, low, high : numpy.ndarray
        What was drawn.
    """
    x_values = np.asarray(x_values, dtype=float)
    replicates = np.asarray(replicates, dtype=float)
    if replicates.ndim == 1:
        replicates = replicates[:, None]
    if replicates.shape[0] != x_values.size:
        raise ParameterError("replicates", replicates.shape,
                             f"needs {x_values.size} rows (one per x value)")
    mean, low, high = mean_ci(replicates, axis=1, confidence=confidence)
    (line,) = ax.plot(x_values, mean, marker="o", label=label or None)
    ax.fill_between(x_values, low, high, color=line.get_color(), alpha=0.25, linewidth=0)
    return mean, low, high


def heatmap_figure(data: xr.DataArray, x: str, y: str, *, title: str = "") -> Figure:
    """Heatmap of ``data`` over two of its dimensions, averaged over the others (seeds).

    Parameters
    ----------
    data : xarray.DataArray
        A metric of a sweep dataset.
    x, y : str
        The dimensions along the columns and the rows.
    title : str
        Figure title (default: the metric and what was averaged).

    Returns
    -------
    matplotlib.figure.Figure
    """
    for dim in (x, y):
        if dim not in data.dims:
            raise ParameterError("dimension", dim, f"not one of {list(data.dims)}")
    others = [dim for dim in data.dims if dim not in (x, y)]
    table = data.transpose(y, x, *others).values.reshape(data.sizes[y], data.sizes[x], -1)
    mean, _, _ = mean_ci(table, axis=-1)
    figure = new_figure(6.5, 4.5)
    ax = figure.add_subplot()
    draw_heatmap(ax, mean, data[x].values, data[y].values, x_label=x, y_label=y,
                 label=_label(data))
    averaged = f" (mean over {', '.join(others)}; grey: undefined)" if others else ""
    ax.set_title(title or f"{data.name}{averaged}", fontsize=9)
    return figure


def curve_figure(data: xr.DataArray, x: str, *, hue: str | None = None,
                 replicate: str = "seed", confidence: float = 0.95,
                 title: str = "") -> Figure:
    """Mean of ``data`` over the replicates against ``x``, one line per ``hue`` value.

    Parameters
    ----------
    data : xarray.DataArray
        A metric of a sweep dataset.
    x : str
        The dimension along the abscissa (numeric).
    hue : str, optional
        A dimension drawn as separate lines; any other dimension is pooled with the replicates.
    replicate : str
        The dimension of the replicates (the confidence interval is over it).
    confidence : float
        Confidence level of the bands.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if x not in data.dims:
        raise ParameterError("x", x, f"not one of {list(data.dims)}")
    if hue is not None and hue not in data.dims:
        raise ParameterError("hue", hue, f"not one of {list(data.dims)}")
    figure = new_figure(6.5, 4.5)
    ax = figure.add_subplot()
    numeric = np.issubdtype(data[x].dtype, np.number) and data[x].dtype != bool
    positions = data[x].values.astype(float) if numeric else np.arange(data.sizes[x])
    groups = [(None, data)] if hue is None else [
        (value, data.sel({hue: value})) for value in data[hue].values]
    for value, part in groups:
        pooled = [dim for dim in part.dims if dim != x]
        if replicate in pooled:  # the replicates last
            pooled = [dim for dim in pooled if dim != replicate] + [replicate]
        table = part.transpose(x, *pooled).values.reshape(part.sizes[x], -1)
        draw_curve(ax, positions, table, confidence=confidence,
                   label="" if hue is None else f"{hue} = {value}")
    if not numeric:
        ax.set_xticks(positions, [str(v) for v in data[x].values])
    ax.set_xlabel(x)
    ax.set_ylabel(_label(data))
    if hue is not None:
        ax.legend(fontsize=8)
    ax.set_title(title or f"{data.name}: mean over {replicate}, {confidence:.0%} CI",
                 fontsize=9)
    return figure


def samples_figure(data: xr.DataArray, keys: list[str]) -> Figure:
    """Plot the metric of random samples against each sampled value (mean over seeds).

    Parameters
    ----------
    data : xarray.DataArray
        A metric with a ``sample`` dimension (and coordinates ``keys`` along it).
    keys : list of str
        The sampled keys (one panel each).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if "sample" not in data.dims:
        raise ParameterError("data", data.name, "has no sample dimension")
    figure = new_figure(4.0 * max(len(keys), 1), 3.8)
    axes = figure.subplots(1, max(len(keys), 1), squeeze=False)[0]
    others = [dim for dim in data.dims if dim != "sample"]
    table = data.transpose("sample", *others).values.reshape(data.sizes["sample"], -1)
    mean, _, _ = mean_ci(table, axis=-1)
    for ax, key in zip(axes, keys, strict=True):
        ax.scatter(data[key].values, mean, s=18)
        ax.set_xlabel(key)
        ax.set_ylabel(_label(data))
    figure.suptitle(f"{data.name} (mean over {', '.join(others) or 'nothing'})", fontsize=9)
    return figure


def sweep_figure(dataset: xr.Dataset, metric: str) -> Figure:
    """Draw the default figure of one metric of a sweep, chosen by its dimensions.

    One grid axis: a curve with confidence band over seeds. Two or more: a heatmap over the
    first two, with one panel per value of a third and any others averaged. Random samples:
    the metric against each sampled key.

    Parameters
    ----------
    dataset : xarray.Dataset
        A sweep dataset (:func:`electrolocation.sweep.open_sweep`).
    metric : str
        One of its variables.

    Returns
    -------
    matplotlib.figure.Figure
    """
    if metric not in dataset.data_vars:
        raise ParameterError("metric", metric, f"not one of {sorted(dataset.data_vars)}")
    data = dataset[metric].where(dataset["status"] == 1)
    data.attrs = dataset[metric].attrs
    data.name = metric
    if "sample" in data.dims:
        keys = [name for name, coord in dataset.coords.items()
                if coord.dims == ("sample",) and name != "sample"]
        return samples_figure(data, keys)
    grid = [dim for dim in data.dims if dim != "seed"]
    if not grid:
        return curve_figure(data.expand_dims(point=[0]), "point")
    if len(grid) == 1:
        return curve_figure(data, grid[0])
    if len(grid) == 2:
        return heatmap_figure(data, grid[1], grid[0])
    third = grid[2]
    values = data[third].values
    figure = new_figure(5.5 * values.size, 4.5)
    axes = figure.subplots(1, values.size, squeeze=False)[0]
    for ax, value in zip(axes, values, strict=True):
        part = data.sel({third: value})
        others = [dim for dim in part.dims if dim not in grid[:2]]
        table = part.transpose(grid[0], grid[1], *others).values.reshape(
            part.sizes[grid[0]], part.sizes[grid[1]], -1)
        mean, _, _ = mean_ci(table, axis=-1)
        draw_heatmap(ax, mean, part[grid[1]].values, part[grid[0]].values,
                     x_label=grid[1], y_label=grid[0], label=_label(data))
        ax.set_title(f"{third} = {value}", fontsize=9)
    figure.suptitle(f"{metric} (mean over the other dimensions; grey: undefined)", fontsize=9)
    return figure
