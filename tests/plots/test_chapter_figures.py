"""What the Chapter 2 and 3 figures and the robustness figures draw."""

import numpy as np
import pytest

from electrolocation.control.feedback import real_root_gains
from electrolocation.field import Tunnel, Wall
from electrolocation.jobs.robust import DesignedC, analyse_robustness
from electrolocation.plots.ch2 import image_variation
from electrolocation.plots.ch3 import extraction_figure
from electrolocation.plots.robust import fits_figure, mu_figure, width_figure
from electrolocation.sensor import RingSensor
from electrolocation.wfi import design

SENSOR = RingSensor()
#: The receptor angles of a closed curve: 0°, 22.5°, …, 360° (the first receptor repeated).
CLOSED_DEGREES = np.append(np.degrees(SENSOR.gamma), 360.0)


def _closed(values):
    return np.append(values, values[:1])


def test_image_variation_draws_each_image_in_millivolts_around_the_ring():
    lateral = [0.06, 0.1]
    angular = np.radians([-30.0, 0.0, 30.0])
    figure = image_variation(Wall(), SENSOR, lateral=lateral, lateral_heading=0.0,
                             angular=angular, angular_offset=0.08, title="Figure 2.5")
    ax_a, ax_b = figure.axes
    assert figure.get_suptitle() == "Figure 2.5"
    assert ax_a.get_title() == "(A) lateral offset, θ = 0°"
    assert ax_b.get_title() == "(B) angular offset, y = 8.0 cm"
    assert ax_a.get_ylabel() == "electric image Φ (mV)"
    assert ax_a.get_xlabel() == ax_b.get_xlabel() == "receptor angle γ (deg)"
    assert ax_a.get_xlim() == (0.0, 360.0)
    assert [t.get_text() for t in ax_a.get_legend().get_texts()] == ["y = 6.0 cm", "y = 10.0 cm"]
    assert [t.get_text() for t in ax_b.get_legend().get_texts()] == ["θ = -30°", "θ = 0°",
                                                                    "θ = 30°"]
    poses = [(0.0, y, 0.0) for y in lateral], [(0.0, 0.08, t) for t in angular]
    for ax, group in zip((ax_a, ax_b), poses, strict=True):
        assert len(ax.get_lines()) == len(group)
        for line, pose in zip(ax.get_lines(), group, strict=True):
            np.testing.assert_allclose(line.get_xdata(), CLOSED_DEGREES)
            np.testing.assert_allclose(line.get_ydata(), 1e3 * _closed(Wall().image(SENSOR, pose)))
    # physics in the drawing: heading along the wall (θ = 0), the receptor facing the wall on
    # y = 0 (γ = 270°) sees the largest image, and the image weakens further from the wall
    peaks = [line.get_xdata()[np.argmax(line.get_ydata())] for line in ax_a.get_lines()]
    assert peaks == [270.0, 270.0]
    heights = [line.get_ydata().max() for line in ax_a.get_lines()]
    assert heights[0] > heights[1] > 0
    # turning by θ moves the peak by −θ around the ring
    peaks_b = [line.get_xdata()[np.argmax(line.get_ydata())] for line in ax_b.get_lines()]
    np.testing.assert_allclose(peaks_b, (270.0 - np.degrees(angular)) % 360, atol=11.25)


@pytest.mark.parametrize("rectify", [False, True])
def test_extraction_figure_draws_the_design_and_its_least_squares_sinusoid(rectify):
    result = design(Tunnel(0.15), SENSOR, (0.0, 0.0, 0.0), rectify=rectify)
    figure = extraction_figure(result, "Figure 3.1")
    assert figure.get_suptitle() == "Figure 3.1"
    gamma = SENSOR.gamma
    orders = (1, 4) if rectify else (1, 2)
    for ax, function, order in zip(figure.axes, result.extraction, orders, strict=True):
        designed, approximation = ax.get_lines()
        np.testing.assert_allclose(designed.get_xydata(),
                                   np.column_stack([np.degrees(gamma), function]))
        # the sinusoid is scaled by the least-squares fit to the designed function
        basis = np.sin(order * gamma)[:, None]
        (scale,), *_ = np.linalg.lstsq(basis, function, rcond=None)
        fine = np.radians(approximation.get_xdata())
        assert fine[0] == 0.0 and fine[-1] == pytest.approx(2 * np.pi)
        np.testing.assert_allclose(approximation.get_ydata(), scale * np.sin(order * fine),
                                   rtol=1e-10, atol=1e-12 * abs(scale))
        r = np.corrcoef(function, basis[:, 0])[0, 1]
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert labels[0] == "designed (Eq. 3.5)"
        assert f"sin {order}γ" in labels[1] and f"r = {r:.4f}" in labels[1]
        if not rectify:
            # Figure 3.1: for the centred conducting tunnel the designed functions are close to
            # sin γ (y) and sin 2γ (θ)
            assert r > 0.99
    assert [ax.get_title() for ax in figure.axes] == ["(A) y-extraction function",
                                                     "(B) θ-extraction function"]


@pytest.fixture(scope="module")
def report():
    widths = np.linspace(0.1, 0.2, 5)
    return analyse_robustness(DesignedC(), widths, 0.15, 0.15, real_root_gains(0.15, -3.5),
                              duration=2.0, initial_conditions=[(0.5, 0.0), (0.0, 0.5)])


def test_mu_figure_draws_mu_against_frequency_with_its_peak(report):
    margin = report.complex_independent
    (ax,) = mu_figure([("designed", margin)], "Figure 3.3").axes
    curve, peak = ax.get_lines()
    positive = margin.frequencies > 0
    np.testing.assert_allclose(curve.get_xdata(), margin.frequencies[positive])
    np.testing.assert_allclose(curve.get_ydata(), margin.mu[positive])
    assert ax.get_xscale() == "log"
    # the marked peak is the curve's maximum, and the legend's margin is its inverse
    np.testing.assert_allclose(peak.get_xydata(), [[margin.peak_frequency, margin.mu_peak]])
    assert margin.mu_peak >= curve.get_ydata().max() * (1 - 1e-9)
    (label,) = [t.get_text() for t in ax.get_legend().get_texts()]
    assert label.startswith("designed: μ_peak = ")
    assert f"{100 / margin.mu_peak:.2f} %" in label
    assert ax.get_title() == "Figure 3.3" and ax.get_ylabel() == "μ upper bound"


def test_fits_figure_draws_each_element_and_its_power_law(report):
    figure = fits_figure(report)
    fitted = {0: [], 1: []}
    for item in report.fits:
        fitted[item.element.column].append(item)
    for column, ax in enumerate(figure.axes):
        assert ax.get_xscale() == ax.get_yscale() == "log"
        points = [line for line in ax.get_lines() if line.get_marker() == "o"]
        curves = [line for line in ax.get_lines() if line.get_linestyle() == "-"]
        assert len(points) == len(curves) == len(fitted[column]) > 0
        for item, dots, curve in zip(fitted[column], points, curves, strict=True):
            element = item.element
            np.testing.assert_allclose(dots.get_xdata(), report.half_widths)
            np.testing.assert_allclose(
                dots.get_ydata(), np.abs(report.matrices[:, element.row, element.column]))
            a = curve.get_xdata()
            assert a[0] == pytest.approx(report.half_widths[0])
            assert a[-1] == pytest.approx(report.half_widths[-1])
            # the drawn curve is a power law: a straight line of slope B on log axes
            slope = np.diff(np.log(curve.get_ydata())) / np.diff(np.log(a))
            np.testing.assert_allclose(slope, item.fit.exponent, rtol=1e-9)
            assert curve.get_label() == f"{element.label}: B = {item.fit.exponent:.3f}"
        assert ax.get_xlabel() == "half-width a (m)"
        nominal = [line for line in ax.get_lines() if line.get_linestyle() == ":"]
        np.testing.assert_allclose(nominal[0].get_xdata(), report.nominal_half_width)


def test_width_figure_draws_the_simulated_outcomes(report):
    sim = report.simulated
    ax_frac, ax_settle, ax_clear = width_figure(report).axes
    ratio = 100 * sim.ratio
    np.testing.assert_allclose(ratio, 100 * (report.half_widths - 0.15) / 0.15, atol=1e-9)
    settled, converging, collided = ax_frac.get_lines()[:3]
    for line, values in ((settled, sim.fraction("settled")),
                         (converging, sim.converging.mean(axis=1)),
                         (collided, sim.fraction("collided"))):
        np.testing.assert_allclose(line.get_xdata(), ratio)
        np.testing.assert_allclose(line.get_ydata(), values)
        assert np.all((line.get_ydata() >= 0) & (line.get_ydata() <= 1))  # fractions of runs
    np.testing.assert_allclose(ax_settle.get_lines()[0].get_ydata(), sim.worst_settling_time)
    np.testing.assert_allclose(ax_clear.get_lines()[0].get_ydata(),
                               1e3 * sim.min_clearance.min(axis=1))
    assert ax_clear.get_ylabel() == "minimum clearance (mm)"
    # margin (a) drawn at ± its value
    edges = sorted(float(line.get_xdata()[0]) for line in ax_frac.get_lines()
                   if line.get_color() == "C2")
    np.testing.assert_allclose(edges, [-100 * report.complex_independent.margin,
                                       100 * report.complex_independent.margin])
    assert {ax.get_xlabel() for ax in (ax_frac, ax_settle, ax_clear)} == {"Δa/a_m (%)"}
