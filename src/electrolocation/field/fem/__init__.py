"""Independent finite-element reference for the 2D modal problems (optional extra ``fem``).

Needs ``scikit-fem`` and ``triangle`` (``pip install 'electrolocation[fem]'``). Used to
cross-validate :mod:`electrolocation.field.bem` and as the baseline of ``benchmarks/bench_bem.py``.
"""

from .mesh import FemBody, FemMesh, mesh_scene
from .solve import FemReference, incident_fields

__all__ = ["FemBody", "FemMesh", "FemReference", "incident_fields", "mesh_scene"]
