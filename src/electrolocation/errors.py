"""The package's exception and warning hierarchy.

Every error raised on purpose by :mod:`electrolocation` derives from
:class:`ElectrolocationError`. The specific classes also derive from the built-in exception a
caller would expect (``ValueError`` for bad values, ``RuntimeError`` for failures at run time), so
``except ValueError`` keeps working for code that does not know this package.
"""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "DesignError",
    "ElectrolocationError",
    "GeometryError",
    "ParameterError",
    "StabilityWarning",
    "UnknownNameError",
]


class ElectrolocationError(Exception):
    """Root of every exception raised on purpose by this package."""


class ParameterError(ElectrolocationError, ValueError):
    """A parameter has an invalid value.

    Parameters
    ----------
    parameter : str
        Name of the offending parameter, as the caller spelled it.
    value : object
        The offending value.
    reason : str
        What is wrong with it (a sentence fragment, e.g. ``"must be positive"``).
    """

    def __init__(self, parameter: str, value: object, reason: str) -> None:
        self.parameter = parameter
        self.value = value
        self.reason = reason
        super().__init__(f"{parameter}={_short_repr(value)}: {reason}")


class UnknownNameError(ParameterError):
    """A name (model, material, scenario, key …) is not one of the valid choices.

    The message suggests the closest valid name when there is one.
    """

    def __init__(
        self, parameter: str, value: object, choices: list[str], suggestion: str | None
    ) -> None:
        self.choices = list(choices)
        self.suggestion = suggestion
        hint = f"; did you mean {suggestion!r}?" if suggestion else ""
        reason = f"unknown name (valid: {', '.join(map(repr, self.choices))}){hint}"
        super().__init__(parameter, value, reason)


class GeometryError(ParameterError):
    """A pose or shape is incompatible with the environment (e.g. a receptor beyond a wall)."""


class DesignError(ElectrolocationError, ValueError):
    """An estimator or controller design cannot be carried out (e.g. rank-deficient C)."""


class ConfigError(ElectrolocationError, ValueError):
    """A configuration (scenario) file is malformed.

    Parameters
    ----------
    source : str
        The file (or ``"<override>"`` for command-line overrides).
    key : str
        Dotted key path of the offending entry (empty for whole-file problems).
    message : str
        What is wrong.
    """

    def __init__(self, source: str, key: str, message: str) -> None:
        self.source = source
        self.key = key
        where = f"{source}: {key}" if key else source
        super().__init__(f"{where}: {message}")


class StabilityWarning(UserWarning):
    """Gains or a design make the nominal closed loop unstable or marginal."""


def _short_repr(value: object, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."
