"""Electrode models: where the current enters the water, for each sensor pose.

* ``"ring"`` — the Chapter-2 sensor: the source ``I`` at the centre, every receptor returning
  ``I/m`` (Eq. 2.1). Point electrodes in 3D (``2.5d`` mode). In a purely 2D (line-electrode)
  model its image vanishes like ``(R/d)^m`` (``docs/physics.md``), so ``2d`` mode refuses it;
* ``"monopole"`` — the source ``I`` at the centre with its return far away (what a 2D
  finite-element model with a grounded outer boundary does); the receptors only measure;
* ``"dipole"`` — ``+I`` at ``dipole_length/2`` ahead of the centre along the heading, ``−I`` as
  far behind; the receptors only measure.

In ``2d`` mode the currents are per unit length of line electrode (A/m).
"""

from __future__ import annotations

import numpy as np

from ..._validation import check_choice, check_positive
from ...errors import ParameterError
from ...geometry import Pose
from ...sensor import RingSensor

__all__ = ["ELECTRODE_MODELS", "check_electrodes", "electrode_set"]

#: Valid electrode models.
ELECTRODE_MODELS = ("ring", "monopole", "dipole")

_BLIND = (
    "the ring sensor is blind in a 2D (line-electrode) model: a central source with m equal "
    "returns on a ring has every multipole moment below order m equal to zero, so its image "
    "falls off like (R/d)^m (docs/physics.md); use dimension='2.5d' (3D point electrodes) or an "
    "electrode model with a net moment: electrodes='monopole' (source with remote return) or "
    "'dipole'"
)


def check_electrodes(electrodes: str, dimension: str) -> str:
    """Validate the electrode model for the dimension; refuse the blind 2D ring.

    Parameters
    ----------
    electrodes : {"ring", "monopole", "dipole"}
        The electrode model.
    dimension : {"2.5d", "2d"}
        The model's dimension (``"2d"`` refuses ``"ring"``).

    Returns
    -------
    str
        ``electrodes``, validated.

    Raises
    ------
    ParameterError
        For an unknown model, or ``"ring"`` in ``"2d"``.
    """
    check_choice("electrodes", electrodes, ELECTRODE_MODELS)
    if electrodes == "ring" and dimension == "2d":
        raise ParameterError("electrodes", electrodes, _BLIND)
    return electrodes


def electrode_set(
    sensor: RingSensor, poses: Pose, electrodes: str, dipole_length: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Electrode positions and currents for a flat batch of poses.

    Parameters
    ----------
    sensor : RingSensor
        The sensor (layout, current ``I`` and ring radius).
    poses : Pose, shape ``(P,)``
        Sensor poses (m, m, rad), flat.
    electrodes : {"ring", "monopole", "dipole"}
        The electrode model (see the module notes).
    dipole_length : float, optional
        Pole separation in metres for ``"dipole"`` (default: the ring radius).

    Returns
    -------
    positions : numpy.ndarray, shape ``(P, J, 2)``
        Metres.
    currents : numpy.ndarray, shape ``(J,)``
        Amperes (A/m for line electrodes).
    """
    check_choice("electrodes", electrodes, ELECTRODE_MODELS)
    if electrodes == "ring":
        return (np.ascontiguousarray(sensor.electrode_positions(poses)),
                np.ascontiguousarray(sensor.electrode_currents))
    centre = np.stack([poses.x, poses.y], axis=-1)[:, None, :]
    if electrodes == "monopole":
        return np.ascontiguousarray(centre), np.array([sensor.current])
    length = sensor.radius if dipole_length is None else check_positive(
        "dipole_length", dipole_length)
    if not length < 2 * sensor.radius:
        raise ParameterError("dipole_length", length,
                             f"must be shorter than the ring diameter {2 * sensor.radius:g} m")
    heading = np.stack([np.cos(poses.theta), np.sin(poses.theta)], axis=-1)[:, None, :]
    offsets = np.array([0.5, -0.5])[None, :, None] * length
    return (np.ascontiguousarray(centre + offsets * heading),
            np.array([sensor.current, -sensor.current]))
