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
    calibrated_gains,
    gains_from_poles,
    insulating_gains,
    real_root_gains,
)
from .errors import ConfigError
from .field.analytic import Arena, Tunnel, Wall
from .field.base import FieldModel
from .navigate.engine import ClosedLoop
from .navigate.reference import CircleReference, LineReference, NoReference, Reference
from .scenario import Scenario
from .sensor import RingSensor
from .vehicle import Unicycle
from .wfi import Design, Estimator, design

__all__ = [
    "Assembly",
    "assemble",
    "build_controller",
    "build_design_model",
    "build_model",
    "build_reference",
]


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
    #: The analytic model the estimator was designed on (``model`` itself by default).
    design_model: FieldModel | None = None

    @property
    def steady_state(self) -> object | None:
        """Algorithm 2's result for a ``steady-state`` reference, else None."""
        return getattr(self.reference, "steady", None)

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
            finish_x=self.scenario.simulation.finish_x,
        )


def _analytic(env) -> FieldModel:
    if env.model == "wall":
        return Wall(boundary=env.boundary)
    if env.model == "tunnel":
        return Tunnel(
            half_width=env.half_width, boundary=env.boundary, upper=env.upper,
            lower=env.lower, rtol=env.rtol,
        )
    return Arena(radius=env.radius, boundary=env.boundary)


def build_model(scenario: Scenario) -> FieldModel:
    """The field model of the scenario's environment (analytic, or BEM for a scene)."""
    env = scenario.environment
    if env.model != "scene":
        return _analytic(env)
    from .field.bem import BemModel
    from .scene.files import load_scene

    scene = load_scene(env.scene, roles=env.roles)
    return BemModel(scene, dimension=env.dimension, panel_size=env.panel_size, depth=env.depth)


def build_design_model(scenario: Scenario, model: FieldModel) -> FieldModel:
    """The model the estimator is designed on: ``estimator.design``, else the scenario's own."""
    if scenario.estimator.design is not None:
        return _analytic(scenario.estimator.design)
    if scenario.environment.model == "scene":
        raise ConfigError(
            scenario.name, "estimator.design",
            "a scene environment needs an analytic design environment for the estimator, "
            "e.g. [estimator.design] model = \"tunnel\", half_width = 0.45 (the text designs "
            "on a conducting tunnel and uses it in every corridor, §4.3.2)",
        )
    return model


def build_reference(scenario: Scenario, *, model: FieldModel | None = None,
                    sensor: RingSensor | None = None, estimator: Estimator | None = None,
                    progress: bool = False) -> Reference:
    """The desired steady state.

    A ``steady-state`` reference needs the ``model``, ``sensor`` and ``estimator``, because it
    is where the estimates vanish (Algorithm 2); ``progress`` shows a bar while it is found.
    """
    ref = scenario.reference
    if ref.kind == "line":
        return LineReference(y0=ref.y0, heading=ref.heading)
    if ref.kind == "none":
        return NoReference(tuple(scenario.estimator.operating_point))
    if ref.kind == "steady-state":
        if ref.stations is None or ref.lateral_range is None:
            raise ConfigError(scenario.name, "reference",
                              "a steady-state reference needs stations and lateral_range")
        if model is None or sensor is None or estimator is None:
            raise ConfigError(scenario.name, "reference.kind",
                              "a steady-state reference is built by assemble()")
        from .navigate.steady import SteadyStateReference, steady_state_from_model

        first, last, step = ref.stations
        stations = np.arange(first, last + 0.5 * step, step)
        result = steady_state_from_model(
            model, sensor, estimator, stations, lateral_range=tuple(ref.lateral_range),
            heading=ref.heading, scan=ref.scan, scan_every=ref.scan_every,
            min_clearance=0.2 * scenario.sensor.radius, progress=progress,
        )
        return SteadyStateReference(result)
    radius = ref.radius
    if radius is None:
        if ref.radius_fraction is None or scenario.environment.model != "arena":
            raise ConfigError(
                scenario.name, "reference.radius",
                "a circular reference needs radius (m), or radius_fraction in an arena",
            )
        radius = ref.radius_fraction * scenario.environment.radius
    return CircleReference(radius=radius, direction=ref.direction)


def settled_point(model: FieldModel, sensor: RingSensor, estimator: Estimator,
                  half_width: float) -> np.ndarray:
    """Where ``ŷ(y, θ = 0) = 0`` on the y axis of an x-invariant ``model`` (brentq).

    In a straight tunnel ``θ̂ = 0`` at ``θ = 0`` by front–back symmetry, so this is the pose
    a loop settles at. Raises :class:`~electrolocation.errors.DesignError` without a root.
    """
    from scipy.optimize import brentq

    from .errors import DesignError

    limit = half_width - 1.05 * sensor.radius
    ys = np.linspace(-limit, limit, 41)
    values = estimator(model.image(sensor, np.column_stack([0 * ys, ys, 0 * ys])))[:, 0]
    change = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))
    if change.size == 0:
        raise DesignError(f"ŷ(y, 0) has no zero in |y| < {limit:g} m: nowhere to settle")
    # the root nearest the centre line
    i = change[np.argmin(np.abs(ys[change]))]

    def lateral(y: float) -> float:
        return float(estimator(model.image(sensor, np.array([[0.0, y, 0.0]])))[0, 0])

    return np.array([0.0, brentq(lateral, ys[i], ys[i + 1], xtol=1e-9), 0.0])


def build_controller(scenario: Scenario, reference: Reference,
                     calibration: tuple | None = None) -> StaticFeedback:
    """Gains from the scenario's controller section, with feed-forward on circles.

    ``calibration`` is ``(sensor, estimator)`` for a ``controller.calibration`` environment.
    """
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
    if section.calibration is not None:
        if calibration is None:
            raise ConfigError(scenario.name, "controller.calibration",
                              "calibrated gains are built by assemble()")
        sensor, estimator = calibration
        model = _analytic(section.calibration)
        half_width = getattr(model, "half_width", None)
        if half_width is None:
            raise ConfigError(scenario.name, "controller.calibration.model",
                              "calibration needs a tunnel")
        point = settled_point(model, sensor, estimator, half_width)
        gains, _ = calibrated_gains(gains, lambda p: estimator(model.image(sensor, p)), point)
    feedforward = reference.turn_rate(speed) if section.feedforward else 0.0
    return StaticFeedback(gains, feedforward=feedforward, integral=section.integral)


def assemble(scenario: Scenario, *, progress: bool = False) -> Assembly:
    """Build sensor, model, reference, design, estimator, controller and vehicle.

    ``progress`` shows a bar while a steady-state trajectory is computed (minutes for a
    boundary-element corridor).
    """
    sensor = RingSensor(
        receptors=scenario.sensor.receptors,
        radius=scenario.sensor.radius,
        current=scenario.sensor.current,
    )
    model = build_model(scenario)
    design_model = build_design_model(scenario, model)
    est = scenario.estimator
    rectify = est.rectify if est.rectify is not None else est.extraction == "mixed"
    # a line or circle is known before the estimator (and, on the scenario's own model, is
    # where it is designed); a steady-state trajectory is where the estimates vanish
    reference = (build_reference(scenario) if scenario.reference.kind in ("line", "circle")
                 else None)
    if design_model is model and reference is not None:
        point = reference.operating_point
    else:
        point = est.operating_point
    wfi_design = design(
        design_model, sensor, point, harmonics=est.harmonics,
        lateral_step=est.lateral_step, heading_step=est.heading_step, rectify=rectify,
    )
    estimator = wfi_design.estimator(est.extraction, est.orders)
    if reference is None:
        reference = build_reference(scenario, model=model, sensor=sensor, estimator=estimator,
                                    progress=progress)
    controller = build_controller(scenario, reference, (sensor, estimator))
    # with an insulating sign change the nominal loop is judged on the conductor-equivalent
    # gains, which is what the estimates are scaled to
    nominal = controller
    if scenario.controller.calibration is not None:
        # judged on the gains before calibration: those are what the loop behaves like
        plain = scenario.controller.model_copy(update={"calibration": None})
        nominal = build_controller(scenario.model_copy(update={"controller": plain}), reference)
    elif scenario.controller.environment == "insulating":
        nominal = StaticFeedback(
            Gains(-controller.gains.k_y, -controller.gains.k_theta), controller.feedforward
        )
    poles = nominal.check_stability(scenario.vehicle.speed, strict=scenario.controller.strict)
    vehicle = Unicycle(speed=scenario.vehicle.speed,
                       turn_rate_limit=scenario.vehicle.turn_rate_limit)
    return Assembly(
        scenario=scenario, sensor=sensor, model=model, reference=reference, design=wfi_design,
        estimator=estimator, controller=controller, vehicle=vehicle, poles=poles,
        design_model=design_model,
    )
