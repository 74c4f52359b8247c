"""``electrolocation/Field-v0`` and ``Corridor-v0``: random fields of cylinders, superposed.

Each reset draws a new random field with :func:`~electrolocation.scene.generate.generate_scene`
(seeded from the environment's generator, radii on a 1 cm grid) and builds its
:class:`~electrolocation.field.fast.superposed.SuperposedSceneModel` from the environment's
:class:`~electrolocation.field.fast.superposed.SceneLibrary`: the straight barricades' strip
table and one table per cylinder kind (radius, material), built on first use and shared by
every later field. The first reset therefore costs the library (tens of seconds: the frame's
strip and the first cylinder kinds), later ones a few milliseconds (plus a few seconds for each
new kind, nine per material case at most); pass one ``library=`` to several environments
(:func:`scene_library`) to build it once.

**Corridor-v0 is a narrow field**, not the curved cluttered corridor of the ``corridor-*``
scenarios (blocks and wedges standing on curved walls), which the superposed model cannot
represent: two straight barricades 0.9 m apart (``half_width = 0.45``) with free cylinders
between them at the corridor generator's density (0.75–1.5 per m², 2–4 cylinders).

Only the 1 m scale: the tank-scale field stands inside the glass tank, which is not a straight
frame, so ``scale="tank"`` raises :class:`~electrolocation.errors.ParameterError`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import ClassVar

import numpy as np

from .._validation import check_int_at_least
from ..errors import ParameterError
from ..field.fast.multiscene import SceneBatch, SceneParts
from ..field.fast.superposed import SceneLibrary
from ..scenario import load_scenario
from ..scene.generate import GeneratedScene, generate_scene
from .base import BACK_DISTANCE, Course, ElectricSenseEnv, start_pose
from .vector import ElectricSenseVectorEnv

__all__ = ["CorridorEnv", "CorridorVectorEnv", "FieldEnv", "FieldVectorEnv", "scene_library"]

#: generate_scene arguments the environment sets itself.
_RESERVED = ("kind", "seed", "scale", "materials", "barricades")
#: The generator's arguments per course (Corridor-v0: a narrow field at corridor density).
_COURSES = {"field": {}, "corridor": {"half_width": 0.45, "density": (0.75, 1.5)}}
#: Largest lateral start offset per course, m.
_LATERAL = {"field": 0.3, "corridor": 0.2}


def _scene_options(course: str, scene_options: Mapping | None) -> dict:
    options = dict(scene_options or {})
    reserved = sorted(set(options) & set(_RESERVED))
    if reserved:
        raise ParameterError("scene_options", reserved,
                             f"are set by the environment ({', '.join(_RESERVED)})")
    return {"radius_step": 0.01, **_COURSES[course], **options}


def _draw(course: str, seed: int, materials: str, options: Mapping) -> GeneratedScene:
    return generate_scene("field", seed=seed, scale="1m", materials=materials, **options)


def scene_library(course: str = "field", *, scene_options: Mapping | None = None,
                  **settings) -> SceneLibrary:
    """A :class:`SceneLibrary` for Field-v0 or Corridor-v0 (the ``field-*`` scenarios' BEM).

    The sensor, panel size and dimension of the built-in ``field-*`` scenarios, the scene size
    of the course's fields and a reach of twice it. Nothing is built until a scene needs it.

    Parameters
    ----------
    course : {"field", "corridor"}, default "field"
        Which environment's fields.
    scene_options : mapping, optional
        The environment's ``scene_options`` (they set the fields' size).
    **settings
        Override the BEM settings (``dimension``, ``panel_size``, ``depth``) or the library's
        (``nodes``, ``rotations``, ``tolerance``, ``clearance``): a coarse library for tests.

    Returns
    -------
    SceneLibrary
    """
    if course not in _COURSES:
        raise ParameterError("course", course, f"must be one of {tuple(_COURSES)}")
    scenario = load_scenario("field-conductive")
    env = scenario.environment
    bem = {"dimension": env.dimension, "panel_size": env.panel_size, "depth": env.depth}
    for key in ("dimension", "panel_size", "depth"):
        if key in settings:
            bem[key] = settings.pop(key)
    from ..sensor import RingSensor

    sensor = RingSensor(receptors=scenario.sensor.receptors, radius=scenario.sensor.radius,
                        current=scenario.sensor.current)
    size = _draw(course, 0, "conductive", _scene_options(course, scene_options)).scene().size
    return SceneLibrary(sensor, bem, scene_size=size, reach=2.0 * size, **settings)


class FieldEnv(ElectricSenseEnv):
    """A random field of cylinders between two straight barricades, 4 m to the finish line.

    The options and the definitions of observation, action, reward and termination are those
    of :class:`~electrolocation.envs.base.ElectricSenseEnv`; sensor, vehicle and the WFI
    navigator are the ``field-<materials>-wfi`` scenario's. Each reset draws a field (barricades
    at ``y = ±0.95`` m from ``x = −0.4`` to ``4.4`` m, 1.1–2.2 cylinders per m² of radius
    0.06–0.14 m in ``0.4 ≤ x ≤ 4``, every gap passable) and a start at ``x = 0``,
    ``|y| ≤ 0.3`` m, ``|θ| ≤ 0.3`` rad (as the superposed benchmark's starts).

    Parameters
    ----------
    materials : {"conductive", "insulating", "mixed"}, default "conductive"
        The fields' material case (mixed: lower barricade conducting, upper barricade and
        cylinders insulating, as ``field-mixed``).
    library : SceneLibrary, optional
        Shared tables (:func:`scene_library`); default: this environment's own, built at the
        first reset.
    scene_options : mapping, optional
        More arguments of :func:`~electrolocation.scene.generate.generate_scene` (``density``,
        ``radius_min``, ``radius_max``, ``radius_step``, ``length`` …; not ``kind``, ``seed``,
        ``scale``, ``materials``, ``barricades``).
    scene_seeds : sequence of int, optional
        Draw each reset's field from these generator seeds (uniformly) instead of a fresh seed;
        their scenes are kept, so a reset then costs no drawing. Default: a fresh field per
        reset.
    **options
        The options of :class:`~electrolocation.envs.base.ElectricSenseEnv` (``scale`` must be
        ``"1m"``).
    """

    course_kind: ClassVar[str] = "field"

    def __init__(self, materials: str = "conductive", *, library: SceneLibrary | None = None,
                 scene_options: Mapping | None = None, scene_seeds: Sequence[int] | None = None,
                 **options) -> None:
        if library is not None and not isinstance(library, SceneLibrary):
            raise ParameterError("library", type(library).__name__,
                                 "must be a SceneLibrary (see scene_library)")
        self.scene_options = _scene_options(self.course_kind, scene_options)
        self._library = library  # before the settings: their contact distance is its resolution
        super().__init__(materials, **options)
        if library is not None:
            own, sensor = library.sensor, self.settings.sensor
            if own.receptors != sensor.receptors or not np.isclose(own.radius, sensor.radius):
                raise ParameterError("library", library.sensor,
                                     f"must be built for the scenario's sensor ({sensor})")
        if scene_seeds is not None:
            seeds = [check_int_at_least("scene_seeds", s, 0) for s in scene_seeds]
            if not seeds:
                raise ParameterError("scene_seeds", scene_seeds, "must not be empty")
            scene_seeds = tuple(seeds)
        self.scene_seeds = scene_seeds
        self._scenes: dict[int, tuple] = {}
        self._batch: SceneBatch | None = None
        self._like: FieldEnv | None = None  # whose batch's table of cylinder kinds to share

    def _check_scale(self, scale: str) -> None:
        if scale != "1m":
            raise ParameterError(
                "scale", scale, f"{type(self).__name__} runs on the superposed model, which "
                "needs straight barricades alone; the tank-scale field stands inside the glass "
                "tank: only scale='1m' is supported (Tunnel-v0 has both)")

    def _resolution(self) -> float:
        return self.library.resolution

    @property
    def library(self) -> SceneLibrary:
        """The scene library (built on first use)."""
        if self._library is None:
            self._library = scene_library(self.course_kind, scene_options=self.scene_options)
        return self._library

    def _draw_course(self, rng: np.random.Generator, options: Mapping) -> Course:
        if options.get("half_width") is not None:
            raise ParameterError("options['half_width']", options["half_width"],
                                 "a field's width is its scene's; give scene_seed")
        seed = options.get("scene_seed")
        if seed is None:
            if self.scene_seeds is None:
                seed = int(rng.integers(0, 2**31 - 1))
            else:
                seed = self.scene_seeds[int(rng.integers(len(self.scene_seeds)))]
        seed = check_int_at_least("scene_seed", seed, 0)
        found = self._scenes.get(seed)
        if found is None:
            drawn = _draw(self.course_kind, seed, self.settings.materials, self.scene_options)
            scene = drawn.scene()
            water = scene.water.conductivity
            obstacles = tuple((o.geometry, bool(o.perfect_conductor)
                               or o.material.conductivity > water) for o in scene.obstacles)
            found = (drawn.start_x, drawn.finish_x, drawn.half_width, scene, obstacles)
            if self.scene_seeds is not None:
                self._scenes[seed] = found
        start_x, finish_x, half_width, scene, obstacles = found
        parts = SceneParts.of_scene(scene, self.library)
        if self._batch is None:
            like = None if self._like is None else self._like._batch
            self._batch = SceneBatch([parts], like=like)
        else:
            self._batch.replace(0, parts)
        return Course(analytic=None, start_x=start_x, finish_x=finish_x,
                      back_x=start_x - BACK_DISTANCE["1m"], half_width=half_width,
                      obstacles=obstacles, seed=seed, parts=parts, library=self.library)

    def _images(self, poses: np.ndarray) -> np.ndarray:
        return self._batch.image(self.settings.sensor, poses, np.zeros(len(poses), dtype=int))

    def _clearances(self, poses: np.ndarray) -> np.ndarray:
        return self._batch.clearance(poses, self.settings.sensor.radius,
                                     np.zeros(len(poses), dtype=int))

    def _start(self, rng: np.random.Generator, course: Course) -> np.ndarray:
        return start_pose(rng, course.start_x,
                          min(_LATERAL[self.course_kind],
                              course.half_width - self.settings.sensor.radius - 0.1))


class CorridorEnv(FieldEnv):
    """A narrow random field: barricades 0.9 m apart, a few cylinders (see the module notes).

    Parameters
    ----------
    materials : {"conductive", "insulating", "mixed"}, default "conductive"
        The material case.
    **options
        The options of :class:`FieldEnv`.
    """

    course_kind: ClassVar[str] = "corridor"

    def __init__(self, materials: str = "conductive", **options) -> None:
        super().__init__(materials, **options)


class FieldVectorEnv(ElectricSenseVectorEnv):
    """``num_envs`` copies of :class:`FieldEnv` stepped together, sharing one library.

    Images of all copies come from one batched call
    (:class:`~electrolocation.field.fast.multiscene.SceneBatch`).

    Parameters
    ----------
    num_envs : int, default 1
        Number of copies.
    **options
        Options of :class:`FieldEnv`, for every copy (one ``library`` is shared by all).
    """

    env_class: ClassVar[type] = FieldEnv

    def __init__(self, num_envs: int = 1, **options) -> None:
        if options.get("library") is None:  # one library for every copy, made once
            options["library"] = scene_library(self.env_class.course_kind,
                                               scene_options=options.get("scene_options"))
        super().__init__(num_envs, **options)

    def _share(self) -> None:
        first = self.envs[0]
        library = first.library
        for env in self.envs:
            env._scenes = first._scenes
            env._library = library
            env._like = first  # its batch's table of cylinder kinds is everyone's


class CorridorVectorEnv(FieldVectorEnv):
    """``num_envs`` copies of :class:`CorridorEnv` stepped together, sharing one library.

    Parameters
    ----------
    num_envs : int, default 1
        Number of copies.
    **options
        Options of :class:`CorridorEnv`, for every copy.
    """

    env_class: ClassVar[type] = CorridorEnv
