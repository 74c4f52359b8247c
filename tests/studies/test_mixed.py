"""The mixed-materials study: offsets in mixed tunnels, juxtaposed pairs (coarse settings)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from electrolocation.errors import GeometryError, ParameterError, UnknownNameError
from electrolocation.field.analytic import Tunnel
from electrolocation.field.bem import BemModel
from electrolocation.jobs.studies.mixed import (
    MixedStudy,
    TunnelGeometry,
    conducting_design_estimator,
    mixed_tunnel_scene,
    offset_sweep,
    pair_scene,
    pair_study,
    run_mixed_study,
    settled_offset,
    wall_material,
)
from electrolocation.sensor import RingSensor

# The tank tunnel at coarse panels (about 330 panels: well under a second to set up).
COARSE_TANK = TunnelGeometry("tank tunnel", 0.115, 0.0375, 2.0, 0.08, 0.025)


@pytest.fixture(scope="module")
def sweep():
    return offset_sweep(COARSE_TANK, (0.0, 0.1, 1.0, math.inf), points=9, refinements=1)


@pytest.fixture(scope="module")
def pairs():
    return pair_study((0.002, 0.2), lateral_distance=0.15, panel_size=0.006, poses=21)


def test_analytic_mixed_tunnel_root_matches_the_reference_values():
    # independent of the BEM: the root finder on the exact method of images. The expected
    # offsets are the ones docs/physics.md states (−18.3 mm in the 1 m tunnel, −3.7 mm in the
    # 0.23 m tank tunnel), to the digits given there
    for a, radius, expected in ((0.5, 0.075, -0.0183), (0.115, 0.0375, -0.0037)):
        sensor = TunnelGeometry("t", a, radius, 3.0, 0.1, 0.01).sensor
        estimator = conducting_design_estimator(sensor, a)
        mixed = Tunnel(half_width=a, upper="conductor", lower="insulator")
        found = settled_offset(mixed, sensor, estimator, span=a - radius - 0.01)
        assert found.offset == pytest.approx(expected, abs=5e-5)
        # the batched refinement agrees with Brent's method on the exact function
        def lateral(y, model=mixed, sensor=sensor, estimator=estimator):
            return estimator(model.image(sensor, (0.0, y, 0.0)))[0]

        exact = brentq(lateral, found.offset - 1e-3, found.offset + 1e-3, xtol=1e-12)
        assert found.offset == pytest.approx(exact, abs=1e-9)
        assert len(found.roots) == 1
        # front-back symmetry: θ̂ vanishes at θ = 0 for every y
        assert np.max(np.abs(found.estimate[:, 1])) < 1e-5 * np.max(np.abs(found.estimate[:, 0]))
        # swapping the walls mirrors the offset
        swapped = Tunnel(half_width=a, upper="insulator", lower="conductor")
        mirror = settled_offset(swapped, sensor, estimator, span=a - radius - 0.01)
        assert mirror.offset == pytest.approx(-found.offset, abs=1e-6)


def test_conducting_tunnel_settles_on_the_centre_line(sweep):
    index = int(np.flatnonzero(np.isinf(sweep.contrasts))[0])
    assert abs(sweep.offset[index]) < 1e-5
    assert sweep.root_count[index] == 1
    assert abs(sweep.analytic_conducting_offset) < 1e-6


def test_bem_insulating_limit_matches_the_analytic_tunnel(sweep):
    index = int(np.flatnonzero(sweep.contrasts == 0.0)[0])
    # docs/physics.md records the perfect-insulator offset in the 0.23 m tank tunnel as −3.7 mm
    assert sweep.analytic_offset == pytest.approx(-0.0037, abs=5e-5)
    assert sweep.offset[index] == pytest.approx(sweep.analytic_offset, abs=1e-4)


def test_offset_is_on_the_less_conducting_side_and_grows_towards_c_1(sweep):
    insulator, weak = (int(np.flatnonzero(sweep.contrasts == c)[0]) for c in (0.0, 0.1))
    assert sweep.offset[insulator] < -1e-3
    assert sweep.offset[weak] < sweep.offset[insulator]  # c = 0.1 is further off-centre
    assert np.all(sweep.heading_residual < 1e-5)


def test_one_wall_alone_has_no_settled_offset(sweep):
    index = int(np.flatnonzero(sweep.contrasts == 1.0)[0])
    assert math.isnan(sweep.offset[index])
    assert sweep.root_count[index] == 0
    # ŷ > 0 everywhere: the estimator always believes the (only) upper wall is nearer
    assert np.all(sweep.estimate[index, :, 0] > 0)


def test_superposition_holds_far_apart_and_fails_as_the_gap_closes(pairs):
    error = pairs.superposition_error  # (K, G): gaps 2 mm, 200 mm
    assert np.all(error[:, 1] < 0.06)
    assert np.all(error[:, 0] > 1.2 * error[:, 1])
    mixed = pairs.index("aluminium", "pvc")
    assert error[mixed, 1] < 0.02
    assert error[mixed, 0] > 3 * error[mixed, 1]


def test_mixed_pair_partly_cancels_and_looks_weaker_than_its_conductor(pairs):
    mixed = pairs.index("aluminium", "pvc")
    same = pairs.index("aluminium", "aluminium")
    ratio = pairs.amplitude / pairs.single_amplitude.sum(axis=-1)
    assert ratio[mixed, 0] < 0.75  # well below the sum of the two single amplitudes
    # the conductor next to an insulator reads weaker than alone; next to a conductor stronger
    assert pairs.amplitude[mixed, 0] < pairs.single_amplitude[mixed, 0, 0]
    assert pairs.peak_estimate[mixed, 0] < pairs.single_peak_estimate[mixed, 0, 0]
    assert pairs.peak_estimate[same, 0] > pairs.single_peak_estimate[same, 0, 0]
    # a single conductor's image is positive, a single insulator's negative (γ = 90°)
    facing = pairs.single_images[mixed, 1, :, :, 4]
    assert facing[0].max() > 0 > facing[1].min()


def test_single_images_are_translations_of_one_cylinder(pairs):
    # the single images come from one model by translation: compare with a direct solve
    gap = pairs.gaps[0]
    scene = pair_scene(("aluminium", None), gap=gap, lateral_distance=pairs.lateral_distance)
    model = BemModel(scene, panel_size=pairs.panel_size)
    zeros = np.zeros_like(pairs.x)
    sensor = RingSensor(radius=pairs.sensor_radius)
    direct = model.image(sensor, np.stack([pairs.x, zeros, zeros], axis=-1))
    mixed = pairs.index("aluminium", "pvc")
    np.testing.assert_allclose(pairs.single_images[mixed, 0, 0], direct,
                               atol=1e-3 * np.ptp(direct))


def test_table_and_figure(sweep, pairs):
    from electrolocation.plots.mixed import mixed_study_figure

    study = MixedStudy((sweep,), (pairs,), quick=True, seconds=0.0)
    table = study.table()
    assert "no root" in table and "∞ (perfect conductor)" in table
    assert "aluminium+pvc: superposition error" in table
    assert table.count("\n| 2 |") == 1
    figure = mixed_study_figure(study)
    assert len(figure.axes) == 6
    # (A): the sweep's settled offsets y*/a against contrast, 0 and ∞ placed a decade beyond
    # the finite contrasts on the log axis
    ax_a, ax_b = figure.axes[:2]
    assert ax_a.get_title().startswith("(A)") and ax_a.get_xscale() == "log"
    offsets = ax_a.get_lines()[0]
    np.testing.assert_allclose(offsets.get_ydata(), sweep.relative_offset)
    finite = sweep.contrasts[np.isfinite(sweep.contrasts) & (sweep.contrasts > 0)]
    x = offsets.get_xdata()
    np.testing.assert_allclose(x[sweep.contrasts == 0.0], finite.min() / 10)
    np.testing.assert_allclose(x[np.isinf(sweep.contrasts)], finite.max() * 10)
    middle = np.isfinite(sweep.contrasts) & (sweep.contrasts > 0)
    np.testing.assert_allclose(x[middle], sweep.contrasts[middle])
    np.testing.assert_allclose(offsets.get_ydata(), sweep.offset / sweep.geometry.half_width)
    # (B): ŷ(y) against y/a of the insulating lower wall, one curve per chosen contrast
    y = sweep.lateral / sweep.geometry.half_width
    insulator = int(np.flatnonzero(sweep.contrasts == 0.0)[0])
    (curve,) = [line for line in ax_b.get_lines() if line.get_label() == "c = 0 (insulator)"]
    np.testing.assert_allclose(curve.get_xydata(),
                               np.column_stack([y, sweep.estimate[insulator, :, 0]]))
    figure.clear()
    with pytest.raises(ParameterError):
        mixed_study_figure(sweep)


def test_c_equal_one_scene_has_only_the_upper_wall():
    scene = mixed_tunnel_scene(COARSE_TANK, 1.0)
    assert [o.name for o in scene.obstacles] == ["upper plate"]
    assert wall_material(math.inf).name == "aluminium"
    assert wall_material(1e-2).conductivity == pytest.approx(1e-4)


@pytest.mark.parametrize("contrast", [-1.0, math.nan, "dense", True])
def test_bad_contrasts_are_rejected(contrast):
    with pytest.raises(ParameterError, match="contrast"):
        wall_material(contrast)


def test_input_validation():
    with pytest.raises(ParameterError, match="thickness"):
        TunnelGeometry("t", 0.115, 0.0375, 2.0, 0.01, 0.01)
    with pytest.raises(GeometryError, match="sensor_radius"):
        TunnelGeometry("t", 0.115, 0.11, 2.0, 0.05, 0.01)
    with pytest.raises(ParameterError, match="half_width"):
        TunnelGeometry("t", -0.1, 0.0375, 2.0, 0.05, 0.01)
    with pytest.raises(ParameterError, match="geometry"):
        offset_sweep("tank", (0.0,))
    with pytest.raises(ParameterError, match="contrasts"):
        offset_sweep(COARSE_TANK, ())
    with pytest.raises(GeometryError, match="lateral_distance"):
        pair_study((0.01,), lateral_distance=0.07)
    with pytest.raises(ParameterError, match="gaps"):
        pair_study((0.01, -0.01))
    with pytest.raises(ParameterError, match="panel_size"):
        pair_study((0.01,), lateral_distance=0.08, panel_size=0.01)
    with pytest.raises(UnknownNameError, match="aluminium"):
        pair_study((0.01,), pairs=(("alumnium", "pvc"),))
    with pytest.raises(ParameterError, match="quick"):
        run_mixed_study(quick="yes")
    with pytest.raises(ParameterError, match="progress"):
        offset_sweep(COARSE_TANK, (0.0,), progress=3)
