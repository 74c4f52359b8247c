"""Static output feedback and closed-loop analysis (§3.3)."""

from .feedback import (
    Gains,
    StaticFeedback,
    closed_loop,
    closed_loop_matrix,
    gains_from_poles,
    insulating_gains,
    plant,
    real_root_gains,
)

__all__ = [
    "Gains",
    "StaticFeedback",
    "closed_loop",
    "closed_loop_matrix",
    "gains_from_poles",
    "insulating_gains",
    "plant",
    "real_root_gains",
]
