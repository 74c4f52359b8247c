"""BEM kernels: Bessel functions, closed-form panel integrals, expansions, wavenumber rules."""

import numba
import numpy as np
import pytest
import scipy.integrate as si
import scipy.special as sp

from electrolocation import Pose, RingSensor
from electrolocation.field.bem import cosine_transform_rule, depth_rule, discretise
from electrolocation.field.bem._bessel import k0, k0_plus_log, k0_xk1, x_k1
from electrolocation.field.bem._kernels import single_layer_matrix
from electrolocation.field.bem.electrodes import electrode_set
from electrolocation.field.bem.system import factorise, perturbation
from electrolocation.materials import PRESETS, Material
from electrolocation.scene import Scene, circle, rectangle


@numba.njit
def _bessel_table(x):
    out = np.empty((5, x.size))
    for i in range(x.size):
        out[0, i] = k0(x[i])
        out[1, i] = x_k1(x[i])
        out[2, i] = k0_plus_log(x[i])
        out[3, i], out[4, i] = k0_xk1(x[i])
    return out


def test_bessel_functions_match_scipy_to_1e_13():
    """The Chebyshev fits were made to 5e-15; 1e-13 allows for the series' rounding."""
    x = np.geomspace(1e-8, 150.0, 50_001)
    table = _bessel_table(x)
    for value, reference in ((table[0], sp.k0(x)), (table[1], x * sp.k1(x)),
                             (table[3], sp.k0(x)), (table[4], x * sp.k1(x))):
        np.testing.assert_allclose(value, reference, rtol=1e-13, atol=0)
    np.testing.assert_allclose(table[2], sp.k0(x) + np.log(x), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("k", [0.0, 3.0, 30.0])
@pytest.mark.parametrize(("offset", "tolerance", "decay"), [
    ((0.3, 0.2), 1e-10, 1e-6),   # closed form + 8-point remainder: rounding only
    ((-1.0, 2.0), 1e-10, 1e-6),
    ((3.0, 4.0), 1e-5, 1e-3),    # 3-point Gauss at 5 panel lengths: (h/2r)⁶ ≈ 2·10⁻⁶
    ((9.0, 12.0), 4e-4, 1 / 24),  # midpoint rule at 15 panel lengths: (h/r)²/12 ≈ 4·10⁻⁴
])
def test_panel_integrals_match_adaptive_quadrature(k, offset, tolerance, decay):
    """Single-layer panel integrals against scipy.quad, at the error bound of each regime,
    plus ``decay·(kh)²`` for the variation of e^{−kr} across the panel.

    For k·h ≳ 1 (k > 100/m at 1 cm panels) the kernel falls by e^{−kh} across a panel and
    these relative bounds do not hold, but such contributions are below e^{−k d} of the near
    ones at distance d and do not matter for the image (the wavenumber rule's k_max·d_min = 10).
    """
    panels = discretise(Scene((rectangle((0, 0.1), (0, 0.02), PRESETS["aluminium"]),),
                              Material("w", 1.0)), 0.01)
    j = 3
    start, tangent, normal, h = (panels.start[j], panels.tangent[j], panels.normal[j],
                                 panels.length[j])
    x = panels.mid[j] + h * (offset[0] * tangent + offset[1] * normal)
    out = np.empty((1, panels.count))
    single_layer_matrix(x[None], panels.kernel_data, k, out)

    def kernel(s):
        r = np.hypot(*(x - start - s * tangent))
        return (sp.k0(k * r) if k > 0 else -np.log(r)) / (2 * np.pi)

    reference = si.quad(kernel, 0, h, epsabs=0, epsrel=1e-13, limit=200)[0]
    bound = tolerance + decay * (k * h) ** 2
    assert abs(out[0, j] - reference) <= bound * abs(reference)


def test_arc_self_integral_of_the_logarithm():
    """``self_log`` of an arc against scipy.quad with the singularity split: 1e-9."""
    panels = discretise(Scene((circle((0, 0), 0.05, PRESETS["aluminium"]),),
                              Material("w", 1.0)), 0.01)
    step = 2 * np.pi / panels.count
    mid = 0.05 * np.array([np.cos(step / 2), np.sin(step / 2)])

    def integrand(t):
        return np.log(np.hypot(*(0.05 * np.array([np.cos(t), np.sin(t)]) - mid))) * 0.05

    reference = si.quad(integrand, 0, step / 2)[0] + si.quad(integrand, step / 2, step)[0]
    assert abs(panels.self_log[0] - reference) < 1e-9 * abs(reference)


@pytest.mark.parametrize(("electrodes", "k"), [
    (e, k) for e in ("ring", "dipole", "monopole") for k in (0.0, 0.05, 2.0, 60.0)
    if not (e == "ring" and k == 0.0)  # the ring is refused in 2d
])
def test_expansions_agree_with_direct_sums(electrodes, k, rng):
    """Graf expansions (far panels) vs direct kernel sums, with panels small enough that both
    paths use the midpoint rule for every far panel: only the truncation (3⁻¹⁶ ≈ 2·10⁻⁸)
    differs; 1e-7 of the largest value. (Below k ≈ 0.01/m the direct sum over the ring's
    electrodes itself loses digits to cancellation, ~10⁻¹⁶/(kR)², so it is no reference.)"""
    scene = Scene((rectangle((-0.6, 0.6), (0.15, 0.16), PRESETS["aluminium"]),
                   rectangle((-0.6, 0.6), (-0.16, -0.15), PRESETS["wood"])), PRESETS["water"])
    panels = discretise(scene, 0.005)
    sensor = RingSensor()
    poses = Pose(rng.uniform(-0.2, 0.2, 6), rng.uniform(-0.03, 0.03, 6), rng.uniform(-3, 3, 6))
    sources, currents = electrode_set(sensor, poses, electrodes)
    receptors = np.ascontiguousarray(sensor.receptor_positions(poses))
    centres = np.ascontiguousarray(np.stack([poses.x, poses.y], axis=-1))
    system = factorise(panels, k)
    direct = perturbation(panels, system, sources, currents, receptors)
    expanded = perturbation(panels, system, sources, currents, receptors, centres,
                            sensor.radius * (1 + 1e-12))
    assert np.max(np.abs(direct - expanded)) < 1e-7 * np.max(np.abs(direct))


def _ring_in_plane_error(rule, distances):
    """Relative error (to the image's p2p) of a rule on the exact transform of the ring
    sensor's image in a grounded plane, ``(1/π) ∫ Σ q K₀(kD) dk = Σ q / (2D)``."""
    sensor = RingSensor()
    worst = 0.0
    for d in distances:
        pose = Pose(0.0, sensor.radius + d, 0.3)
        images = sensor.electrode_positions(pose) * np.array([1, -1])
        receptors = sensor.receptor_positions(pose)
        distance = np.hypot(*(receptors[:, None, :] - images[None]).transpose(2, 0, 1))
        q = -sensor.electrode_currents
        exact = (q / distance).sum(axis=1) / 2
        approx = rule.weights @ (sp.k0(rule.wavenumbers[:, None, None] * distance) @ q)
        worst = max(worst, np.max(np.abs(approx - exact)) / np.ptp(exact))
    return worst


@pytest.mark.parametrize(("step", "tolerance"), [(0.6, 3e-4), (0.5, 2e-5), (0.45, 5e-6)])
def test_cosine_rule_accuracy_on_the_exact_plane_image(step, tolerance):
    """The quadrature table of docs/solver.md: walls from 5 mm to 0.5 m, scene size 3 m.
    Tolerances are 2–3× the measured errors (1.3e-4, 7e-6, 1e-6) and the error must fall
    with the step (exponential convergence, ≈ exp(−2πa/h))."""
    rule = cosine_transform_rule(min_distance=0.005, scene_size=3.0, step=step)
    error = _ring_in_plane_error(rule, np.geomspace(0.005, 0.5, 25))
    assert error < tolerance


def test_depth_rule_weights():
    rule = depth_rule(depth=0.4, sensor_depth=0.2, min_distance=0.02)
    n = np.rint(rule.wavenumbers * 0.4 / np.pi).astype(int)
    assert np.all(n % 2 == 0)  # odd modes vanish at mid-depth
    np.testing.assert_allclose(rule.weights, np.where(n == 0, 1, 2) / 0.4, rtol=1e-12)
