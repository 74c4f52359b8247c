"""Helpers shared by the mixed-materials studies (:mod:`electrolocation.jobs.studies.mixed`).

The medium and source frequency of every scene, the conducting-tunnel design of the estimator
used unchanged on the mixed environments, material look-up, and progress reporting. Private to
:mod:`electrolocation.jobs.studies`: the public names are re-exported by
:mod:`~electrolocation.jobs.studies.mixed`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

from ..._validation import check_choice, check_positive
from ...errors import ParameterError
from ...field.analytic import Tunnel
from ...materials import PRESETS, Material
from ...sensor import RingSensor
from ...wfi import Estimator, design

__all__ = [
    "FREQUENCY",
    "WATER",
    "Progress",
    "conducting_design_estimator",
    "preset_material",
    "progress_reporter",
]

#: Source frequency of every scene of the study (Hz): DC, so that contrasts are real.
FREQUENCY = 0.0
#: The water of every scene of the study.
WATER = PRESETS["water"]

Progress = Callable[[str], None]


def progress_reporter(progress: bool | Progress | None) -> Progress:
    """The reporting callable for a ``progress`` argument.

    ``True`` prints each line to stderr with the time since this call; ``None`` or ``False``
    discards the lines; a callable is returned as is.

    Parameters
    ----------
    progress : bool or callable or None
        The argument as given.

    Returns
    -------
    callable
        Takes one line of text.

    Raises
    ------
    ParameterError
        If ``progress`` is neither a bool, None nor a callable.
    """
    if progress is True:
        start = time.perf_counter()

        def report(message: str) -> None:
            print(f"[{time.perf_counter() - start:6.1f} s] {message}", file=sys.stderr, flush=True)

        return report
    if progress is None or progress is False:
        return lambda message: None
    if not callable(progress):
        raise ParameterError("progress", progress, "must be a bool or a callable taking a str")
    return progress



def conducting_design_estimator(sensor: RingSensor, half_width: float) -> Estimator:
    """The §3.6.2 estimator designed on the analytic conducting tunnel of ``half_width``.

    The absolute-image strategy (``sin γ`` / ``sin 4γ``) designed at the tunnel's centre, as the
    text did for mixed tunnels.

    Parameters
    ----------
    sensor : RingSensor
        The sensor.
    half_width : float
        Half-width of the conducting tunnel, m.

    Returns
    -------
    Estimator
        The ``"mixed"`` estimator of the design.
    """
    tunnel = Tunnel(half_width=check_positive("half_width", half_width), medium=WATER)
    return design(tunnel, sensor, rectify=True).estimator("mixed")


def preset_material(parameter: str, item: str | Material) -> Material:
    """``item`` itself if a :class:`Material`, else the preset of that name.

    Parameters
    ----------
    parameter : str
        The argument's name, for the error on an unknown name.
    item : str or Material
        A :data:`~electrolocation.materials.PRESETS` name or a material.

    Returns
    -------
    Material
        The material.
    """
    if isinstance(item, Material):
        return item
    return PRESETS[check_choice(parameter, str(item), PRESETS)]

