"""The single environment: one vehicle, one course, images in and turn-rate commands out.

:class:`ElectricSenseEnv` is the Gymnasium environment every ``electrolocation/*`` id is made
of; the subclasses (:mod:`.tunnel`, :mod:`.field`) only say how a course is drawn. Its
definitions — observation, action, reward, termination — are written once, as the batched
functions of this module that the vector environment (:mod:`.vector`) calls on all its copies
at once; ``docs/rl.md`` states them for users.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from .._validation import (
    as_finite_array,
    check_choice,
    check_nonnegative,
    check_positive,
)
from ..errors import ParameterError
from ..scenario import load_scenario
from ..sensor import RingSensor
from ..vehicle import Unicycle

__all__ = ["BACK_DISTANCE", "IMAGE_SCALE", "MATERIAL_CASES", "SCALES", "Course",
           "ElectricSenseEnv", "Settings"]

#: Material cases, as the built-in scenarios name them (``field-conductive`` …).
MATERIAL_CASES = ("conductive", "insulating", "mixed")
#: Scales: Chapter 4's simulations (``"1m"``) and Chapter 5's tank (``"tank"``).
SCALES = ("1m", "tank")
#: The fixed voltage scale of the observation, V: the observed image is ``V / IMAGE_SCALE``
#: (images of a 1 mA ring are ~10⁻⁵–10⁻³ V at 1 m scale, ten times more in the tank).
IMAGE_SCALE = MappingProxyType({"1m": 1e-4, "tank": 1e-3})
#: How far behind the start line a vehicle may go before it has left the course, m, per
#: scale: a 1 m field's barricades end 0.4 m behind it, and the models are not valid beyond.
BACK_DISTANCE = MappingProxyType({"1m": 0.4, "tank": 0.1})
#: Options a reset understands (``reset(options=...)``).
RESET_OPTIONS = ("start", "scene_seed", "half_width")


@dataclass(frozen=True)
class Course:
    """One drawn course: the field model, where it starts and ends, what to draw.

    Parameters
    ----------
    analytic : FieldModel or None
        The course's model when it is analytic (a tunnel); see :attr:`model`.
    start_x, finish_x : float
        The start line and the finish line, m (an episode ends at ``x ≥ finish_x``).
    back_x : float
        A vehicle with ``x < back_x`` has left the course (m).
    half_width : float
        The water's half-width between the walls or barricades, m.
    obstacles : tuple
        ``(shapely geometry, conducting)`` pairs to draw (empty for a tunnel: its walls are
        drawn from ``half_width``).
    seed : int
        The scene generator's seed (-1 for a tunnel).
    parts : SceneParts, optional
        A field's superposed scene (its tables in the library), for batched images.
    library : SceneLibrary, optional
        The library of ``parts``.
    """

    analytic: object
    start_x: float
    finish_x: float
    back_x: float
    half_width: float
    obstacles: tuple = ()
    seed: int = -1
    parts: object = None
    library: object = None

    @functools.cached_property
    def model(self):
        """The field model (``image(sensor, poses)``, ``clearance(poses, radius)``).

        A field's :class:`~electrolocation.field.fast.superposed.SuperposedSceneModel` is
        built on first use (the environments themselves compute with :attr:`parts`).
        """
        if self.parts is None:
            return self.analytic
        from ..field.fast.superposed import SuperposedSceneModel

        return SuperposedSceneModel.from_scene(self.parts.scene, self.library)


@dataclass(frozen=True)
class Settings:
    """An environment's options, validated, with the scale's and scenario's defaults filled in.

    Parameters
    ----------
    course : {"tunnel", "corridor", "field"}
        What the environment draws.
    materials : {"conductive", "insulating", "mixed"}
        The material case.
    scale : {"1m", "tank"}
        The scale.
    scenario : str
        The built-in scenario whose sensor, vehicle and navigator the environment uses.
    sensor : RingSensor
        The ring sensor.
    speed : float
        Vehicle speed, m/s.
    turn_rate_limit : float
        Largest turn rate, rad/s (the action ``±1``).
    control_period : float
        Seconds per step.
    time_limit : float
        Seconds before an episode is truncated.
    noise : float
        Standard deviation of the receptor noise, V.
    observe_estimates : bool
        Append the WFI estimates ``ŷ`` (m), ``θ̂`` (rad) to the observation.
    collision_penalty : float
        Reward subtracted at a collision or on leaving the course.
    clearance_penalty : float
        Largest reward subtracted per step for clearance below the margin.
    clearance_margin : float
        Clearance below which a step is penalised, m.
    contact_distance : float
        Clearance at or below which the vehicle has collided, m (the field model's
        :attr:`~electrolocation.field.fast.superposed.SceneLibrary.resolution` for the fields,
        0 for the analytic tunnel).
    image_scale : float
        The observation's voltage scale, V.
    """

    course: str
    materials: str
    scale: str
    scenario: str
    sensor: RingSensor
    speed: float
    turn_rate_limit: float
    control_period: float
    time_limit: float
    noise: float
    observe_estimates: bool
    collision_penalty: float
    clearance_penalty: float
    clearance_margin: float
    contact_distance: float
    image_scale: float
    _estimator: list = field(default_factory=list, repr=False, compare=False)

    @property
    def max_steps(self) -> int:
        """Steps before truncation: ``round(time_limit / control_period)``, at least 1."""
        return max(1, round(self.time_limit / self.control_period))

    @property
    def observation_size(self) -> int:
        """Length of the observation vector: ``m`` (+ 2 with the estimates)."""
        return self.sensor.receptors + (2 if self.observe_estimates else 0)

    @property
    def wfi(self):
        """The scenario's static WFI estimator (image → ``(ŷ, θ̂)``), built on first use."""
        if not self._estimator:
            from ..assembly import assemble

            scenario = load_scenario(self.scenario)
            design = scenario.estimator.design or scenario.environment
            self._estimator.append(
                assemble(scenario.model_copy(update={"environment": design})).estimator)
        return self._estimator[0]


def make_settings(course: str, materials: str, *, scale: str, noise: float,
                  speed: float | None, turn_rate_limit: float | None,
                  control_period: float | None, time_limit: float | None,
                  observe_estimates: bool, collision_penalty: float,
                  clearance_penalty: float, clearance_margin: float | None,
                  contact_distance: float, course_length: float) -> Settings:
    """Validate an environment's options and fill in the defaults of its scenario.

    Parameters
    ----------
    course : {"tunnel", "corridor", "field"}
        What the environment draws (which scenarios it takes its defaults from).
    materials : str
        The material case.
    scale : str
        ``"1m"`` or ``"tank"``.
    noise : float
        Receptor noise, V (≥ 0).
    speed, turn_rate_limit, control_period, time_limit : float or None
        m/s, rad/s, s, s; None: the scenario's (the time limit: twice the time the course
        takes at full speed, rounded up to 10 s).
    observe_estimates : bool
        Append the WFI estimates to the observation.
    collision_penalty, clearance_penalty : float
        Reward terms (≥ 0).
    clearance_margin : float or None
        m; None: the sensor radius.
    contact_distance : float
        Clearance of a collision, m (≥ 0).
    course_length : float
        Start to finish line, m (for the default time limit).

    Returns
    -------
    Settings
    """
    materials = check_choice("materials", materials, MATERIAL_CASES)
    scale = check_choice("scale", scale, SCALES)
    # the text's scenarios: the tunnel's, and for fields and corridors the text's field with its
    # WFI navigator (``field-<case>`` itself runs the clutter navigator at 2π rad/s)
    base = "tunnel" if course == "tunnel" else "field"
    suffix = "" if course == "tunnel" else "-wfi"
    scenario_name = (f"{base}-{materials}{suffix}" if scale == "1m"
                     else f"tank-{base}-{materials}{suffix}")
    scenario = load_scenario(scenario_name)
    sensor = RingSensor(receptors=scenario.sensor.receptors, radius=scenario.sensor.radius,
                        current=scenario.sensor.current)
    speed = scenario.vehicle.speed if speed is None else check_positive("speed", speed)
    limit = (scenario.vehicle.turn_rate_limit if turn_rate_limit is None
             else check_positive("turn_rate_limit", turn_rate_limit))
    period = (scenario.simulation.control_period if control_period is None
              else check_positive("control_period", control_period))
    if time_limit is None:
        time_limit = 10.0 * math.ceil(2.0 * course_length / speed / 10.0)
    time_limit = check_positive("time_limit", time_limit)
    if not isinstance(observe_estimates, (bool, np.bool_)):
        raise ParameterError("observe_estimates", observe_estimates, "must be True or False")
    margin = (sensor.radius if clearance_margin is None
              else check_positive("clearance_margin", clearance_margin))
    return Settings(
        course=course, materials=materials, scale=scale, scenario=scenario_name, sensor=sensor,
        speed=speed, turn_rate_limit=limit, control_period=period, time_limit=time_limit,
        noise=check_nonnegative("noise", noise), observe_estimates=bool(observe_estimates),
        collision_penalty=check_nonnegative("collision_penalty", collision_penalty),
        clearance_penalty=check_nonnegative("clearance_penalty", clearance_penalty),
        clearance_margin=margin,
        contact_distance=check_nonnegative("contact_distance", contact_distance),
        image_scale=IMAGE_SCALE[scale])


# -- the definitions, batched over copies ------------------------------------------------------


def commands(settings: Settings, actions: object) -> np.ndarray:
    """Turn-rate commands of actions: ``clip(a, −1, 1) · turn_rate_limit``, rad/s.

    Parameters
    ----------
    settings : Settings
        The environment's settings.
    actions : array_like, shape ``(K, 1)``
        Actions.

    Returns
    -------
    numpy.ndarray, shape ``(K,)``
    """
    actions = np.asarray(actions, dtype=float)
    if not np.all(np.isfinite(actions)):
        raise ParameterError("action", actions.tolist(), "must be finite")
    return np.clip(actions.reshape(len(actions), -1)[:, 0], -1.0, 1.0) * settings.turn_rate_limit


def outcome(settings: Settings, before: np.ndarray, after: np.ndarray, clearance: np.ndarray,
            steps: np.ndarray, finish_x: np.ndarray, back_x: np.ndarray) -> dict:
    """Reward, termination and truncation of one step of ``K`` copies.

    Parameters
    ----------
    settings : Settings
        The environment's settings.
    before, after : numpy.ndarray, shape ``(K, 3)``
        Poses before and after the step (m, m, rad).
    clearance : numpy.ndarray, shape ``(K,)``
        Gap between the sensor disc and the nearest obstacle after the step, m.
    steps : numpy.ndarray of int, shape ``(K,)``
        Steps taken in the episode, this one included.
    finish_x, back_x : numpy.ndarray, shape ``(K,)``
        Each course's finish line and back limit, m.

    Returns
    -------
    dict
        ``reward`` (float), ``terminated``, ``truncated``, ``collision``, ``finished``,
        ``left_course`` (bool), each shape ``(K,)``.
    """
    s = settings
    collision = clearance <= s.contact_distance
    finished = ~collision & (after[:, 0] >= finish_x)
    left = ~collision & ~finished & (after[:, 0] < back_x)
    progress = (after[:, 0] - before[:, 0]) / (s.speed * s.control_period)
    shortfall = np.clip(1.0 - clearance / s.clearance_margin, 0.0, 1.0)
    reward = (progress - s.clearance_penalty * shortfall
              - s.collision_penalty * (collision | left))
    terminated = collision | finished | left
    return {"reward": reward, "terminated": terminated,
            "truncated": ~terminated & (steps >= s.max_steps), "collision": collision,
            "finished": finished, "left_course": left}


def observations(settings: Settings, images: np.ndarray) -> np.ndarray:
    """Observations of (noisy) images: ``V / image_scale`` (+ the WFI estimates), float32.

    Parameters
    ----------
    settings : Settings
        The environment's settings.
    images : numpy.ndarray, shape ``(K, m)``
        Images, V.

    Returns
    -------
    numpy.ndarray of float32, shape ``(K, m)`` or ``(K, m + 2)``
    """
    scaled = images / settings.image_scale
    if settings.observe_estimates:
        scaled = np.concatenate([scaled, settings.wfi(images)], axis=1)
    return scaled.astype(np.float32)


def start_pose(rng: np.random.Generator, start_x: float, lateral: float,
               heading: float = 0.3) -> np.ndarray:
    """A random start pose: ``x = start_x``, ``y ~ U(±lateral)``, ``θ ~ U(±heading)``.

    Parameters
    ----------
    rng : numpy.random.Generator
        The environment's generator (two draws: ``y``, then ``θ``).
    start_x : float
        m.
    lateral : float
        Largest lateral offset, m.
    heading : float, default 0.3
        Largest heading, rad.

    Returns
    -------
    numpy.ndarray, shape ``(3,)``
    """
    y = rng.uniform(-lateral, lateral)
    theta = rng.uniform(-heading, heading)
    return np.array([start_x, y, theta])


def info_arrays(pose: np.ndarray, clearance: np.ndarray, steps: np.ndarray,
                seed: np.ndarray, flags: Mapping | None = None) -> dict:
    """The ``info`` of ``K`` copies as arrays (the single environment takes row 0).

    Parameters
    ----------
    pose : numpy.ndarray, shape ``(K, 3)``
        Poses after the step (m, m, rad).
    clearance : numpy.ndarray, shape ``(K,)``
        m.
    steps : numpy.ndarray of int, shape ``(K,)``
        Steps in the episode.
    seed : numpy.ndarray of int, shape ``(K,)``
        Scene seeds (-1 for tunnels).
    flags : mapping, optional
        ``collision``, ``finished``, ``left_course`` (default all False: a reset).

    Returns
    -------
    dict
    """
    none = np.zeros(len(pose), dtype=bool)
    flags = flags or {}
    return {"pose": pose, "clearance": clearance, "steps": steps, "scene_seed": seed,
            "collision": flags.get("collision", none), "finished": flags.get("finished", none),
            "left_course": flags.get("left_course", none)}


# -- the environment ---------------------------------------------------------------------------


class ElectricSenseEnv(gymnasium.Env):
    """A vehicle with a ring electro-sensor on a course; the action is its turn rate.

    Subclasses draw the courses (:class:`~electrolocation.envs.TunnelEnv`,
    :class:`~electrolocation.envs.FieldEnv`, :class:`~electrolocation.envs.CorridorEnv`).

    **Observation** — the receptor image ``V`` (volts, ``m`` receptors, receptor noise added)
    divided by the fixed :data:`IMAGE_SCALE` of the scale (10⁻⁴ V at 1 m, 10⁻³ V in the tank),
    float32, shape ``(m,)``; with ``observe_estimates``, the scenario's WFI estimates ``ŷ`` (m)
    and ``θ̂`` (rad) of that image are appended, shape ``(m + 2,)``. After a collision the
    image is not computed (the vehicle touches an obstacle, or is closer than the field model
    resolves): the last observation is repeated.

    **Action** — ``a ∈ [−1, 1]`` (shape ``(1,)``); the turn rate is
    ``u = clip(a, −1, 1) · turn_rate_limit`` rad/s, held for one control period, at constant
    speed (the unicycle of :class:`~electrolocation.vehicle.Unicycle`, integrated exactly).

    **Reward** per step — progress along the course, ``Δx / (U·dt)`` (1 for a full-speed step
    straight along ``x``), minus ``clearance_penalty · clip(1 − c / clearance_margin, 0, 1)``
    for clearance ``c`` (m) below the margin, minus ``collision_penalty`` at a collision or on
    leaving the course.

    **Termination** — collision (clearance ``≤ contact_distance``), the finish line
    (``x ≥ finish_x``), or leaving the course (``x`` more than :data:`BACK_DISTANCE` behind
    the start line: 0.4 m at 1 m scale, where the fields' barricades end and the models stop
    being valid).
    **Truncation** — ``time_limit``.

    Parameters
    ----------
    materials : {"conductive", "insulating", "mixed"}, default "conductive"
        The material case (mixed: lower side conducting, upper insulating).
    noise : float, default 0
        Standard deviation of independent Gaussian receptor noise, V, drawn from the
        environment's own generator (``np_random``) every step.
    scale : {"1m", "tank"}, default "1m"
        Chapter 4's 1 m scale or Chapter 5's tank (sensor, speed, course length).
    speed : float, optional
        Vehicle speed, m/s (default: the scenario's).
    turn_rate_limit : float, optional
        Turn rate at ``a = ±1``, rad/s (default: the scenario's).
    control_period : float, optional
        Seconds per step (default: the scenario's).
    time_limit : float, optional
        Seconds before truncation (default: twice the time the course takes at full speed,
        rounded up to 10 s).
    observe_estimates : bool, default False
        Append the WFI estimates ``(ŷ, θ̂)`` to the observation.
    collision_penalty : float, default 50
        Subtracted at a collision or on leaving the course.
    clearance_penalty : float, default 1
        Subtracted per step at zero clearance, in proportion below the margin.
    clearance_margin : float, optional
        m (default: the sensor radius).
    contact_distance : float, optional
        Clearance, m, at or below which the vehicle counts as collided. Default: the closest
        gap the field model resolves — 0 for the analytic tunnel; one panel (2 cm) for the
        fields, within which the direct BEM's image is dominated by its panels (see
        :attr:`~electrolocation.field.fast.superposed.SceneLibrary.resolution`), so that no
        observation carries that artefact and no step pays for a direct solve. A smaller value
        lets the vehicle closer: those poses are then solved by the direct BEM (slow; it warns).
    render_mode : {None, "rgb_array"}, default None
        ``"rgb_array"``: :meth:`render` returns an ``H × W × 3`` uint8 picture of the course
        and the trajectory so far.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 20}
    #: What the subclass draws.
    course_kind: ClassVar[str] = "tunnel"
    #: Start to finish line per scale, m.
    course_length: ClassVar[Mapping[str, float]] = MappingProxyType({"1m": 4.0, "tank": 0.9})

    def __init__(self, materials: str = "conductive", *, noise: float = 0.0,
                 scale: str = "1m", speed: float | None = None,
                 turn_rate_limit: float | None = None, control_period: float | None = None,
                 time_limit: float | None = None, observe_estimates: bool = False,
                 collision_penalty: float = 50.0, clearance_penalty: float = 1.0,
                 clearance_margin: float | None = None, contact_distance: float | None = None,
                 render_mode: str | None = None) -> None:
        super().__init__()
        self._check_scale(scale)
        self.settings = make_settings(
            self.course_kind, materials, scale=scale, noise=noise, speed=speed,
            turn_rate_limit=turn_rate_limit, control_period=control_period,
            time_limit=time_limit, observe_estimates=observe_estimates,
            collision_penalty=collision_penalty, clearance_penalty=clearance_penalty,
            clearance_margin=clearance_margin,
            contact_distance=(self._resolution() if contact_distance is None
                              else contact_distance),
            course_length=self.course_length.get(scale, 4.0))
        if render_mode is not None:
            check_choice("render_mode", render_mode, tuple(self.metadata["render_modes"]))
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.settings.control_period)}
        self.vehicle = Unicycle(speed=self.settings.speed,
                                turn_rate_limit=self.settings.turn_rate_limit)
        self.observation_space = spaces.Box(-np.inf, np.inf, (self.settings.observation_size,),
                                            np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.course: Course | None = None
        self._pose = np.zeros(3)
        self._steps = 0
        self._observation = np.zeros(self.settings.observation_size, dtype=np.float32)
        self._trajectory: list[np.ndarray] = []

    # -- what subclasses supply ----------------------------------------------------------------

    def _check_scale(self, scale: str) -> None:
        """Raise :class:`ParameterError` naming ``scale`` where the course has no such scale."""

    def _resolution(self) -> float:
        """The closest gap between the sensor disc and an obstacle the field model resolves, m.

        The default ``contact_distance``; 0 (the analytic models resolve every gap). Called
        from ``__init__`` before the settings exist.
        """
        return 0.0

    def _draw_course(self, rng: np.random.Generator, options: Mapping) -> Course:
        raise NotImplementedError

    def _start(self, rng: np.random.Generator, course: Course) -> np.ndarray:
        raise NotImplementedError

    # -- the Gymnasium interface -----------------------------------------------------------

    @property
    def pose(self) -> np.ndarray:
        """The vehicle's pose ``(x, y, θ)`` (m, m, rad), a copy."""
        return self._pose.copy()

    def reset(self, *, seed: int | None = None,
              options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Draw a new course and start pose from the environment's generator.

        Parameters
        ----------
        seed : int, optional
            Reseed the generator first (the same seed gives the same course, start and noise).
        options : dict, optional
            ``"start"``: the start pose ``(x, y, θ)`` instead of a random one;
            ``"scene_seed"`` (fields, corridors): the scene generator's seed instead of a random
            one; ``"half_width"`` (tunnels): m, instead of a random one.

        Returns
        -------
        tuple
            ``(observation, info)``; ``info`` holds ``pose``, ``clearance`` (m), ``steps``,
            ``scene_seed``, ``collision``, ``finished``, ``left_course``.
        """
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ParameterError("options", unknown, f"unknown keys; known: {RESET_OPTIONS}")
        rng = self.np_random
        course = self._draw_course(rng, options)
        if options.get("start") is not None:
            pose = as_finite_array("options['start']", options["start"], last_dim=3)
            pose = pose.reshape(3).astype(float)
        else:
            pose = self._start(rng, course)
        self.course, self._pose, self._steps = course, pose, 0
        self._trajectory = [pose.copy()]
        clearance = self._clearances(pose[None])
        if clearance[0] <= self.settings.contact_distance:
            raise ParameterError("options['start']", pose.tolist(),
                                 "the sensor overlaps an obstacle at the start, or is within "
                                 f"contact_distance={self.settings.contact_distance:g} m of one")
        self._observation = self._observe(pose[None])[0]
        info = info_arrays(pose[None], clearance, np.zeros(1, dtype=np.int64),
                           np.array([course.seed]))
        return self._observation.copy(), _row(info, 0)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Hold the turn rate of ``action`` for one control period.

        Parameters
        ----------
        action : array_like, shape ``(1,)``
            In ``[−1, 1]`` (clipped): the turn rate as a fraction of ``turn_rate_limit``.

        Returns
        -------
        tuple
            ``(observation, reward, terminated, truncated, info)`` (see the class notes).
        """
        if self.course is None:
            raise ParameterError("env", "not reset", "call reset() before step()")
        s = self.settings
        before = self._pose[None]
        after = self.vehicle.step(before, commands(s, np.reshape(action, (1, -1))),
                                  s.control_period)
        self._steps += 1
        clearance = self._clearances(after)
        steps = np.array([self._steps])
        result = outcome(s, before, after, clearance, steps, np.array([self.course.finish_x]),
                         np.array([self.course.back_x]))
        self._pose = after[0]
        self._trajectory.append(self._pose.copy())
        if not result["collision"][0]:
            self._observation = self._observe(after)[0]
        info = info_arrays(after, clearance, steps, np.array([self.course.seed]), result)
        return (self._observation.copy(), float(result["reward"][0]),
                bool(result["terminated"][0]), bool(result["truncated"][0]), _row(info, 0))

    def render(self) -> np.ndarray | None:
        """The course and the trajectory so far, ``H × W × 3`` uint8 (``render_mode="rgb_array"``).

        Returns
        -------
        numpy.ndarray of uint8, shape ``(H, W, 3)``, or None
            None when the environment was made without a render mode.
        """
        if self.render_mode is None:
            return None
        from .render import draw_course

        return draw_course(self.course, np.array(self._trajectory).reshape(-1, 3),
                           self.settings.sensor.radius)

    # -- internals -------------------------------------------------------------------------

    def _observe(self, poses: np.ndarray) -> np.ndarray:
        """Observations at ``poses`` (K, 3) of this course, noise from this generator."""
        images = add_noise(self.settings, self._images(poses), [self.np_random])
        return observations(self.settings, images)

    def _images(self, poses: np.ndarray) -> np.ndarray:
        """Images (V) at ``poses`` (K, 3) of the current course."""
        return np.asarray(self.course.model.image(self.settings.sensor, poses), dtype=float)

    def _clearances(self, poses: np.ndarray) -> np.ndarray:
        """Clearances (m) of the sensor disc at ``poses`` (K, 3) of the current course."""
        return np.asarray(self.course.model.clearance(poses, self.settings.sensor.radius),
                          dtype=float).reshape(len(poses))


def add_noise(settings: Settings, images: np.ndarray, generators: list) -> np.ndarray:
    """Images plus receptor noise, row ``k`` drawn from ``generators[k]`` (none at zero noise).

    Parameters
    ----------
    settings : Settings
        The environment's settings (``noise``, V).
    images : numpy.ndarray, shape ``(K, m)``
        Images, V.
    generators : list of numpy.random.Generator
        One per row.

    Returns
    -------
    numpy.ndarray, shape ``(K, m)``
    """
    if settings.noise == 0.0:
        return images
    noise = np.stack([g.normal(0.0, settings.noise, images.shape[1]) for g in generators])
    return images + noise


def _row(info: dict, k: int) -> dict:
    """Row ``k`` of an info of arrays, as Python scalars and a pose array."""
    out = {}
    for key, value in info.items():
        item = value[k]
        out[key] = item.copy() if isinstance(item, np.ndarray) else item.item()
    return out
