"""Forward models: electric images of environments.

The analytic models import in milliseconds; :class:`BemModel` (numerical, Chapter 4) is loaded
on first use so that analytic-only work does not pay for the solver's imports.
"""

from .analytic import Arena, Tunnel, Wall, make_model
from .base import FieldModel

__all__ = ["Arena", "BemModel", "FieldModel", "Tunnel", "Wall", "make_model"]


def __getattr__(name: str):
    if name == "BemModel":
        from .bem import BemModel

        return BemModel
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
