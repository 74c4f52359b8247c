"""Baselines: a navigator (estimator + controller) as a policy of the environments.

:class:`NavigatorPolicy` turns observations back into images (``× IMAGE_SCALE``), steps a
:class:`~electrolocation.navigate.Navigator` — any one: today's WFI navigator of the scenarios
(:func:`wfi_policy`), a filter, a future clutter navigator — and returns its turn-rate command
as an action (``command / turn_rate_limit``). It has both the plain interface
(``policy(observation) -> action``) and stable-baselines3's
(``policy.predict(observation, state, episode_start, deterministic) -> (action, state)``), so
one evaluation loop serves the baselines and a trained agent.
"""

from __future__ import annotations

import copy

import numpy as np

from .._validation import check_int_at_least, check_positive
from ..errors import ParameterError
from ..navigate.navigator import Navigator
from ..scenario import load_scenario

__all__ = ["NavigatorPolicy", "wfi_policy"]


class NavigatorPolicy:
    """A navigator behind the environments' interface: observation → action.

    Each row of a batch of observations (a copy of a vector environment) has a navigator of
    its own, a copy of ``navigator``, so that its state (integrals, filter states) is its own
    and is forgotten at that row's ``episode_start``.

    Parameters
    ----------
    navigator : Navigator
        The estimator and controller (with the vehicle's turn-rate limit).
    image_scale : float
        The observation's voltage scale, V (:data:`~electrolocation.envs.base.IMAGE_SCALE`).
    receptors : int
        Receptor count ``m`` (the observation's first ``m`` entries are the image).
    turn_rate_limit : float
        The environment's turn rate at action ``±1``, rad/s.
    control_period : float
        The environment's step, s.
    """

    def __init__(self, navigator: Navigator, *, image_scale: float, receptors: int,
                 turn_rate_limit: float, control_period: float) -> None:
        if not isinstance(navigator, Navigator):
            raise ParameterError("navigator", type(navigator).__name__, "must be a Navigator")
        self.navigator = navigator
        self.image_scale = check_positive("image_scale", image_scale)
        self.receptors = check_int_at_least("receptors", receptors, 1)
        self.turn_rate_limit = check_positive("turn_rate_limit", turn_rate_limit)
        self.control_period = check_positive("control_period", control_period)
        self._rows: list[Navigator] = []

    @classmethod
    def for_env(cls, env: object, navigator: Navigator | None = None) -> NavigatorPolicy:
        """The policy of ``navigator`` for an environment (single or vector, wrapped or not).

        Parameters
        ----------
        env : gymnasium.Env or gymnasium.vector.VectorEnv
            An ``electrolocation/*`` environment.
        navigator : Navigator, optional
            Default: the environment's scenario's WFI navigator (:func:`wfi_policy`).

        Returns
        -------
        NavigatorPolicy
        """
        settings = getattr(getattr(env, "unwrapped", env), "settings", None)
        if settings is None:
            raise ParameterError("env", type(env).__name__,
                                 "must be an electrolocation environment")
        if navigator is None:
            navigator = scenario_navigator(settings.scenario)
        return cls(navigator, image_scale=settings.image_scale,
                   receptors=settings.sensor.receptors,
                   turn_rate_limit=settings.turn_rate_limit,
                   control_period=settings.control_period)

    def reset(self, count: int = 1) -> None:
        """Start ``count`` episodes afresh (every row's navigator forgets its state).

        Parameters
        ----------
        count : int, default 1
            Rows of the observations to come.
        """
        count = check_int_at_least("count", count, 1)
        self._rows = [self._fresh() for _ in range(count)]

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        """Actions for observations (a new row count resets every row).

        Parameters
        ----------
        observation : array_like, shape ``(d,)`` or ``(N, d)``
            Observations of a single or a vector environment.

        Returns
        -------
        numpy.ndarray of float32, shape ``(1,)`` or ``(N, 1)``
        """
        return self.predict(observation)[0]

    def predict(self, observation: np.ndarray, state: object = None,
                episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Actions for observations, as stable-baselines3's ``predict``.

        Parameters
        ----------
        observation : array_like, shape ``(d,)`` or ``(N, d)``
            Observations.
        state : object, optional
            Unused (the navigators keep their own state); returned as None.
        episode_start : array_like of bool, shape ``(N,)``, optional
            Rows whose episode starts with this observation (their navigators are reset).
        deterministic : bool, default True
            Unused (the navigators are deterministic).

        Returns
        -------
        tuple
            ``(actions, None)``; actions float32, shape ``(1,)`` or ``(N, 1)``, in ``[−1, 1]``.
        """
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs)
        if obs.ndim != 2 or obs.shape[1] < self.receptors:
            raise ParameterError("observation", f"array of shape {np.shape(observation)}",
                                 f"must be (d,) or (N, d) with d >= {self.receptors}")
        if len(self._rows) != len(obs):
            self.reset(len(obs))
        if episode_start is not None:
            starts = np.asarray(episode_start, dtype=bool).reshape(-1)
            for i in np.flatnonzero(starts[:len(obs)]):
                self._rows[i] = self._fresh()
        images = obs[:, :self.receptors] * self.image_scale
        commands = np.array([row.step(images[i:i + 1], self.control_period)[0]
                             for i, row in enumerate(self._rows)])
        actions = np.clip(commands / self.turn_rate_limit, -1.0, 1.0).astype(np.float32)
        actions = actions.reshape(-1, 1)
        return (actions[0] if single else actions), None

    def _fresh(self) -> Navigator:
        row = copy.deepcopy(self.navigator)
        row.reset(1)
        return row


def scenario_navigator(name: str) -> Navigator:
    """The WFI navigator of a built-in scenario (estimator designed on its analytic design).

    Parameters
    ----------
    name : str
        A scenario, e.g. ``"field-conductive"``.

    Returns
    -------
    Navigator
    """
    from ..assembly import assemble

    scenario = load_scenario(name)
    design = scenario.estimator.design or scenario.environment
    return assemble(scenario.model_copy(update={"environment": design})).navigator


def wfi_policy(env: object) -> NavigatorPolicy:
    """Today's WFI navigator of the environment's scenario, as a policy.

    ``field-<materials>-wfi`` for Field-v0 and Corridor-v0 (designed on a 0.45 m conducting
    tunnel), ``tunnel-<materials>`` (``tank-tunnel-<materials>``) for Tunnel-v0.

    Parameters
    ----------
    env : gymnasium.Env or gymnasium.vector.VectorEnv
        An ``electrolocation/*`` environment.

    Returns
    -------
    NavigatorPolicy
    """
    return NavigatorPolicy.for_env(env)
