"""Every field model, estimator and controller against the shared contracts (one call each)."""

from __future__ import annotations

import numpy as np
import pytest

from electrolocation.control import Gains, StaticFeedback
from electrolocation.field import Arena, Tunnel, Wall
from electrolocation.field.bem import BemModel
from electrolocation.materials import PRESETS, Material
from electrolocation.navigate import StaticEstimator
from electrolocation.scene import Scene, circle, wall
from electrolocation.sensor import RingSensor
from electrolocation.testing import check_controller, check_estimator, check_field_model
from electrolocation.wfi import design

ANALYTIC = {
    "tunnel-conductor": Tunnel(half_width=0.15),
    "tunnel-insulator": Tunnel(half_width=0.2, boundary="insulator"),
    "tunnel-mixed": Tunnel(half_width=0.15, upper="conductor", lower="insulator"),
    "wall": Wall(),
    "arena": Arena(radius=0.5),
}


@pytest.mark.parametrize("name", sorted(ANALYTIC))
def test_analytic_models_meet_the_field_model_contract(name):
    check_field_model(ANALYTIC[name])


def _scene(contrast: str) -> Scene:
    metal, plastic = PRESETS["aluminium"], PRESETS["pvc"]
    cylinders = (circle((0.0, 0.13), 0.04, metal if contrast != "insulating" else plastic),
                 circle((0.06, -0.13), 0.04, plastic if contrast != "conducting" else metal))
    if contrast == "complex":
        cylinders = (circle((0.0, 0.13), 0.04, Material("lossy", 0.02, 5e5)),)
    return Scene((*cylinders, wall((-0.3, -0.2), (0.3, -0.2), 0.01, metal)), PRESETS["water"])


@pytest.mark.parametrize("contrast", ["conducting", "insulating", "mixed", "complex"])
def test_bem_meets_the_field_model_contract(contrast):
    poses = np.array([[0.0, 0.0, 0.0], [0.02, -0.02, 0.4], [-0.03, 0.01, -1.0]])
    check_field_model(BemModel(_scene(contrast), panel_size=0.01), poses=poses, rtol=1e-8)


def test_bem_in_water_of_finite_depth_meets_the_field_model_contract():
    poses = np.array([[0.0, 0.0, 0.0], [0.02, -0.02, 0.4]])
    model = BemModel(_scene("mixed"), panel_size=0.01, depth=0.5, min_distance=0.03)
    check_field_model(model, poses=poses, rtol=1e-8)


def test_the_field_checker_catches_a_model_that_ignores_the_heading():
    class Frozen(Tunnel):
        def image(self, sensor, poses):   # drops θ: batched and turned checks still pass,
            poses = np.array(poses, dtype=float)      # but the image is not linear in I
            return super().image(RingSensor(), poses * np.array([1.0, 1.0, 0.0]))

    with pytest.raises(AssertionError, match="linear in the source current"):
        check_field_model(Frozen(half_width=0.15))


def test_the_field_checker_catches_a_model_that_mixes_up_a_batch():
    class Shuffled(Tunnel):
        def image(self, sensor, poses):
            out = super().image(sensor, poses)
            return out[::-1] if out.ndim == 2 else out

    with pytest.raises(AssertionError, match="one at a time"):
        check_field_model(Shuffled(half_width=0.15))


def test_static_wfi_estimator_meets_the_estimator_contract():
    estimator = design(Tunnel(half_width=0.15), RingSensor(), (0.0, 0.0, 0.0)).estimator()
    check_estimator(StaticEstimator(estimator))


@pytest.mark.parametrize("integral", [0.0, 2.0])
def test_static_feedback_meets_the_controller_contract(integral):
    check_controller(StaticFeedback(Gains(-20.0, -3.5), feedforward=0.1, integral=integral))


def test_the_controller_checker_catches_state_shared_between_trajectories():
    class Shared(StaticFeedback):
        def command(self, estimates, *, dt, index=None):
            total = float(np.sum(estimates[:, 0])) * dt      # one integral for everybody
            object.__setattr__(self, "_shared", getattr(self, "_shared", 0.0) + total)
            return self.law(estimates) + self._shared

    with pytest.raises(AssertionError, match="alone"):
        check_controller(Shared(Gains(-20.0, -3.5)))
