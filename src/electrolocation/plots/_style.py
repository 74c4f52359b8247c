"""Shared plotting helpers."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["CONDUCTOR_COLOUR", "INSULATOR_COLOUR", "new_figure", "save"]

#: Colours of the dissertation's figures: conductive grey, insulating brown.
CONDUCTOR_COLOUR = "0.55"
INSULATOR_COLOUR = "#8b5a2b"


def new_figure(width: float = 10.0, height: float = 4.0) -> Figure:
    """A figure with constrained layout, not attached to pyplot.

    Parameters
    ----------
    width, height : float, default 10, 4
        Size, inches.

    Returns
    -------
    Figure
        The figure.
    """
    return Figure(figsize=(width, height), layout="constrained")


def save(figure: Figure, path: Path, dpi: int = 130) -> Path:
    """Save ``figure`` as PNG to ``path`` (parents created) and return the path.

    Parameters
    ----------
    figure : Figure
        The figure.
    path : Path
        The file to write.
    dpi : int, default 130
        Resolution, dots per inch.

    Returns
    -------
    Path
        ``path``.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=dpi)
    return path
