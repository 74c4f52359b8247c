"""Checker suites: one call tests an implementation against its protocol's shared contract.

As Gymnasium checks every environment with one function, each checker here takes the
implementation as its only required argument and raises :class:`AssertionError` naming the
broken clause::

    from electrolocation.testing import check_field_model
    check_field_model(MyModel())

* :func:`check_field_model` — :class:`~electrolocation.field.FieldModel`;
* :func:`check_estimator`, :func:`check_controller` — the navigation protocols;
* :func:`check_stage`, :func:`check_daq` — the rig's devices (safe stop included).

The package's own tests run them over every implementation; a new implementation is tested to
the contract by one call in its tests.
"""

from .devices import check_daq, check_stage
from .field import check_field_model
from .navigation import check_controller, check_estimator

__all__ = [
    "check_controller",
    "check_daq",
    "check_estimator",
    "check_field_model",
    "check_stage",
]
