"""Boundary-element forward model of the quasistatic transmission problem (Chapter 4).

User API: :class:`BemModel` (the :class:`~electrolocation.field.base.FieldModel` interface).
Core: :mod:`.panels` (boundary discretisation), :mod:`.quadrature` (wavenumber rules),
:mod:`.system` (assembly and factorisation per wavenumber), :mod:`.electrodes`, and the
compiled kernels :mod:`._kernels`, :mod:`._bessel`. Exact 2D solutions used for validation are
in :mod:`.exact`.
"""

from .electrodes import ELECTRODE_MODELS
from .model import DIMENSIONS, RESOLUTION, BemModel, in_phase
from .panels import Body, Panels, discretise
from .quadrature import ModalRule, cosine_transform_rule, depth_rule, planar_rule

__all__ = [
    "DIMENSIONS",
    "ELECTRODE_MODELS",
    "RESOLUTION",
    "BemModel",
    "Body",
    "ModalRule",
    "Panels",
    "cosine_transform_rule",
    "depth_rule",
    "discretise",
    "in_phase",
    "planar_rule",
]
