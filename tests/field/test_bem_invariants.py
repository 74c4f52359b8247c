"""BEM model: interface, batching, complex images, conductor conditions per mode."""

import numpy as np
import pytest

from electrolocation import Pose, RingSensor
from electrolocation.field.base import FieldModel
from electrolocation.field.bem import BemModel, in_phase
from electrolocation.materials import PRESETS, Material
from electrolocation.scene import Scene, circle, load_scene, wall

SENSOR = RingSensor()


@pytest.fixture(scope="module")
def cylinders():
    return BemModel(load_scene("two-cylinders"), panel_size=0.01)


def test_model_satisfies_the_field_model_protocol(cylinders):
    assert isinstance(cylinders, FieldModel)
    np.testing.assert_allclose(cylinders.clearance([0.0, 0.0, 0.0], 0.0375),
                               cylinders.scene.clearance([0.0, 0.0, 0.0], 0.0375))


def test_batches_equal_single_poses(cylinders, rng):
    poses = Pose(rng.uniform(-0.02, 0.02, (2, 3)), rng.uniform(-0.01, 0.01, (2, 3)),
                 rng.uniform(-np.pi, np.pi, (2, 3)))
    batch = cylinders.image(SENSOR, poses)
    assert batch.shape == (2, 3, SENSOR.receptors)
    single = np.array([[cylinders.image(SENSOR, poses[i, j]) for j in range(3)]
                       for i in range(2)])
    np.testing.assert_allclose(batch, single, rtol=1e-12, atol=1e-18)


def test_phase_grouping_does_not_change_the_images(cylinders, rng, monkeypatch):
    """Right-hand sides, solves and potentials run phase by phase over groups of poses; the
    groups' size (from ``GROUP_BYTES``) and the threaded-BLAS threshold must not matter."""
    import electrolocation.field.bem.model as model

    poses = np.column_stack([rng.uniform(-0.02, 0.02, 70), rng.uniform(-0.01, 0.01, 70),
                             rng.uniform(-np.pi, np.pi, 70)])
    together = cylinders.image(SENSOR, poses)        # 70 poses: one group, threaded BLAS
    monkeypatch.setattr(model, "GROUP_BYTES", 1)     # groups of one pose
    one_by_one = cylinders.image(SENSOR, poses)
    np.testing.assert_allclose(one_by_one, together, rtol=1e-12, atol=1e-18)
    single = np.array([cylinders.image(SENSOR, poses[k]) for k in (0, 33, 69)])
    np.testing.assert_allclose(together[[0, 33, 69]], single, rtol=1e-12, atol=1e-18)


def test_single_precision_moves_images_by_float32_rounding_only(cylinders, rng):
    """``precision="single"`` keeps float32 LU factors: about half the memory (LU and pivots
    against the double inverse), images within 10⁻⁶ of the double model's (second-kind
    systems: condition numbers of order 10–100, float32 rounding 6·10⁻⁸)."""
    single = BemModel(load_scene("two-cylinders"), panel_size=0.01, precision="single")
    assert single.precision == "single" and cylinders.precision == "double"
    assert single.nbytes < 0.6 * cylinders.nbytes
    poses = np.column_stack([rng.uniform(-0.02, 0.02, 5), rng.uniform(-0.01, 0.01, 5),
                             rng.uniform(-np.pi, np.pi, 5)])
    double, rounded = cylinders.image(SENSOR, poses), single.image(SENSOR, poses)
    scale = np.abs(double).max()
    assert 0 < np.abs(rounded - double).max() < 1e-6 * scale


def test_amplitude_image_is_the_in_phase_part(cylinders):
    pose = [0.0, 0.0, 0.4]
    phi = cylinders.complex_image(SENSOR, pose)
    gamma = cylinders.water_admittivity
    np.testing.assert_allclose(cylinders.image(SENSOR, pose),
                               np.real(phi * gamma / abs(gamma)), rtol=1e-14)
    # lossy wood at 100 Hz: a small quadrature part exists, far below the in-phase part
    quadrature = in_phase(-1j * phi, gamma)
    assert 0 < np.max(np.abs(quadrature)) < 1e-2 * np.ptp(cylinders.image(SENSOR, pose))


def test_real_admittivities_give_real_images():
    scene = Scene((circle((0.0, 0.1), 0.03, Material("salt", 0.5)),), Material("w", 0.01), 0.0)
    phi = BemModel(scene).complex_image(SENSOR, [0.0, 0.0, 0.0])
    assert np.all(phi.imag == 0.0)


def test_conductors_are_grounded_for_k_above_zero():
    """For k > 0 an infinitely tall conductor's total modal potential vanishes inside it (the
    potential at infinity). Inside, the single layer converges like the field outside, O(h²):
    2·10⁻³ of the incident potential at 5 mm panels (measured ~5·10⁻⁴)."""
    import scipy.special as sp

    from electrolocation.field.bem._kernels import single_layer
    from electrolocation.field.bem.system import factorise, solve_density

    scene = Scene((circle((0.0, 0.1), 0.04, PRESETS["aluminium"]),), PRESETS["water"])
    model = BemModel(scene, panel_size=0.005)
    source, current = np.array([[[0.0, 0.0]]]), np.array([1.0])
    angle = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    inside = np.column_stack([0.02 * np.cos(angle), 0.1 + 0.02 * np.sin(angle)])[None]
    for k in (0.5, 5.0, 50.0):
        density = solve_density(model.panels, factorise(model.panels, k), source, current)
        perturbation = np.empty((1, 12), dtype=density.dtype)
        single_layer(inside, model.panels.kernel_data, k, density, perturbation)
        incident = sp.k0(k * np.hypot(*(inside[0] - source[0, 0]).T)) / (2 * np.pi)
        assert np.max(np.abs(perturbation[0] + incident)) < 2e-3 * np.max(np.abs(incident))


def test_finite_depth_tends_to_infinite_depth():
    """Surface and floor images fall off as the depth grows: at 1.2 m the image is within 1 %
    (of its p2p) of the infinitely deep one."""
    scene = Scene((wall((-0.6, -0.08), (0.6, -0.08), 0.01, PRESETS["aluminium"]),),
                  PRESETS["water"])
    deep = BemModel(scene).image(SENSOR, [0.0, 0.0, 0.2])
    layer = BemModel(scene, depth=1.2, min_distance=0.03).image(SENSOR, [0.0, 0.0, 0.2])
    assert np.max(np.abs(layer - deep)) < 1e-2 * np.ptp(deep)
