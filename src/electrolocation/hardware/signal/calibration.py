"""Processed readings, their quality flags, and the nominal calibration behind the image.

A :class:`Reading` holds the fit per channel, its :class:`Quality` flags and (with a
calibration) the image ``Φ = V_pert − V_nom`` against the nominal (obstacle-free)
:class:`Calibration` (§5.3, steps 3–5).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..._validation import as_finite_array, check_int_at_least
from ...errors import CalibrationError, ParameterError
from .sinefit import SineFit

__all__ = ["QUALITY_FLAGS", "Calibration", "Quality", "Reading"]

#: Names of the per-channel quality flags, in order.
QUALITY_FLAGS = ("clipped", "residual", "frequency")


@dataclass(frozen=True)
class Quality:
    """Per-channel quality flags of one reading (boolean arrays, shape ``(..., m)``).

    Parameters
    ----------
    clipped : ndarray of bool, shape ``(..., m)``
        The input reached the acquisition range's rails.
    residual : ndarray of bool, shape ``(..., m)``
        The sine fit's residual is too large for the noise expected.
    frequency : ndarray of bool, shape ``(..., m)``
        The fitted frequency is off the drive frequency.
    """

    clipped: np.ndarray
    residual: np.ndarray
    frequency: np.ndarray

    @property
    def any(self) -> bool:
        """Whether any flag is raised on any channel."""
        return bool(self.clipped.any() or self.residual.any() or self.frequency.any())

    def as_dict(self) -> dict[str, list[int]]:
        """``{flag: [flagged channel indices]}`` for a single reading ``(m,)`` (log format)."""
        return {
            name: [int(i) for i in np.flatnonzero(np.asarray(getattr(self, name)).reshape(-1))]
            for name in QUALITY_FLAGS
        }


@dataclass(frozen=True)
class Reading:
    """One processed reading: the fit per channel, its flags, and (with a calibration) Φ.

    Parameters
    ----------
    rms : ndarray, shape ``(..., m)``, V
        RMS of the zero-mean fitted sine per channel, ``V_pert`` (filter gain divided out when
        the chain compensates).
    fit : SineFit
        The underlying fit (amplitudes compensated like ``rms``).
    quality : Quality
        The reading's quality flags.
    image : ndarray, shape ``(..., m)``, V, or None
        ``Φ = V_pert − V_nom`` when processed with a calibration.
    """

    rms: np.ndarray
    fit: SineFit
    quality: Quality
    image: np.ndarray | None = None


@dataclass(frozen=True)
class Calibration:
    """Nominal (obstacle-free) receptor values ``V_nom`` and how they were obtained.

    Parameters
    ----------
    nominal : array_like, shape ``(m,)``, V
        Mean RMS per channel over the calibration readings.
    spread : array_like, shape ``(m,)``, V
        Standard deviation per channel over the readings (0 for a single reading).
    readings : int
        How many acquisitions were averaged.
    metadata : dict
        What the readings depend on (sample rate, samples, drive frequency, cut-off, fit,
        channels, device …) and where they come from (time, seed, notes); JSON-serialisable.
    """

    nominal: np.ndarray
    spread: np.ndarray
    readings: int
    metadata: dict = field(default_factory=dict)

    #: Metadata keys that must agree between a calibration and the chain that uses it.
    MATCHED = ("channels", "sample_rate", "samples", "drive_frequency", "cutoff", "fit",
               "compensate")

    def __post_init__(self) -> None:
        nominal = as_finite_array("nominal", self.nominal)
        spread = as_finite_array("spread", self.spread)
        if nominal.ndim != 1 or spread.shape != nominal.shape:
            raise ParameterError("nominal", nominal.shape, "nominal and spread must be (m,)")
        object.__setattr__(self, "nominal", nominal)
        object.__setattr__(self, "spread", spread)
        object.__setattr__(self, "readings", check_int_at_least("readings", self.readings, 1))

    @classmethod
    def from_readings(cls, rms: np.ndarray, metadata: dict | None = None) -> Calibration:
        """Average RMS values of several readings, shape ``(R, m)``.

        Parameters
        ----------
        rms : array_like, shape ``(R, m)``
            RMS per reading and channel, V.
        metadata : dict, optional
            What the readings depend on; ``channels`` is filled in if missing.

        Returns
        -------
        Calibration
            Mean and (``ddof=1``) standard deviation over the ``R`` readings.
        """
        values = as_finite_array("rms", rms)
        if values.ndim != 2:
            raise ParameterError("rms", values.shape, "must have shape (readings, m)")
        spread = values.std(axis=0, ddof=1) if values.shape[0] > 1 else np.zeros(values.shape[1])
        meta = dict(metadata or {})
        meta.setdefault("channels", values.shape[1])
        return cls(values.mean(axis=0), spread, values.shape[0], meta)

    @property
    def channels(self) -> int:
        """Number of channels ``m``."""
        return self.nominal.shape[0]

    def image(self, rms: np.ndarray) -> np.ndarray:
        """``Φ = V_pert − V_nom`` for RMS values of shape ``(..., m)``, V.

        Parameters
        ----------
        rms : array_like, shape ``(..., m)``
            Perturbed receptor RMS values ``V_pert``, V.

        Returns
        -------
        ndarray, shape ``(..., m)``
            The image, V.

        Raises
        ------
        CalibrationError
            If the number of channels differs from the calibration's.
        """
        rms = np.asarray(rms, dtype=float)
        if rms.shape[-1:] != (self.channels,):
            raise CalibrationError(
                f"the reading has {rms.shape[-1:]} channels but the calibration has "
                f"{self.channels}", device="daq",
                check="record a calibration with the rig's channel list (electrolocation rig "
                "calibrate)",
            )
        return rms - self.nominal

    def check_matches(self, expected: dict, source: str = "calibration") -> None:
        """Raise :class:`CalibrationError` if a :attr:`MATCHED` key disagrees with ``expected``.

        Keys missing on either side are not compared; numbers are compared to a relative
        tolerance of 1e-9.

        Parameters
        ----------
        expected : dict
            The settings of the chain that is to use the calibration.
        source : str, default "calibration"
            What the calibration is (a file name), for the error message.
        """
        wrong = []
        for key in self.MATCHED:
            if key in expected and key in self.metadata:
                have, want = self.metadata[key], expected[key]
                same = (math.isclose(float(have), float(want), rel_tol=1e-9)
                        if isinstance(want, (int, float)) and not isinstance(want, bool)
                        and isinstance(have, (int, float)) else have == want)
                if not same:
                    wrong.append(f"{key}: calibration {have!r}, rig {want!r}")
        if wrong:
            raise CalibrationError(
                f"{source} was recorded with other settings ({'; '.join(wrong)})",
                device="daq", check="re-record it with 'electrolocation rig calibrate' using "
                "the same rig configuration",
            )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form (see :meth:`from_dict`)."""
        return {
            "format": "electrolocation-calibration/1",
            "nominal": self.nominal.tolist(),
            "spread": self.spread.tolist(),
            "readings": self.readings,
            "metadata": self.metadata,
        }

    @classmethod
    def from_dict(cls, data: dict, source: str = "calibration") -> Calibration:
        """Validate the form written by :meth:`to_dict`.

        Parameters
        ----------
        data : dict
            The JSON-ready form.
        source : str, default "calibration"
            Where it came from, for error messages.

        Returns
        -------
        Calibration
            The calibration.
        """
        if not isinstance(data, dict) or data.get("format") != "electrolocation-calibration/1":
            raise CalibrationError(
                f"{source} is not an electrolocation calibration (format "
                f"{data.get('format') if isinstance(data, dict) else None!r})",
                check="give the file written by 'electrolocation rig calibrate'",
            )
        try:
            return cls(np.asarray(data["nominal"], dtype=float),
                       np.asarray(data["spread"], dtype=float), data["readings"],
                       dict(data.get("metadata", {})))
        except (KeyError, TypeError, ValueError) as error:
            raise CalibrationError(f"{source} is malformed: {error}",
                                   check="re-record it with 'electrolocation rig calibrate'"
                                   ) from None
