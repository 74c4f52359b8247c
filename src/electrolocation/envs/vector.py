"""The native vector environment: all copies stepped in one process, batched.

:class:`ElectricSenseVectorEnv` holds ``num_envs`` copies of a single environment (for their
courses, generators and resets) and steps them together: one batched unicycle step, one batched
clearance and image call (:class:`~electrolocation.field.fast.multiscene.SceneBatch` for the
superposed fields), the reward and termination of :mod:`.base` on arrays. Copy ``i`` is
exactly the single environment seeded ``seed + i`` and stepped with the same actions: the same
draws from the same generator in the same order, the same definitions (``tests/envs`` checks
it, through an autoreset).

**Autoreset** — Gymnasium's default, next-step mode (``metadata["autoreset_mode"]`` is
``AutoresetMode.NEXT_STEP``): the step after a copy terminated or was truncated resets that
copy (from its own generator, no new seed) and ignores its action; it returns the first
observation of the new episode with reward 0 and neither flag set.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._validation import check_int_at_least
from ..errors import ParameterError
from .base import (
    ElectricSenseEnv,
    add_noise,
    commands,
    info_arrays,
    observations,
    outcome,
)

__all__ = ["ElectricSenseVectorEnv"]


class ElectricSenseVectorEnv(VectorEnv):
    """``num_envs`` copies of an :class:`~electrolocation.envs.base.ElectricSenseEnv`, batched.

    Parameters
    ----------
    num_envs : int, default 1
        Number of copies.
    **options
        Options of the single environment (:attr:`env_class`), for every copy.
    """

    metadata: ClassVar[dict] = {"render_modes": ["rgb_array"], "render_fps": 20,
                                "autoreset_mode": AutoresetMode.NEXT_STEP}
    #: The single environment of the copies.
    env_class: ClassVar[type] = ElectricSenseEnv

    def __init__(self, num_envs: int = 1, **options) -> None:
        self.num_envs = check_int_at_least("num_envs", num_envs, 1)
        options.pop("max_episode_steps", None)  # the time limit is the environment's own
        self.envs = [self.env_class(**options) for _ in range(self.num_envs)]
        self._share()
        first = self.envs[0]
        self.settings = first.settings
        self.vehicle = first.vehicle
        self.render_mode = first.render_mode
        self.metadata = {**self.metadata, "render_fps": first.metadata["render_fps"]}
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(first.observation_space, self.num_envs)
        self.action_space = batch_space(first.action_space, self.num_envs)
        n, m = self.num_envs, self.settings.observation_size
        self._poses = np.zeros((n, 3))
        self._steps = np.zeros(n, dtype=np.int64)
        self._observations = np.zeros((n, m), dtype=np.float32)
        self._clearance = np.zeros(n)
        self._finish = np.zeros(n)
        self._back = np.zeros(n)
        self._seeds = np.full(n, -1, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._started = np.zeros(n, dtype=bool)
        self._trajectories: list[list[np.ndarray]] = [[] for _ in range(n)]
        self._batch = None

    def _share(self) -> None:
        """Share what the copies can share (a field's library); nothing here."""

    # -- the Gymnasium interface -----------------------------------------------------------

    def reset(self, *, seed: int | list | None = None,
              options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Reset every copy (or those of ``options["reset_mask"]``).

        Parameters
        ----------
        seed : int or list of int, optional
            An int seeds copy ``i`` with ``seed + i``; a list gives each copy's seed (None
            entries: not reseeded).
        options : dict, optional
            Reset options of the single environment, for every copy reset; and
            ``"reset_mask"``, bool ``(num_envs,)``: reset only these copies.

        Returns
        -------
        tuple
            ``(observations (num_envs, d), info)``: ``info`` as the single environment's, each
            entry an array over the copies (with its ``"_key"`` mask).
        """
        n = self.num_envs
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        mask = np.ones(n, dtype=bool) if mask is None else np.asarray(mask, dtype=bool)
        if mask.shape != (n,):
            raise ParameterError("options['reset_mask']", mask.tolist(),
                                 f"must be {n} booleans")
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ParameterError("seed", seed, f"must be an int or {n} seeds")
        for i in np.flatnonzero(mask):
            self._reset_copy(i, seeds[i], options)
        self._refresh_batch(np.flatnonzero(mask))
        return self._observations.copy(), self._info(None, mask)

    def step(self, actions: np.ndarray) -> tuple:
        """Step every copy; copies whose episode ended at the last step are reset instead.

        Parameters
        ----------
        actions : array_like, shape ``(num_envs, 1)``
            Actions in ``[−1, 1]`` (clipped), one per copy.

        Returns
        -------
        tuple
            ``(observations, rewards, terminations, truncations, info)``, arrays over the
            copies (rewards float64, flags bool).
        """
        n = self.num_envs
        if not self._started.all():
            raise ParameterError("env", "not reset", "call reset() before step()")
        actions = np.asarray(actions, dtype=float).reshape(n, -1)
        s = self.settings
        rewards = np.zeros(n)
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        flags = {key: np.zeros(n, dtype=bool) for key in ("collision", "finished", "left_course")}
        resetting = np.flatnonzero(self._autoreset)
        moving = np.flatnonzero(~self._autoreset)
        for i in resetting:
            self._reset_copy(i, None, {})
        self._refresh_batch(resetting)
        if len(moving):
            before = self._poses[moving]
            after = self.vehicle.step(before, commands(s, actions[moving]), s.control_period)
            self._steps[moving] += 1
            clearance = self._clearances(after, moving)
            result = outcome(s, before, after, clearance, self._steps[moving],
                             self._finish[moving], self._back[moving])
            self._poses[moving] = after
            self._clearance[moving] = clearance
            if self.render_mode is not None:
                for k, i in enumerate(moving):
                    self._trajectories[i].append(after[k].copy())
            seeing = moving[~result["collision"]]
            if len(seeing):
                images = self._images(self._poses[seeing], seeing)
                images = add_noise(s, images, [self.envs[i].np_random for i in seeing])
                self._observations[seeing] = observations(s, images)
            rewards[moving] = result["reward"]
            terminated[moving] = result["terminated"]
            truncated[moving] = result["truncated"]
            for key, value in flags.items():
                value[moving] = result[key]
        self._autoreset = terminated | truncated
        info = self._info(flags, np.ones(n, dtype=bool))
        return self._observations.copy(), rewards, terminated, truncated, info

    def render(self) -> tuple | None:
        """Each copy's course and trajectory, as the single environment draws them.

        Returns
        -------
        tuple of numpy.ndarray of uint8, shape ``(H, W, 3)``, or None
            None without a render mode.
        """
        if self.render_mode is None:
            return None
        from .render import draw_course

        return tuple(draw_course(env.course, np.array(t).reshape(-1, 3),
                                 self.settings.sensor.radius)
                     for env, t in zip(self.envs, self._trajectories, strict=True))

    def close_extras(self, **kwargs) -> None:
        """Close the copies.

        Parameters
        ----------
        **kwargs
            Unused (Gymnasium's signature).
        """
        for env in self.envs:
            env.close()

    # -- internals -------------------------------------------------------------------------

    def _reset_copy(self, i: int, seed: int | None, options: dict) -> None:
        env = self.envs[i]
        observation, info = env.reset(seed=seed, options=options)
        course = env.course
        self._observations[i] = observation
        self._poses[i] = env.pose
        self._steps[i] = 0
        self._clearance[i] = info["clearance"]
        self._finish[i], self._back[i], self._seeds[i] = (course.finish_x, course.back_x,
                                                          course.seed)
        self._autoreset[i] = False
        self._started[i] = True
        self._trajectories[i] = [env.pose]

    def _refresh_batch(self, reset: np.ndarray) -> None:
        """Keep the batched scenes in step with the copies' courses after resets."""
        if not len(reset) or not self._started.all():
            return
        parts = [env.course.parts for env in self.envs]
        if any(p is None for p in parts):
            self._batch = None
            return
        from ..field.fast.multiscene import SceneBatch

        if self._batch is None or len(reset) > self.num_envs // 2:
            self._batch = SceneBatch(parts, like=getattr(self.envs[0], "_batch", None))
            return
        for i in reset:
            self._batch.replace(int(i), parts[i])

    def _images(self, poses: np.ndarray, rows: np.ndarray) -> np.ndarray:
        sensor = self.settings.sensor
        if self._batch is not None:
            return self._batch.image(sensor, poses, scenes=rows)
        return np.concatenate([np.asarray(self.envs[i].course.model.image(sensor, poses[k:k + 1]),
                                          dtype=float).reshape(1, -1)
                               for k, i in enumerate(rows)])

    def _clearances(self, poses: np.ndarray, rows: np.ndarray) -> np.ndarray:
        radius = self.settings.sensor.radius
        if self._batch is not None:
            return self._batch.clearance(poses, radius, scenes=rows)
        return np.concatenate([np.asarray(self.envs[i].course.model.clearance(
            poses[k:k + 1], radius), dtype=float).reshape(1) for k, i in enumerate(rows)])

    def _info(self, flags: dict | None, mask: np.ndarray) -> dict:
        info = info_arrays(self._poses.copy(), self._clearance.copy(), self._steps.copy(),
                           self._seeds.copy(), flags)
        out = {}
        for key, value in info.items():
            out[key] = value
            out[f"_{key}"] = mask.copy()
        return out
