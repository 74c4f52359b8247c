"""Build the navigation objects a scenario describes.

The same objects serve the simulation (:mod:`electrolocation.navigate`) and the rig: a world
supplies images and executes commands; the estimator and controller do not know which world
they are in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .control.feedback import (
    Gains,
    StaticFeedback,
    gains_from_poles,
    insulating_gains,
    real_root_gains,
)
from .errors import ConfigError
from .field.analytic import Arena, Tunnel, Wall
from .field.base import FieldModel
from .navigate.engine import ClosedLoop
from .navigate.reference import CircleReference, LineReference, Reference
from .scenario import Scenario
from .sensor import RingSensor
from .vehicle import Unicycle
from .wfi import Design, Estimator, design

__all__ = ["Assembly", "assemble", "build_controller", "build_model", "build_reference"]


@dataclass(frozen=True)
class Assembly:
    """Everything needed to run a scenario."""

    scenario: Scenario
    sensor: RingSensor
    model: FieldModel
    reference: Reference
    design: Design
    estimator: Estimator
    controller: StaticFeedback
    vehicle: Unicycle
    poles: np.ndarray

    @property
    def loop(self) -> ClosedLoop:
        """The closed loop of the scenario's simulation."""
        return ClosedLoop(
            model=self.model,
            sensor=self.sensor,
            estimator=self.estimator,
            controller=self.controller,
            vehicle=self.vehicle,
            reference=self.reference,
            control_period=self.scenario.simulation.control_period,
        )


def build_model(scenario: Scenario) -> FieldModel:
    """The field model of the scenario's environment."""
    env = scenario.environment
    if env.model == "wall":
        return Wall(boundary=env.boundary)
    if env.model == "tunnel":
        return Tunnel(
            half_width=env.half_width, boundary=env.boundary, upper=env.upper,
            lower=env.lower, rtol=env.rtol,
        )
    return Arena(radius=env.radius, boundary=env.boundary)


def build_reference(scenario: Scenario) -> Reference:
    """The desired steady state."""
    ref = scenario.reference
    if ref.kind == "line":
        return LineReference(y0=ref.y0, heading=ref.heading)
    radius = ref.radius
    if radius is None:
        if ref.radius_fraction is None or scenario.environment.model != "arena":
            raise ConfigError(
                scenario.name, "reference.radius",
                "a circular reference needs radius (m), or radius_fraction in an arena",
            )
        radius = ref.radius_fraction * scenario.environment.radius
    return CircleReference(radius=radius, direction=ref.direction)


def build_controller(scenario: Scenario, reference: Reference) -> StaticFeedback:
    """Gains from the scenario's controller section, with feed-forward on circles."""
    section = scenario.controller
    speed = scenario.vehicle.speed
    given = [
        name for name, value in (
            ("double_pole", section.double_pole), ("poles", section.poles),
            ("k_y/k_theta", section.k_y if section.k_y is not None else section.k_theta),
        ) if value is not None
    ]
    if len(given) != 1:
        raise ConfigError(
            scenario.name, "controller",
            "give exactly one of double_pole, poles, or k_y and k_theta "
            f"(got {', '.join(given) or 'none'})",
        )
    if section.double_pole is not None:
        gains = real_root_gains(speed, 2.0 * section.double_pole)
    elif section.poles is not None:
        gains = gains_from_poles(speed, section.poles)
    else:
        if section.k_y is None or section.k_theta is None:
            raise ConfigError(scenario.name, "controller", "give both k_y and k_theta")
        gains = Gains(section.k_y, section.k_theta)
    if section.environment == "insulating":
        gains = insulating_gains(gains, section.insulating_scale)
    feedforward = reference.turn_rate(speed) if section.feedforward else 0.0
    return StaticFeedback(gains, feedforward=feedforward, integral=section.integral)


def assemble(scenario: Scenario) -> Assembly:
    """Build sensor, model, reference, design, estimator, controller and vehicle."""
    sensor = RingSensor(
        receptors=scenario.sensor.receptors,
        radius=scenario.sensor.radius,
        current=scenario.sensor.current,
    )
    model = build_model(scenario)
    reference = build_reference(scenario)
    est = scenario.estimator
    rectify = est.rectify if est.rectify is not None else est.extraction == "mixed"
    wfi_design = design(
        model, sensor, reference.operating_point, harmonics=est.harmonics,
        lateral_step=est.lateral_step, heading_step=est.heading_step, rectify=rectify,
    )
    estimator = wfi_design.estimator(est.extraction)
    controller = build_controller(scenario, reference)
    # with an insulating sign change the nominal loop is judged on the conductor-equivalent
    # gains, which is what the estimates are scaled to
    nominal = controller
    if scenario.controller.environment == "insulating":
        nominal = StaticFeedback(
            Gains(-controller.gains.k_y, -controller.gains.k_theta), controller.feedforward
        )
    poles = nominal.check_stability(scenario.vehicle.speed, strict=scenario.controller.strict)
    vehicle = Unicycle(speed=scenario.vehicle.speed,
                       turn_rate_limit=scenario.vehicle.turn_rate_limit)
    return Assembly(
        scenario=scenario, sensor=sensor, model=model, reference=reference, design=wfi_design,
        estimator=estimator, controller=controller, vehicle=vehicle, poles=poles,
    )
