"""Validation helpers used where input enters the package (constructors, files, CLI).

Each helper names the parameter it checks in the error it raises.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable

import numpy as np

from .errors import ParameterError, UnknownNameError

__all__ = [
    "as_finite_array",
    "check_choice",
    "check_int_at_least",
    "check_nonnegative",
    "check_positive",
    "check_real",
    "closest",
]


def closest(name: str, choices: Iterable[str]) -> str | None:
    """Return the valid name closest to ``name`` (or ``None`` if nothing is close).

    Parameters
    ----------
    name : str
        The name given.
    choices : iterable of str
        The valid names.

    Returns
    -------
    str or None
        The closest valid name (``difflib`` ratio ≥ 0.5), else None.
    """
    matches = difflib.get_close_matches(str(name), list(choices), n=1, cutoff=0.5)
    return matches[0] if matches else None


def check_choice(parameter: str, value: str, choices: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``choices``; else raise with the closest suggestion.

    Parameters
    ----------
    parameter : str
        The parameter's name, for the error.
    value : str
        The value given.
    choices : iterable of str
        The valid values.

    Returns
    -------
    str
        ``value``.

    Raises
    ------
    UnknownNameError
        If ``value`` is not one of ``choices``.
    """
    options = list(choices)
    if value not in options:
        raise UnknownNameError(parameter, value, options, closest(value, options))
    return value


def _as_real_scalar(parameter: str, value: object) -> float:
    if isinstance(value, bool):
        raise ParameterError(parameter, value, "must be a real number, not a boolean")
    try:
        number = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ParameterError(parameter, value, "must be a real number") from None
    if not math.isfinite(number):
        raise ParameterError(parameter, value, "must be finite")
    return number


def check_real(parameter: str, value: object) -> float:
    """Return ``value`` as a float, requiring a finite real number.

    Parameters
    ----------
    parameter : str
        The parameter's name, for the error.
    value : object
        The value given (booleans are refused).

    Returns
    -------
    float
        The value.

    Raises
    ------
    ParameterError
        If ``value`` is not a finite real number.
    """
    return _as_real_scalar(parameter, value)


def check_positive(parameter: str, value: object) -> float:
    """Return ``value`` as a float, requiring a finite number > 0.

    Parameters
    ----------
    parameter : str
        The parameter's name, for the error.
    value : object
        The value given.

    Returns
    -------
    float
        The value.

    Raises
    ------
    ParameterError
        If ``value`` is not a finite number > 0.
    """
    number = _as_real_scalar(parameter, value)
    if number <= 0.0:
        raise ParameterError(parameter, value, "must be positive")
    return number


def check_nonnegative(parameter: str, value: object) -> float:
    """Return ``value`` as a float, requiring a finite number >= 0.

    Parameters
    ----------
    parameter : str
        The parameter's name, for the error.
    value : object
        The value given.

    Returns
    -------
    float
        The value.

    Raises
    ------
    ParameterError
        If ``value`` is not a finite number >= 0.
    """
    number = _as_real_scalar(parameter, value)
    if number < 0.0:
        raise ParameterError(parameter, value, "must be non-negative")
    return number


def check_int_at_least(parameter: str, value: object, minimum: int) -> int:
    """Return ``value`` as an int, requiring an integer >= ``minimum``.

    Parameters
    ----------
    parameter : str
        The parameter's name, for the error.
    value : object
        The value given (a Python or NumPy integer; booleans are refused).
    minimum : int
        The smallest allowed value.

    Returns
    -------
    int
        The value.

    Raises
    ------
    ParameterError
        If ``value`` is not an integer >= ``minimum``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(parameter, value, "must be an integer")
    if value < minimum:
        raise ParameterError(parameter, value, f"must be at least {minimum}")
    return int(value)


def as_finite_array(parameter: str, value: object, *, last_dim: int | None = None) -> np.ndarray:
    """Convert to a float array, requiring finite entries (and optionally a trailing size).

    Parameters
    ----------
    parameter : str
        The parameter's name, for the error.
    value : array_like
        The value given.
    last_dim : int, optional
        Required size of the last axis.

    Returns
    -------
    ndarray
        The values as floats.

    Raises
    ------
    ParameterError
        If ``value`` is not numeric, has the wrong trailing size, or has a non-finite entry.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(parameter, value, "must be an array of real numbers") from None
    if last_dim is not None and (array.ndim == 0 or array.shape[-1] != last_dim):
        raise ParameterError(
            parameter, value, f"must have trailing dimension {last_dim}, got shape {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[0]
        raise ParameterError(
            parameter, value, f"must be finite (entry {tuple(int(i) for i in bad)} is not)"
        )
    return array
