"""``electrolocation/Tunnel-v0``: a straight tunnel of random width, the analytic model.

The walls are planes at ``y = ±a`` (:class:`~electrolocation.field.analytic.Tunnel`, the
method of images of Chapter 2), so a step costs one analytic image. Each reset draws the
half-width ``a`` uniformly from :attr:`TunnelEnv.half_widths` (the WFI navigator of the
``tunnel-*`` scenarios is designed on ``a = 0.5`` m) and a start pose at ``x = 0``.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from .._validation import check_positive
from ..errors import ParameterError
from ..field.analytic import Tunnel
from .base import BACK_DISTANCE, Course, ElectricSenseEnv, start_pose
from .vector import ElectricSenseVectorEnv

__all__ = ["TunnelEnv", "TunnelVectorEnv"]

#: Walls per material case: (upper, lower) boundaries (mixed: upper conducting, as the
#: ``tunnel-mixed`` scenario).
_WALLS = {"conductive": ("conductor", "conductor"), "insulating": ("insulator", "insulator"),
          "mixed": ("conductor", "insulator")}


class TunnelEnv(ElectricSenseEnv):
    """A straight tunnel of random half-width; the finish line 4 m (tank: 0.9 m) on.

    The options and the definitions of observation, action, reward and termination are those
    of :class:`~electrolocation.envs.base.ElectricSenseEnv`. The vehicle, sensor and the WFI
    navigator are the ``tunnel-<materials>`` scenario's at 1 m scale and
    ``tank-tunnel-<materials>``'s in the tank (where the scenario's tank is left out: the
    walls alone, analytically).

    Parameters
    ----------
    materials : {"conductive", "insulating", "mixed"}, default "conductive"
        Both walls conducting, both insulating, or the upper one conducting and the lower one
        insulating.
    half_width : float or (float, float), optional
        The half-width, m, or the range it is drawn from (default: 0.4–0.6 m at 1 m scale,
        0.1–0.13 m in the tank).
    **options
        The options of :class:`~electrolocation.envs.base.ElectricSenseEnv`.
    """

    course_kind: ClassVar[str] = "tunnel"
    #: Default range of the half-width per scale, m.
    half_widths: ClassVar[Mapping[str, tuple[float, float]]] = MappingProxyType(
        {"1m": (0.4, 0.6), "tank": (0.1, 0.13)})

    def __init__(self, materials: str = "conductive", *,
                 half_width: float | tuple[float, float] | None = None, **options) -> None:
        super().__init__(materials, **options)
        if half_width is None:
            half_width = self.half_widths[self.settings.scale]
        values = np.atleast_1d(np.asarray(half_width, dtype=float))
        if values.size not in (1, 2):
            raise ParameterError("half_width", half_width, "must be a number or (low, high)")
        low, high = (check_positive("half_width", float(v)) for v in (values[0], values[-1]))
        if high < low or low <= self.settings.sensor.radius:
            raise ParameterError("half_width", half_width,
                                 f"must be (low, high) with high >= low > the sensor radius "
                                 f"{self.settings.sensor.radius:g} m")
        self.half_width_range = (low, high)

    def _draw_course(self, rng: np.random.Generator, options: Mapping) -> Course:
        if options.get("scene_seed") is not None:
            raise ParameterError("options['scene_seed']", options["scene_seed"],
                                 "a tunnel has no scene; give half_width")
        if options.get("half_width") is not None:
            a = check_positive("options['half_width']", options["half_width"])
        else:
            low, high = self.half_width_range
            a = float(rng.uniform(low, high)) if high > low else low
        upper, lower = _WALLS[self.settings.materials]
        s = self.settings
        return Course(analytic=Tunnel(half_width=a, upper=upper, lower=lower), start_x=0.0,
                      finish_x=self.course_length[s.scale],
                      back_x=-BACK_DISTANCE[s.scale], half_width=a)

    def _start(self, rng: np.random.Generator, course: Course) -> np.ndarray:
        return start_pose(rng, course.start_x,
                          0.5 * (course.half_width - self.settings.sensor.radius))


class TunnelVectorEnv(ElectricSenseVectorEnv):
    """``num_envs`` copies of :class:`TunnelEnv` stepped together (one process, numpy).

    Parameters
    ----------
    num_envs : int, default 1
        Number of copies.
    **options
        Options of :class:`TunnelEnv`, for every copy.
    """

    env_class: ClassVar[type] = TunnelEnv
