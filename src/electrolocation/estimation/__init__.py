"""State estimators behind the :class:`~electrolocation.navigate.Estimator` protocol.

* ``"wfi"`` — :class:`~electrolocation.navigate.StaticEstimator` (today's static WFI);
* ``"wfi-kalman"`` — :class:`WfiKalman`: WFI, then a Kalman filter on the linearised unicycle;
* ``"nonlinear"`` — :class:`NonlinearEstimator`: least squares on the model's image map;
* ``"ukf"`` — :class:`UnscentedKalman`: unscented Kalman filter, image map as measurement;
* ``"particle"`` — :class:`ParticleFilter`: bootstrap particle filter, systematic resampling;
* ``"ukf"`` with ``scale = true`` — :class:`ScaledUnscentedKalman`: the tunnel's half-width
  as a third state (:func:`scaled_ukf`, :class:`ScaledImageMap`);
* ``"gap"`` — :class:`GapEstimator`: the free heading in clutter from the ring's rectified
  nearness profile and the integrated commands (``docs/navigation.md``).

The model-based ones share one :class:`ImageMap` (the design model tabulated about the
operating point). ``docs/estimation.md`` compares them.
"""

from .factory import ESTIMATOR_KINDS, make_estimator
from .gap import GapEstimator
from .kalman import WfiKalman
from .model import ImageMap, relative_step
from .nonlinear import NonlinearEstimator, least_squares_states
from .particle import ParticleFilter, systematic_resample
from .scaled import ScaledImageMap, ScaledUnscentedKalman, scaled_ukf
from .ukf import UnscentedKalman

__all__ = [
    "ESTIMATOR_KINDS",
    "GapEstimator",
    "ImageMap",
    "NonlinearEstimator",
    "ParticleFilter",
    "ScaledImageMap",
    "ScaledUnscentedKalman",
    "UnscentedKalman",
    "WfiKalman",
    "least_squares_states",
    "make_estimator",
    "relative_step",
    "scaled_ukf",
    "systematic_resample",
]
