"""Forward models: electric images of environments."""

from .analytic import Arena, Tunnel, Wall, make_model
from .base import FieldModel

__all__ = ["Arena", "FieldModel", "Tunnel", "Wall", "make_model"]
