import numpy as np
import pytest

from electrolocation import Pose, RingSensor
from electrolocation.errors import ElectrolocationError, ParameterError, UnknownNameError
from electrolocation.geometry import wrap_angle
from electrolocation.materials import PRESETS, TABLE_4_2, VACUUM_PERMITTIVITY, get_material


def test_wrap_angle_half_open_interval():
    angles = np.array([-np.pi, np.pi, 3 * np.pi, -3 * np.pi + 0.1, 0.5])
    wrapped = wrap_angle(angles)
    assert np.all(wrapped > -np.pi) and np.all(wrapped <= np.pi)
    np.testing.assert_allclose(np.cos(wrapped), np.cos(angles), atol=1e-12)
    np.testing.assert_allclose(np.sin(wrapped), np.sin(angles), atol=1e-12)
    assert wrapped[0] == pytest.approx(np.pi)


def test_pose_broadcasts_and_round_trips():
    pose = Pose(0.0, np.array([0.0, 0.01, 0.02]), 0.1)
    assert pose.shape == (3,)
    array = pose.as_array()
    assert array.shape == (3, 3)
    np.testing.assert_array_equal(Pose.from_array(array).as_array(), array)
    assert pose[1].shape == ()


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_pose_rejects_non_finite(bad):
    with pytest.raises(ParameterError, match="finite"):
        Pose(0.0, bad, 0.0)
    with pytest.raises(ParameterError, match="poses"):
        Pose.from_array([[0.0, 0.0, bad]])


def test_pose_rejects_wrong_trailing_dimension():
    with pytest.raises(ParameterError, match="trailing dimension 3"):
        Pose.from_array([[0.0, 0.0]])


def test_ring_sensor_geometry():
    sensor = RingSensor()
    assert sensor.receptors == 16 and sensor.radius == pytest.approx(0.0375)
    np.testing.assert_allclose(sensor.gamma, 2 * np.pi * np.arange(16) / 16)
    # receptor k at gamma_k counter-clockwise from the heading
    positions = sensor.receptor_positions(Pose(1.0, 2.0, np.pi / 2))
    np.testing.assert_allclose(positions[0], [1.0, 2.0 + 0.0375], atol=1e-15)
    np.testing.assert_allclose(positions[4], [1.0 - 0.0375, 2.0], atol=1e-15)
    assert np.sum(sensor.electrode_currents) == pytest.approx(0.0, abs=1e-18)
    assert sensor.electrode_currents[0] == pytest.approx(sensor.current)


def test_ring_sensor_batched_positions_match_single():
    sensor = RingSensor(receptors=7, radius=0.02)
    poses = Pose(np.array([0.0, 0.1]), np.array([0.2, -0.1]), np.array([0.3, -2.0]))
    batched = sensor.electrode_positions(poses)
    assert batched.shape == (2, 8, 2)
    for i in range(2):
        np.testing.assert_allclose(batched[i], sensor.electrode_positions(poses[i]))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"receptors": 2}, "receptors"),
        ({"receptors": 3.5}, "receptors"),
        ({"radius": 0.0}, "sensor radius"),
        ({"radius": -1.0}, "sensor radius"),
        ({"current": 0.0}, "current"),
    ],
)
def test_ring_sensor_rejects_bad_parameters(kwargs, name):
    with pytest.raises(ParameterError) as info:
        RingSensor(**kwargs)
    assert info.value.parameter == name
    assert name in str(info.value)


def test_materials_are_data_with_admittivity():
    water = PRESETS["water"]
    gamma = water.admittivity(100.0)
    assert gamma.real == water.conductivity
    assert gamma.imag == pytest.approx(2 * np.pi * 100.0 * VACUUM_PERMITTIVITY * 80.0)
    assert PRESETS["aluminium"].contrast(water, 100.0).real > 1e8
    assert abs(PRESETS["pvc"].contrast(water, 100.0)) < 1e-5


def test_table_4_2_conversion_matches_loss_tangent():
    wood = TABLE_4_2["wood"]
    omega = 2 * np.pi * 100.0
    assert wood.conductivity == pytest.approx(omega * VACUUM_PERMITTIVITY * 5.0 * 0.04)
    # κ = γ_wood / γ_water with γ = σ + jωε = ωε₀ ε_r (tan δ + j): from Table 4.2's (ε_r, tan δ)
    # pairs, wood (5, 0.04) and water (80, 5.542e-8), ε₀ and ω cancel; Table 4.2's water is
    # nearly loss-free, so κ ≈ (5/80)(1 − 0.04j) = 0.0625 − 0.0025j (docs/physics.md)
    kappa = wood.contrast(TABLE_4_2["water"], 100.0)
    expected = 5.0 * (0.04 + 1j) / (80.0 * (5.542e-8 + 1j))
    assert kappa == pytest.approx(expected, rel=1e-12)
    assert abs(kappa - (0.0625 - 0.0025j)) < 1e-6


def test_unknown_material_suggests_nearest():
    with pytest.raises(UnknownNameError) as info:
        get_material("aluminum")
    assert info.value.suggestion == "aluminium"
    assert "did you mean 'aluminium'" in str(info.value)
    assert isinstance(info.value, ElectrolocationError) and isinstance(info.value, ValueError)


def test_negative_conductivity_rejected():
    from electrolocation.materials import Material

    with pytest.raises(ParameterError, match="conductivity"):
        Material("bad", -1.0, 1.0)
