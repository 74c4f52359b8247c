"""WFI design: basis, linearisation, pseudo-inverse, extraction functions, estimators."""

from dataclasses import dataclass

import numpy as np
import pytest

from electrolocation import Pose, RingSensor
from electrolocation.errors import DesignError, GeometryError, ParameterError
from electrolocation.field import Tunnel, Wall
from electrolocation.wfi import FourierBasis, design, relative_poses

SENSOR = RingSensor()


@dataclass(frozen=True)
class PolynomialModel:
    """A synthetic field model with closed-form derivatives.

    Φ(γ) = A sin γ · y + B sin 2γ · θ + c y² cos γ + d y θ + e θ³ sin 3γ, with y and θ the
    pose's lateral position and heading (the operating point is the origin).
    """

    def image(self, sensor, poses):
        pose = Pose.from_array(poses) if not isinstance(poses, Pose) else poses
        y, t = pose.y[..., None], pose.theta[..., None]
        g = sensor.gamma
        return (2.0 * np.sin(g) * y + 0.5 * np.sin(2 * g) * t + 3.0 * y**2 * np.cos(g)
                + 0.7 * y * t + 0.2 * t**3 * np.sin(3 * g))

    def clearance(self, poses, radius):
        return np.full(np.shape(poses)[:-1], 1.0)


@dataclass(frozen=True)
class BlindToHeading:
    """A model whose image ignores the heading (θ unobservable)."""

    def image(self, sensor, poses):
        pose = poses if isinstance(poses, Pose) else Pose.from_array(poses)
        return np.sin(sensor.gamma) * pose.y[..., None]

    def clearance(self, poses, radius):
        return np.ones(np.shape(poses)[:-1])


def test_fourier_basis_is_orthogonal_under_the_discrete_inner_product():
    basis = FourierBasis(16, 5)
    assert basis.names[:5] == ("a0", "a1", "b1", "a2", "b2")
    gram = basis.functions @ basis.functions.T * basis.delta_gamma
    expected = np.diag([2 * np.pi] + [np.pi] * 10)
    np.testing.assert_allclose(gram, expected, atol=1e-12)
    # a pure sin 2γ image has only b2 = π
    outputs = basis.outputs(np.sin(2 * basis.gamma))
    np.testing.assert_allclose(outputs, np.pi * (np.array(basis.names) == "b2"), atol=1e-12)


def test_harmonics_at_or_above_half_the_receptors_are_rejected():
    with pytest.raises(ParameterError, match="harmonics"):
        FourierBasis(16, 8)


def test_five_point_linearisation_matches_analytic_derivatives():
    result = design(PolynomialModel(), SENSOR, (0.0, 0.0, 0.0), lateral_step=0.05,
                    heading_step=0.05)
    g = SENSOR.gamma
    # exact Jacobian at the origin: dΦ/dy = 2 sin γ, dΦ/dθ = 0.5 sin 2γ (the θ³ term has zero
    # first derivative; the five-point rule is exact for cubics, so even a coarse step is exact)
    np.testing.assert_allclose(result.jacobian[:, 0], 2.0 * np.sin(g), atol=1e-12)
    np.testing.assert_allclose(result.jacobian[:, 1], 0.5 * np.sin(2 * g), atol=1e-12)
    b1 = result.basis.names.index("b1")
    b2 = result.basis.names.index("b2")
    np.testing.assert_allclose(result.C[b1], [2.0 * np.pi, 0.0], atol=1e-12)
    np.testing.assert_allclose(result.C[b2], [0.0, 0.5 * np.pi], atol=1e-12)


def test_tunnel_linearisation_is_step_independent():
    tunnel = Tunnel(0.15, rtol=1e-12)
    coarse = design(tunnel, SENSOR, (0, 0.02, 0.1), lateral_step=2e-3, heading_step=2e-2)
    fine = design(tunnel, SENSOR, (0, 0.02, 0.1), lateral_step=5e-4, heading_step=5e-3)
    # the five-point rule's error is O(h^4): 1e-4 relative at these steps on every row
    np.testing.assert_allclose(coarse.C, fine.C, rtol=1e-4, atol=1e-9 * np.abs(fine.C).max())


def test_pseudo_inverse_and_extraction_functions():
    result = design(Tunnel(0.15), SENSOR)
    np.testing.assert_allclose(result.C_pinv @ result.C, np.eye(2), atol=1e-10)
    rng = np.random.default_rng(3)
    images = rng.normal(size=(5, 16))
    # Eq. 3.5: pushing C† inside the inner product gives the same estimate as C† v
    via_outputs = result.basis.outputs(images) @ result.C_pinv.T
    via_functions = images @ result.extraction.T * result.basis.delta_gamma
    np.testing.assert_allclose(via_functions, via_outputs, rtol=1e-12)


@pytest.mark.parametrize("kind", ["designed", "sinusoidal"])
def test_estimators_are_exact_to_first_order(kind):
    result = design(Tunnel(0.15), SENSOR, (0.0, 0.01, 0.05))
    estimator = result.estimator(kind)
    q = np.array([[1e-3, 0.0], [0.0, 1e-2], [-2e-3, 5e-3]])
    linear_images = result.image0 + q @ result.jacobian.T
    np.testing.assert_allclose(estimator(linear_images), q, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(estimator(result.image0), [0.0, 0.0], atol=1e-15)


def test_tunnel_design_has_the_structure_of_eq_3_11():
    """Negligible a_n rows; b1..b4 rows carry +, +, -, - on y, θ, y, θ (Eq. 3.11)."""
    result = design(Tunnel(0.15), SENSOR)
    names = result.basis.names
    C = result.C
    scale = np.abs(C).max()
    for name in names:
        if name.startswith("a"):
            # zero by symmetry; what remains is the series tolerance (1e-6) over the step
            assert np.all(np.abs(C[names.index(name)]) < 1e-6 * scale), name
    expected = {"b1": (0, +1), "b2": (1, +1), "b3": (0, -1), "b4": (1, -1)}
    for name, (column, sign) in expected.items():
        row = C[names.index(name)]
        assert np.sign(row[column]) == sign, name
        assert abs(row[1 - column]) < 1e-6 * abs(row[column]), name


def test_designed_functions_resemble_sin_gamma_and_sin_2gamma():
    result = design(Tunnel(0.15), SENSOR)
    g = SENSOR.gamma
    assert np.corrcoef(result.extraction[0], np.sin(g))[0, 1] > 0.98
    assert np.corrcoef(result.extraction[1], np.sin(2 * g))[0, 1] > 0.98


def test_offset_is_subtracted_at_an_asymmetric_operating_point():
    wall = Wall()
    result = design(wall, SENSOR, (0.0, 0.1, 0.0))
    assert np.linalg.norm(result.C_pinv @ result.v0) > 1e-3  # not negligible here
    np.testing.assert_allclose(result.estimator()(wall.image(SENSOR, [0.0, 0.1, 0.0])), [0, 0],
                               atol=1e-12)
    # a small step to the left (away from the wall) is seen as such
    estimate = result.estimator()(wall.image(SENSOR, [0.0, 0.1001, 0.0]))
    assert estimate[0] == pytest.approx(1e-4, rel=1e-2)


def test_mixed_strategy_gives_the_same_sign_for_conductive_and_insulating_walls():
    """§3.6.2: absolute-valued images with sin γ / sin 4γ need no material knowledge."""
    result = design(Tunnel(0.15), SENSOR, rectify=True)
    estimator = result.estimator("mixed")
    pose = [0.0, 0.03, 0.0]
    for boundary in ("conductor", "insulator"):
        estimate = estimator(Tunnel(0.15, boundary=boundary).image(SENSOR, pose))
        assert estimate[0] > 0.005, boundary


def test_mixed_extraction_requires_a_rectified_design():
    with pytest.raises(DesignError, match="rectify=True"):
        design(Tunnel(0.15), SENSOR).estimator("mixed")


def test_unobservable_state_is_named():
    with pytest.raises(DesignError, match="theta unobservable"):
        design(BlindToHeading(), SENSOR)


def test_operating_point_outside_the_environment_is_rejected():
    with pytest.raises(GeometryError):
        design(Tunnel(0.15), SENSOR, (0.0, 0.13, 0.0))


@pytest.mark.parametrize(
    ("images", "needle"),
    [(np.zeros(15), "16 values"), (np.full(16, np.nan), "NaN"), (np.zeros((2, 17)), "16 values")],
)
def test_estimator_rejects_bad_images(images, needle):
    estimator = design(Tunnel(0.15), SENSOR).estimator()
    with pytest.raises(ParameterError, match=needle):
        estimator(images)


def test_relative_poses_move_to_the_left_of_the_heading():
    point = Pose(1.0, 2.0, np.pi / 2)  # heading +y: left is -x
    moved = relative_poses(point, [0.1, 0.2])
    np.testing.assert_allclose([moved.x, moved.y, moved.theta], [0.9, 2.0, np.pi / 2 + 0.2])
