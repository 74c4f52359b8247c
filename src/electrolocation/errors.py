"""The package's exception and warning hierarchy.

Every error raised on purpose by :mod:`electrolocation` derives from
:class:`ElectrolocationError`. The specific classes also derive from the built-in exception a
caller would expect (``ValueError`` for bad values, ``RuntimeError`` for failures at run time), so
``except ValueError`` keeps working for code that does not know this package.
"""

from __future__ import annotations

import signal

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
    "Interrupted",
    "LinkLostError",
    "OutputError",
    "ParameterError",
    "ProtocolError",
    "RelayError",
    "StabilityWarning",
    "StageAlarm",
    "StageError",
    "TargetNotReachedError",
    "UnknownNameError",
    "WorkspaceError",
    "interruption",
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


class OutputError(ParameterError):
    """An output location (``--out``) cannot be used: not a folder, not writable, not empty.

    Raised before any work is done, so that a long run never fails at its end for want of a
    place to write.

    Parameters
    ----------
    path : object
        The output path as given (``str`` or path-like).
    reason : str
        What is wrong with it (a sentence fragment, e.g. ``"is an existing file"``).
    parameter : str, default "--out"
        The option or argument that named the path.
    """

    def __init__(self, path: object, reason: str, parameter: str = "--out") -> None:
        self.path = path
        super().__init__(parameter, str(path), reason)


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


class Interrupted(KeyboardInterrupt):
    """The process was asked to stop by a signal (``SIGINT`` or ``SIGTERM``).

    Raised by the command line's signal handler (:class:`electrolocation.cli._signals.SignalGuard`)
    at a point where stopping is safe. It derives from :class:`KeyboardInterrupt`, so code that
    makes hardware safe on Ctrl-C does the same on ``SIGTERM``.

    Parameters
    ----------
    signum : int
        The signal number.
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        try:
            self.signal_name = signal.Signals(self.signum).name
        except ValueError:
            self.signal_name = f"signal {self.signum}"
        super().__init__(self.signal_name)

    @property
    def exit_status(self) -> int:
        """The shell's convention: ``128 + signum`` (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + self.signum


def interruption(error: BaseException | None) -> KeyboardInterrupt | None:
    """The interrupt behind ``error``, if it is one or was raised inside compiled code.

    A signal handler that raises while a compiled (numba) kernel runs surfaces as
    ``SystemError: CPUDispatcher(...) returned a result with an exception set`` whose
    ``__cause__`` (or ``__context__``) is the interrupt; this finds it.

    Parameters
    ----------
    error : BaseException or None
        The exception caught.

    Returns
    -------
    KeyboardInterrupt or None
        ``error`` itself when it is an interrupt, the interrupt a ``SystemError`` wraps, else
        None.
    """
    seen: set[int] = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return error
        if not isinstance(error, SystemError):
            return None
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return None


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
