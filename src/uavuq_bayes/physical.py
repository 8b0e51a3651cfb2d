"""Physics parameters checked at the edge: the one bad-input line for an impossible value.

``physics/`` knows nothing of files or of the package's errors: each parameter module says
what is impossible in its parameters (``problems(params) -> list[str]``). :func:`check` is where
a parameter set read from a file or a posterior becomes an
:class:`~uavuq_bayes.errors.InputError` naming its source.
"""

from __future__ import annotations

from typing import TypeVar

from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import battery, esc, motor, propeller

P = TypeVar("P")

_PROBLEMS = {
    battery.BatteryParams: battery.problems,
    esc.ESCParams: esc.problems,
    motor.MotorParams: motor.problems,
    propeller.PropellerParams: propeller.problems,
}


def check(params: P, source: str = "parameters") -> P:
    """``params`` unchanged, or :class:`InputError` naming ``source`` and the first problem."""
    found = _PROBLEMS[type(params)](params)
    if found:
        raise InputError(f"{source}: {found[0]}")
    return params
