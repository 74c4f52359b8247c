"""One function that builds the stateful estimator kinds from plain arguments.

The assembly's ``build_estimator`` maps ``[estimator]`` onto it; ``"wfi"`` itself is the
navigator's :class:`~electrolocation.navigate.StaticEstimator` around the WFI estimator (this
package sits below :mod:`electrolocation.navigate` and does not build it).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_choice, check_int_at_least, check_nonnegative, check_positive
from ..errors import ParameterError
from ..wfi import Estimator as WfiEstimator
from ._base import BatchedEstimator
from .kalman import WfiKalman
from .model import ImageMap
from .nonlinear import NonlinearEstimator
from .particle import ParticleFilter
from .ukf import UnscentedKalman

__all__ = ["ESTIMATOR_KINDS", "make_estimator"]

#: The estimator kinds of ``[estimator] kind``.
ESTIMATOR_KINDS = ("wfi", "wfi-kalman", "nonlinear", "ukf", "particle")


def make_estimator(kind: str, wfi: WfiEstimator, *, speed: float,
                   image_map: ImageMap | None = None, measurement_noise: float = 0.0,
                   particles: int = 256, seed: int = 0,
                   process_noise: float | None = None,
                   lateral_process_noise: float | None = None) -> BatchedEstimator:
    """A stateful estimator of the given kind.

    Parameters
    ----------
    kind : {"wfi-kalman", "nonlinear", "ukf", "particle"}
        Which estimator (see :mod:`electrolocation.estimation`; ``"wfi"`` is built by the
        caller as :class:`~electrolocation.navigate.StaticEstimator`).
    wfi : electrolocation.wfi.Estimator
        The static WFI estimator (every kind uses it: as itself, as the Kalman filter's
        measurement, or as the least-squares start).
    speed : float
        Forward speed ``U``, m/s (for the filters' motion model).
    image_map : ImageMap, optional
        The design model's image map; required by ``"nonlinear"``, ``"ukf"``, ``"particle"``.
    measurement_noise : float, default 0
        White image noise per receptor the filters assume, V RMS
        (:attr:`electrolocation.noise.SensorNoise.image_noise`).
    particles : int, default 256
        Particle count of ``"particle"``.
    seed : int, default 0
        Seed of the particle filter's generator.
    process_noise, lateral_process_noise : float, optional
        Turn-rate (rad·s^-1/2) and lateral (m·s^-1/2) noise densities of the filters (default:
        each filter's own).

    Returns
    -------
    BatchedEstimator
        An estimator of the :class:`~electrolocation.navigate.Estimator` protocol.

    Raises
    ------
    ParameterError
        For an unknown kind, ``"wfi"``, or a model-based kind without an image map.
    """
    kind = check_choice("kind", kind, ESTIMATOR_KINDS)
    if not isinstance(wfi, WfiEstimator):
        raise ParameterError("wfi", type(wfi).__name__, "must be an electrolocation.wfi.Estimator")
    speed = check_positive("speed", speed)
    sigma = check_nonnegative("measurement_noise", measurement_noise)
    options: dict[str, float] = {}
    if process_noise is not None:
        options["process_noise"] = check_nonnegative("process_noise", process_noise)
    if lateral_process_noise is not None:
        options["lateral_process_noise"] = check_nonnegative("lateral_process_noise",
                                                             lateral_process_noise)
    if kind == "wfi":
        raise ParameterError("kind", kind, "the static WFI estimator is "
                             "electrolocation.navigate.StaticEstimator(wfi), not built here")
    if kind == "wfi-kalman":
        return WfiKalman(wfi, speed, measurement_noise=sigma, **options)
    if image_map is None:
        raise ParameterError("image_map", None, f"the {kind!r} estimator needs the design "
                             "model's ImageMap")
    nonlinear = NonlinearEstimator(image_map, wfi, measurement_noise=sigma)
    if kind == "nonlinear":
        return nonlinear
    if kind == "ukf":
        return UnscentedKalman(nonlinear, speed, measurement_noise=sigma, **options)
    rng = np.random.default_rng(check_int_at_least("seed", seed, 0))
    return ParticleFilter(image_map, speed, rng=rng,
                          particles=check_int_at_least("particles", particles, 2),
                          initialiser=nonlinear, measurement_noise=sigma, **options)
