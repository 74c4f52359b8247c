"""The package's exception and warning hierarchy.

Every error raised on purpose by :mod:`electrolocation` derives from
:class:`ElectrolocationError`. The specific classes also derive from the built-in exception a
caller would expect (``ValueError`` for bad values, ``RuntimeError`` for failures at run time), so
``except ValueError`` keeps working for code that does not know this package.
"""

from __future__ import annotations

__all__ = [
    "AccuracyWarning",
    "CalibrationError",
    "ConfigError",
    "DaqError",
    "DaqTimeoutError",
    "DesignError",
    "DeviceTimeoutError",
    "DriverMissingError",
    "ElectrolocationError",
    "GeometryError",
    "HardwareError",
    "LinkLostError",
    "ParameterError",
    "ProtocolError",
    "RelayError",
    "StabilityWarning",
    "StageAlarm",
    "StageError",
    "TargetNotReachedError",
    "UnknownNameError",
    "WorkspaceError",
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


# --- hardware (the tank rig, Chapter 5) -------------------------------------------------------


class HardwareError(ElectrolocationError, RuntimeError):
    """A device failed, refused, or answered something unexpected.

    Parameters
    ----------
    message : str
        What happened.
    device : str
        Which device (``"daq"``, ``"stage"``, ``"relay"`` …); empty when not one device.
    check : str
        What the operator should check (a sentence), shown with the message.
    """

    #: Short name of the fault kind, used in run logs and state files.
    kind = "hardware"

    def __init__(self, message: str, *, device: str = "", check: str = "") -> None:
        self.device = device
        self.check = check
        self.message = message
        super().__init__(message)


class DriverMissingError(HardwareError):
    """A hardware driver (Python package or vendor runtime) is not installed.

    The message names what to install (``check`` is appended to it).
    """

    kind = "driver-missing"

    def __init__(self, message: str, *, device: str = "", check: str = "") -> None:
        super().__init__(f"{message}; {check}" if check else message, device=device,
                         check=check)


class DeviceTimeoutError(HardwareError):
    """A device call did not return within its watchdog deadline."""

    kind = "device-timeout"


class DaqError(HardwareError):
    """The data-acquisition board reported an error."""

    kind = "daq-error"


class DaqTimeoutError(DaqError, DeviceTimeoutError):
    """The DAQ did not deliver the requested samples in time."""

    kind = "daq-timeout"


class LinkLostError(HardwareError):
    """A serial link dropped (port closed, cable pulled, peer silent)."""

    kind = "link-lost"


class ProtocolError(HardwareError):
    """A device replied with something that does not parse as its protocol."""

    kind = "protocol"


class StageError(HardwareError):
    """The motion controller rejected a command (GRBL ``error:N``).

    ``code`` is the controller's error code (or ``None``).
    """

    kind = "stage-error"

    def __init__(self, message: str, *, code: int | None = None, device: str = "stage",
                 check: str = "") -> None:
        self.code = code
        super().__init__(message, device=device, check=check)


class StageAlarm(StageError):
    """The motion controller raised an alarm (GRBL ``ALARM:N``); motion is halted."""

    kind = "stage-alarm"


class TargetNotReachedError(HardwareError):
    """The stage stopped away from the commanded target."""

    kind = "target-not-reached"


class WorkspaceError(HardwareError):
    """A move outside the configured workspace was refused before it was sent."""

    kind = "workspace"


class RelayError(HardwareError):
    """The motor relay did not acknowledge a command."""

    kind = "relay-error"


class CalibrationError(HardwareError):
    """A nominal calibration is missing, unreadable, or does not match the rig."""

    kind = "calibration"


class AccuracyWarning(UserWarning):
    """A numerical model is used where its stated accuracy does not hold.

    For example a receptor closer to an obstacle than the boundary-element panel size, or than
    the distance the wavenumber quadrature was designed for. The message gives the numbers.
    """
