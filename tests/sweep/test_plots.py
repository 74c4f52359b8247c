"""Sweep figures: what is drawn (data of images and lines, bands, labels)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from matplotlib.collections import PathCollection, PolyCollection
from matplotlib.image import AxesImage

from electrolocation.errors import ParameterError
from electrolocation.plots.sweep import (
    curve_figure,
    draw_heatmap,
    heatmap_figure,
    mean_ci,
    sweep_figure,
)

T_975_2 = 4.302652729911275  # Student t, 97.5 % quantile, 2 degrees of freedom (tables)
T_975_1 = 12.706204736174705  # … 1 degree of freedom


def test_mean_ci_against_tables():
    mean, low, high = mean_ci(np.array([1.0, 2.0, 3.0]))
    assert mean == pytest.approx(2.0)
    half = T_975_2 * 1.0 / np.sqrt(3.0)  # sample std 1, n = 3
    assert (low, high) == (pytest.approx(2.0 - half), pytest.approx(2.0 + half))
    mean, low, high = mean_ci(np.array([[1.0, 3.0, np.nan], [5.0, np.nan, np.nan],
                                        [1.0, 3.0, np.inf]]), axis=1)
    assert mean[0] == pytest.approx(2.0) and mean[1] == pytest.approx(5.0)
    assert high[0] - mean[0] == pytest.approx(T_975_1 * np.sqrt(2.0) / np.sqrt(2.0))
    assert np.isnan(low[1]) and np.isnan(high[1])  # one value: no interval
    assert mean[2] == np.inf and np.isnan(low[2])  # a run that never settles is not averaged away
    with pytest.raises(ParameterError):
        mean_ci(np.ones(3), confidence=1.5)


def _dataset(shape=(3, 2, 4), dims=("a", "b", "seed"), rng=None):
    values = rng.normal(size=shape)
    coords = {dim: np.arange(n) * 0.5 + 1.0 for dim, n in zip(dims, shape, strict=True)}
    coords["seed"] = np.arange(shape[-1])
    data = xr.Dataset({"m": (dims, values, {"units": "s"}),
                       "status": (dims, np.ones(shape, dtype=np.int8))}, coords=coords)
    return data, values


def test_heatmap_shows_the_seed_means(rng):
    data, values = _dataset(rng=rng)
    figure = heatmap_figure(data["m"], x="b", y="a")
    ax = figure.axes[0]
    image = next(a for a in ax.get_children() if isinstance(a, AxesImage))
    np.testing.assert_allclose(image.get_array(), values.mean(axis=-1))  # rows a, columns b
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "1.5"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["1", "1.5", "2"]
    assert ax.get_xlabel() == "b" and ax.get_ylabel() == "a"
    assert figure.axes[1].get_ylabel() == "m (s)"  # the colour bar
    with pytest.raises(ParameterError):
        heatmap_figure(data["m"], x="b", y="nope")


def test_heatmap_masks_undefined_cells():
    from electrolocation.plots._style import new_figure

    ax = new_figure().add_subplot()
    values = np.array([[1.0, np.nan], [np.inf, 4.0]])
    image = draw_heatmap(ax, values, np.array(["x", "y"]), np.array([True, False]))
    assert image.get_array().mask.tolist() == [[False, True], [True, False]]
    texts = sorted(t.get_text() for t in ax.texts)
    assert texts == ["1", "4", "–", "∞"]
    with pytest.raises(ParameterError):
        draw_heatmap(ax, values, np.arange(3), np.arange(2))


def test_curve_with_confidence_band(rng):
    data, values = _dataset(shape=(5, 6), dims=("a", "seed"), rng=rng)
    figure = curve_figure(data["m"], "a")
    ax = figure.axes[0]
    (line,) = ax.get_lines()
    np.testing.assert_allclose(line.get_xdata(), data["a"].values)
    np.testing.assert_allclose(line.get_ydata(), values.mean(axis=1))
    band = next(c for c in ax.collections if isinstance(c, PolyCollection))
    vertices = band.get_paths()[0].vertices
    sem = values.std(axis=1, ddof=1) / np.sqrt(6)
    from scipy.stats import t

    half = t.ppf(0.975, 5) * sem
    assert vertices[:, 1].max() == pytest.approx((values.mean(axis=1) + half).max())
    assert vertices[:, 1].min() == pytest.approx((values.mean(axis=1) - half).min())
    assert ax.get_ylabel() == "m (s)"


def test_curve_with_hue_and_string_axis(rng):
    data, _ = _dataset(shape=(2, 3, 4), dims=("a", "b", "seed"), rng=rng)
    data = data.assign_coords(b=["x", "y", "z"])
    figure = curve_figure(data["m"], "b", hue="a")
    ax = figure.axes[0]
    assert len(ax.get_lines()) == 2
    assert [t.get_text() for t in ax.get_xticklabels()] == ["x", "y", "z"]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["a = 1.0", "a = 1.5"]


def test_sweep_figure_picks_the_layout(rng):
    one, _ = _dataset(shape=(4, 3), dims=("a", "seed"), rng=rng)
    assert len(sweep_figure(one, "m").axes[0].get_lines()) == 1
    two, values = _dataset(rng=rng)
    two["status"][0, 0, :] = 2  # failed cells are not drawn
    image = next(a for a in sweep_figure(two, "m").axes[0].get_children()
                 if isinstance(a, AxesImage))
    expected = values.mean(axis=-1)
    expected[0, 0] = np.nan
    np.testing.assert_allclose(image.get_array().filled(np.nan), expected)
    three, _ = _dataset(shape=(2, 3, 4, 2), dims=("a", "b", "c", "seed"), rng=rng)
    figure = sweep_figure(three, "m")
    panels = [ax for ax in figure.axes if any(isinstance(a, AxesImage)
                                             for a in ax.get_children())]
    assert len(panels) == 4  # one per value of c
    assert panels[0].get_title() == "c = 1.0"
    samples = xr.Dataset(
        {"m": (("sample", "seed"), rng.normal(size=(5, 2))),
         "status": (("sample", "seed"), np.ones((5, 2), dtype=np.int8))},
        coords={"sample": np.arange(5), "seed": [0, 1],
                "vehicle.speed": ("sample", np.linspace(0.1, 0.2, 5))})
    figure = sweep_figure(samples, "m")
    scatter = next(c for c in figure.axes[0].collections if isinstance(c, PathCollection))
    np.testing.assert_allclose(scatter.get_offsets()[:, 0], np.linspace(0.1, 0.2, 5))
    np.testing.assert_allclose(scatter.get_offsets()[:, 1], samples["m"].mean("seed"))
    with pytest.raises(ParameterError):
        sweep_figure(one, "nope")
