"""Gymnasium environments: electric-sense navigation as a benchmark for learned controllers.

``import electrolocation`` registers them with Gymnasium when it is installed (the optional
extra ``gym``)::

    import gymnasium as gym, electrolocation
    env = gym.make("electrolocation/Field-v0")
    envs = gym.make_vec("electrolocation/Field-v0", num_envs=64,
                        vectorization_mode="vector_entry_point")

* ``electrolocation/Tunnel-v0`` — :class:`TunnelEnv`: a straight tunnel of random width,
  analytic (1 m and tank scale);
* ``electrolocation/Corridor-v0`` — :class:`CorridorEnv`: a narrow random field (straight
  barricades 0.9 m apart, a few cylinders), superposed model;
* ``electrolocation/Field-v0`` — :class:`FieldEnv`: a random field of cylinders between
  barricades 1.9 m apart, superposed model.

Observation, action, reward and termination: :class:`~.base.ElectricSenseEnv` and
``docs/rl.md``. Native vector environments (:class:`~.vector.ElectricSenseVectorEnv`) step all
copies in one process; :mod:`.policies` wraps any navigator as a policy (the WFI baselines).
"""

from __future__ import annotations

from .base import IMAGE_SCALE, Course, ElectricSenseEnv
from .field import CorridorEnv, CorridorVectorEnv, FieldEnv, FieldVectorEnv, scene_library
from .policies import NavigatorPolicy, wfi_policy
from .tunnel import TunnelEnv, TunnelVectorEnv
from .vector import ElectricSenseVectorEnv

__all__ = [
    "IMAGE_SCALE",
    "CorridorEnv",
    "CorridorVectorEnv",
    "Course",
    "ElectricSenseEnv",
    "ElectricSenseVectorEnv",
    "FieldEnv",
    "FieldVectorEnv",
    "NavigatorPolicy",
    "TunnelEnv",
    "TunnelVectorEnv",
    "scene_library",
    "wfi_policy",
]
