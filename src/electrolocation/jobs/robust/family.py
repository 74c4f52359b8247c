"""C(a): the linearisation matrix of the WFI outputs as a function of the tunnel half-width.

Two sources, both with ``matrix(half_width) -> (n, 2)`` and ``matrices(half_widths)``:

* :class:`DesignedC` — Algorithm 1 (:func:`electrolocation.wfi.design`) run at the centre of a
  tunnel of each half-width, with any field model (the analytic :class:`~electrolocation.field.
  Tunnel` by default). Rows ``a0, a1, b1, …, bn``; columns y (V·rad/m) and θ (V).
* :class:`ThesisC` — the dissertation's parametrised C of Eq. 3.13 (the fits of Eq. 3.11 with
  the coefficients raised by the 20 % allowance of Eq. 3.12), evaluated with ``a`` in metres as
  printed. Rows ``b1 … b4`` only: the text drops the ``a_n`` harmonics as negligible. The
  text does not state the units of its C (nor of ``a`` in its fits), so only the exponents and
  the ratios between elements of one column are meaningful here.

Also :func:`significant_elements` (which elements a robustness analysis perturbs) and the
reference values of Eq. 3.11 and Eq. 3.13.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..._validation import as_finite_array, check_positive
from ...errors import ParameterError
from ...field.analytic import Tunnel
from ...field.base import FieldModel
from ...sensor import RingSensor
from ...wfi import STATE_NAMES, design

__all__ = [
    "EQ_3_11",
    "EQ_3_13",
    "THESIS_GAINS",
    "THESIS_SPEED",
    "CSource",
    "DesignedC",
    "Element",
    "ThesisC",
    "check_half_widths",
    "significant_elements",
]

#: Eq. 3.11 — the fitted power laws: (row, state) → (coefficient, exponent), a as in the text.
EQ_3_11: dict[tuple[str, str], tuple[float, float]] = {
    ("b1", "y"): (3.66e-3, -5.14),
    ("b2", "theta"): (3.49e-5, -5.16),
    ("b3", "y"): (-4.33e-6, -6.96),
    ("b4", "theta"): (-2.83e-8, -7.22),
}

#: Eq. 3.13 — the same with each coefficient multiplied by (1 + 0.2 δ_n) (Eq. 3.12).
EQ_3_13: dict[tuple[str, str], tuple[float, float]] = {
    ("b1", "y"): (4.03e-3, -5.14),
    ("b2", "theta"): (3.493e-5, -5.16),
    ("b3", "y"): (-4.34e-6, -6.96),
    ("b4", "theta"): (-2.83e-8, -7.22),
}

#: §3.5.1 — K_y = −20, K_θ = −40 (chosen in inches and in/s; used here as SI numbers).
THESIS_GAINS = (-20.0, -40.0)

#: §3.5.1 — 6 in/s in m/s.
THESIS_SPEED = 0.1524


@dataclass(frozen=True)
class Element:
    """One element ``C[row, column]`` of C.

    Parameters
    ----------
    row : int
        Row index (harmonic).
    column : int
        0 for y, 1 for θ.
    row_name : str
        Harmonic name (``"b1"`` …).
    """

    row: int
    column: int
    row_name: str

    @property
    def state(self) -> str:
        """``"y"`` or ``"theta"``."""
        return STATE_NAMES[self.column]

    @property
    def label(self) -> str:
        """``"b1/y"`` etc."""
        return f"{self.row_name}/{self.state}"


class CSource:
    """Interface: ``row_names``, ``matrix(half_width) -> (n, 2)``, ``minimum_half_width``."""

    row_names: tuple[str, ...]
    description: str

    @property
    def minimum_half_width(self) -> float:
        """Half-widths must exceed this (m)."""
        return 0.0

    def matrix(self, half_width: float) -> np.ndarray:  # pragma: no cover - interface
        """C at one half-width, shape ``(n, 2)``.

        Parameters
        ----------
        half_width : float
            Tunnel half-width ``a``, m.

        Returns
        -------
        ndarray, shape ``(n, 2)``
            C; rows :attr:`row_names`, columns y and θ.
        """
        raise NotImplementedError

    def matrices(self, half_widths: np.ndarray) -> np.ndarray:
        """C at each half-width, shape ``(N, n, 2)``.

        Parameters
        ----------
        half_widths : array_like, shape ``(N,)``
            Tunnel half-widths, m (each above :attr:`minimum_half_width`).

        Returns
        -------
        ndarray, shape ``(N, n, 2)``
            C at each half-width.
        """
        widths = check_half_widths(half_widths, self.minimum_half_width)
        return np.stack([self.matrix(a) for a in widths])


def check_half_widths(half_widths: object, minimum: float = 0.0,
                      parameter: str = "half_widths") -> np.ndarray:
    """Validate half-widths (m): finite, positive and above ``minimum``; returns ``(N,)``.

    Parameters
    ----------
    half_widths : array_like, scalar or shape ``(N,)``
        Half-widths, m.
    minimum : float, default 0
        Each half-width must exceed it, m (the sensor's ring radius).
    parameter : str, default "half_widths"
        The parameter's name, for error messages.

    Returns
    -------
    ndarray, shape ``(N,)``
        The half-widths as floats.

    Raises
    ------
    ParameterError
        If a half-width is not finite, not positive or not above ``minimum``, or the array
        is not one-dimensional.
    """
    widths = np.atleast_1d(as_finite_array(parameter, half_widths)).astype(float)
    if widths.ndim != 1:
        raise ParameterError(parameter, widths.tolist(), "must be one-dimensional")
    for a in widths:
        if a <= 0.0:
            raise ParameterError(parameter, float(a), "half-widths must be positive (m)")
        if a <= minimum:
            raise ParameterError(
                parameter, float(a), f"half-width {a:g} m leaves no room for the sensor (ring "
                f"radius {minimum:g} m): it must exceed the radius",
            )
    return widths


def _default_tunnel(half_width: float) -> FieldModel:
    """The analytic conducting tunnel of ``half_width``, summed to ``rtol=1e-9``.

    Parameters
    ----------
    half_width : float
        Tunnel half-width, m.

    Returns
    -------
    FieldModel
        The :class:`~electrolocation.field.Tunnel`.
    """
    return Tunnel(half_width, rtol=1e-9)


@dataclass(frozen=True)
class DesignedC(CSource):
    """C of Algorithm 1 at the centre of a tunnel of each half-width.

    Parameters
    ----------
    sensor : RingSensor
        The sensor the design is made for (default: :class:`RingSensor`'s defaults).
    harmonics : int, default 4
        Highest Fourier order of the design.
    model_factory : callable, optional
        ``half_width (m) -> FieldModel`` of a tunnel centred on ``y = 0`` along ``x``; default:
        the analytic conducting :class:`~electrolocation.field.Tunnel` summed to ``rtol=1e-9``.
    """

    sensor: RingSensor = field(default_factory=RingSensor)
    harmonics: int = 4
    model_factory: Callable[[float], FieldModel] = _default_tunnel

    def __post_init__(self) -> None:
        if not isinstance(self.sensor, RingSensor):
            raise ParameterError("sensor", self.sensor, "must be a RingSensor")

    @property
    def row_names(self) -> tuple[str, ...]:  # type: ignore[override]
        """``("a0", "a1", "b1", …, "bn")``."""
        names = ["a0"]
        for order in range(1, self.harmonics + 1):
            names += [f"a{order}", f"b{order}"]
        return tuple(names)

    @property
    def description(self) -> str:  # type: ignore[override]
        """One line saying what the source is."""
        return (f"Algorithm 1 at the tunnel centre, {self.sensor.receptors} receptors, "
                f"R = {self.sensor.radius:g} m, {self.harmonics} harmonics")

    @property
    def minimum_half_width(self) -> float:
        """The sensor's ring radius, m: a narrower tunnel leaves no room for it."""
        return self.sensor.radius

    def matrix(self, half_width: float) -> np.ndarray:
        """C (rows ``a0 … bn``, columns y in V·rad/m and θ in V) at ``half_width`` (m).

        Parameters
        ----------
        half_width : float
            Tunnel half-width, m (above the ring radius).

        Returns
        -------
        ndarray, shape ``(2 harmonics + 1, 2)``
            C of the design at the tunnel centre, pose ``(0, 0, 0)``.
        """
        (a,) = check_half_widths([half_width], self.minimum_half_width, "half_width")
        return design(self.model_factory(float(a)), self.sensor, (0.0, 0.0, 0.0),
                      harmonics=self.harmonics).C


@dataclass(frozen=True)
class ThesisC(CSource):
    """The dissertation's C(a) of Eq. 3.13 (or Eq. 3.11), ``a`` in metres.

    Parameters
    ----------
    equation : {"3.13", "3.11"}
        Which set of coefficients.
    """

    equation: str = "3.13"

    def __post_init__(self) -> None:
        if self.equation not in ("3.13", "3.11"):
            raise ParameterError("equation", self.equation, "must be '3.13' or '3.11'")

    @property
    def row_names(self) -> tuple[str, ...]:  # type: ignore[override]
        """``("b1", "b2", "b3", "b4")``."""
        return ("b1", "b2", "b3", "b4")

    @property
    def description(self) -> str:  # type: ignore[override]
        """One line saying what the source is."""
        return f"dissertation Eq. {self.equation}, a in metres, rows b1..b4"

    @property
    def laws(self) -> dict[tuple[str, str], tuple[float, float]]:
        """(row, state) → (coefficient, exponent)."""
        return EQ_3_13 if self.equation == "3.13" else EQ_3_11

    def matrix(self, half_width: float) -> np.ndarray:
        """C at ``half_width`` (m), shape ``(4, 2)``, in the text's (unstated) units.

        Parameters
        ----------
        half_width : float
            Tunnel half-width ``a``, m (> 0).

        Returns
        -------
        ndarray, shape ``(4, 2)``
            ``coefficient · a**exponent`` per element of :attr:`laws`; zero elsewhere.
        """
        a = check_positive("half_width", half_width)
        c = np.zeros((4, 2))
        for (row, state), (coefficient, exponent) in self.laws.items():
            c[self.row_names.index(row), STATE_NAMES.index(state)] = coefficient * a**exponent
        return c


def significant_elements(
    matrices: np.ndarray, row_names: tuple[str, ...], threshold: float = 1e-6
) -> tuple[Element, ...]:
    """Elements of C that are not negligible at any of the given widths.

    An element is kept when its largest magnitude over the widths is at least ``threshold``
    times the largest magnitude in its column (columns have different units).

    Parameters
    ----------
    matrices : ndarray, shape ``(N, n, 2)``
        C at each of ``N`` half-widths.
    row_names : tuple of str, length ``n``
        Names of the rows.
    threshold : float, default 1e-6
        Smallest kept magnitude, relative to the column's largest.

    Returns
    -------
    tuple of Element
        The kept elements, row by row.
    """
    matrices = np.asarray(matrices, dtype=float)
    threshold = check_positive("threshold", threshold)
    peak = np.max(np.abs(matrices), axis=0)  # (n, 2)
    column = np.max(peak, axis=0)
    keep = peak >= threshold * column[None, :]
    return tuple(
        Element(int(i), int(j), row_names[i]) for i, j in zip(*np.nonzero(keep), strict=True)
    )
