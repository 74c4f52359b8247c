"""The device contracts of the rig: stages and DAQs (safe stop included)."""

from __future__ import annotations

import numpy as np

from ..errors import ElectrolocationError
from ..hardware.daq import Daq
from ..hardware.stage import Stage, StageState

__all__ = ["check_daq", "check_stage"]

_STATES = {StageState.IDLE, StageState.RUN, StageState.HOLD, StageState.ALARM,
           StageState.HOME}


def _refused(call, what: str) -> None:
    try:
        call()
    except ElectrolocationError:
        return
    except Exception as error:
        raise AssertionError(f"{what} raised {type(error).__name__}: {error} — expected an "
                             "electrolocation error") from error
    raise AssertionError(f"{what} was accepted; it must be refused before any motion")


def check_stage(stage: Stage, *, offset: tuple[float, float, float] = (0.01, 0.005, 0.1),
                feed: float = 0.05, position_tolerance: float = 1e-3,
                yaw_tolerance: float = 1e-2) -> None:
    """Assert the :class:`~electrolocation.hardware.stage.Stage` contract, ending stopped.

    Checked: ``position()`` is a finite ``(3,)`` array; ``state()`` is one of
    :class:`~electrolocation.hardware.stage.StageState`; ``describe()`` is a dict naming its
    ``driver``; a move by ``offset`` returns with the stage at the target within the
    tolerances; a non-finite target and a feed ≤ 0 are refused with the package's own error
    and do not move the stage; ``stop()`` (feed hold) leaves the stage not running, where it
    was; ``close()`` never raises, also twice.

    Parameters
    ----------
    stage : Stage
        The implementation under test, connected; it is moved, stopped and closed.
    offset : (float, float, float)
        The test move relative to where the stage is: m, m, rad.
    feed : float
        Feed of the test move, m/s.
    position_tolerance, yaw_tolerance : float
        Largest accepted distance (m) and yaw difference (rad) from the target.

    Raises
    ------
    AssertionError
        Naming the clause that failed.
    """
    for name in ("home", "move_to", "position", "stop", "state", "describe", "close"):
        if not callable(getattr(stage, name, None)):
            raise AssertionError(f"check_stage: the stage has no method {name}()")
    start = np.asarray(stage.position(), dtype=float)
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise AssertionError(f"position() must be a finite (3,) array, got {start!r}")
    if stage.state() not in _STATES:
        raise AssertionError(f"state() returned {stage.state()!r}, not a StageState name")
    info = stage.describe()
    if not isinstance(info, dict) or "driver" not in info:
        raise AssertionError(f"describe() must be a dict naming its 'driver', got {info!r}")
    target = start + np.asarray(offset, dtype=float)
    stage.move_to(*target, feed)
    reached = np.asarray(stage.position(), dtype=float)
    if (np.hypot(*(reached[:2] - target[:2])) > position_tolerance
            or abs(reached[2] - target[2]) > yaw_tolerance):
        raise AssertionError(f"after move_to({target.tolist()}) the stage reports "
                             f"{reached.tolist()}")
    _refused(lambda: stage.move_to(np.nan, target[1], target[2], feed), "move_to(NaN, …)")
    _refused(lambda: stage.move_to(*target, 0.0), "move_to(…, feed=0)")
    _refused(lambda: stage.move_to(*target, -feed), "move_to(…, feed<0)")
    after = np.asarray(stage.position(), dtype=float)
    np.testing.assert_allclose(after, reached, atol=position_tolerance,
                               err_msg="a refused move must not move the stage")
    stage.stop()
    state = stage.state()
    if state == StageState.RUN:
        raise AssertionError("after stop() (feed hold) the stage still reports Run")
    np.testing.assert_allclose(np.asarray(stage.position(), dtype=float), reached,
                               atol=position_tolerance,
                               err_msg="a feed hold of a stage at rest must not move it")
    for _ in range(2):
        try:
            stage.close()
        except Exception as error:
            raise AssertionError(f"close() raised {type(error).__name__}: {error}") from error


def check_daq(daq: Daq, *, readings: int = 2) -> None:
    """Assert the :class:`~electrolocation.hardware.daq.Daq` contract.

    Checked: ``settings`` is there; every ``acquire()`` returns a finite float array of shape
    ``(settings.channels, settings.samples)`` within the input range; readings differ only
    where they should (the same shape every time); ``describe()`` is a dict; ``close()``
    never raises, also twice.

    Parameters
    ----------
    daq : Daq
        The implementation under test, ready to acquire; it is closed at the end.
    readings : int
        Acquisitions made.

    Raises
    ------
    AssertionError
        Naming the clause that failed.
    """
    settings = getattr(daq, "settings", None)
    if settings is None:
        raise AssertionError("check_daq: the DAQ has no settings (AcquisitionSettings)")
    shape = (settings.channels, settings.samples)
    for _ in range(readings):
        samples = daq.acquire()
        if not isinstance(samples, np.ndarray) or samples.shape != shape:
            raise AssertionError(f"acquire() must return an array of shape {shape}, got "
                                 f"{getattr(samples, 'shape', type(samples).__name__)}")
        if samples.dtype.kind != "f" or not np.all(np.isfinite(samples)):
            raise AssertionError("acquire() must return finite floats (volts)")
        limit = settings.input_range * (1.0 + 1e-9)
        if np.max(np.abs(samples)) > limit:
            raise AssertionError(f"a sample exceeds the input range ±{settings.input_range} V")
    info = daq.describe()
    if not isinstance(info, dict):
        raise AssertionError(f"describe() must be a dict, got {info!r}")
    for _ in range(2):
        try:
            daq.close()
        except Exception as error:
            raise AssertionError(f"close() raised {type(error).__name__}: {error}") from error
