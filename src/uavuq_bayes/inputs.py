"""Operational inputs: the electrical load a battery is asked to supply (the paper's input space).

A load is an equinox Module with ``current(t, v)`` giving the applied current (A, positive on
discharge) at time ``t`` (s) and terminal voltage ``v`` (V). A power demand ``P`` (W) becomes
``i = P / v``; since the battery's terminal voltage is a function of its state alone (the
lagged voltages are states, Appendix A), this is an explicit and exact solution of ``P = v i``,
evaluated at every solver stage rather than lagged by one step.

Loads draw from the cell; they do not charge it. A negative current and a negative power are
both refused: the model has no charger (no constant-voltage phase that stops at full charge, no
limit on the charges above their full-cell values), so a charging load would run the cell past
full without complaint. The cell-dependent upper limits (what a cell can deliver at all) are
:func:`uavuq_bayes.solve.load_limits`; :func:`limit_violation` finds the first value above them.

Piecewise loads hold each value until the next breakpoint (zero-order hold, as a flight
controller's set-point schedule does); their breakpoints are handed to the step-size controller
so the integrator steps onto each jump instead of smearing it.
"""

from __future__ import annotations

import math
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd

from uavuq_bayes.errors import InputError

KINDS = ("current", "power")


class ConstantCurrent(eqx.Module):
    """A constant applied current (A)."""

    value: float

    def current(self, t, v):
        return jnp.asarray(self.value, dtype=jnp.float64) + 0.0 * v

    @property
    def jump_times(self):
        return None


class ConstantPower(eqx.Module):
    """A constant power demand (W); the current is ``P / v``."""

    value: float

    def current(self, t, v):
        return self.value / v

    @property
    def jump_times(self):
        return None


class Piecewise(eqx.Module):
    """A piecewise-constant current (A) or power (W) schedule.

    ``values[k]`` holds on ``[times[k], times[k+1])``; before ``times[0]`` the first value
    holds, after the last breakpoint the last value.
    """

    times: jax.Array
    values: jax.Array
    kind: str = eqx.field(static=True, default="current")

    def __check_init__(self):
        if self.kind not in KINDS:
            raise InputError(f"load kind must be one of {KINDS}, got {self.kind!r}")

    def value_at(self, t):
        k = jnp.clip(jnp.searchsorted(self.times, t, side="right") - 1, 0, self.times.shape[0] - 1)
        return self.values[k]

    def current(self, t, v):
        value = self.value_at(t)
        return value / v if self.kind == "power" else value + 0.0 * v

    @property
    def jump_times(self):
        return self.times[1:]


Load = ConstantCurrent | ConstantPower | Piecewise


def piecewise(times, values, kind: str = "current", source: str = "load schedule") -> Piecewise:
    """Build a validated :class:`Piecewise` load from breakpoint times (s) and values."""
    times = np.asarray(times, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if times.ndim != 1 or times.shape != values.shape or times.size == 0:
        raise InputError(f"{source}: times and values must be two 1-D sequences of equal length")
    for name, arr in (("time", times), ("value", values)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise InputError(f"{source}: row {bad[0] + 1}: {name} is not a finite number")
    back = np.flatnonzero(np.diff(times) <= 0)
    if back.size:
        raise InputError(
            f"{source}: row {back[0] + 2}: time {times[back[0] + 1]:g} s does not increase "
            f"(previous {times[back[0]]:g} s)"
        )
    negative = np.flatnonzero(values < 0)
    if negative.size:
        raise InputError(
            f"{source}: row {negative[0] + 1}: {kind} {values[negative[0]]:g} is negative; "
            "loads must be non-negative (the model has no charger)"
        )
    return Piecewise(jnp.asarray(times), jnp.asarray(values), kind)


def read_profile(path: str | Path) -> Piecewise:
    """Read a CSV load profile with columns ``time_s`` and ``current_a`` or ``power_w``."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: load profile not found")
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: not a readable CSV ({err})") from None
    if "time_s" not in frame.columns:
        raise InputError(f"{path}: missing column 'time_s'")
    kinds = [k for k, col in (("current", "current_a"), ("power", "power_w")) if col in frame]
    if len(kinds) != 1:
        raise InputError(f"{path}: needs exactly one of the columns 'current_a' or 'power_w'")
    column = "current_a" if kinds[0] == "current" else "power_w"
    times = pd.to_numeric(frame["time_s"], errors="coerce").to_numpy()
    values = pd.to_numeric(frame[column], errors="coerce").to_numpy()
    return piecewise(times, values, kinds[0], source=str(path))


def limit_violation(load: Load, max_current: float, max_power: float):
    """The first value of ``load`` above ``max_current`` (A) or ``max_power`` (W), as
    ``(where, value, unit, limit)`` with ``where`` ``""`` or ``": row k"`` (data rows, 1-based);
    ``None`` if there is none."""
    if isinstance(load, Piecewise):
        values, kind = np.asarray(load.values), load.kind
    else:
        values, kind = (
            np.asarray([load.value]),
            "power" if isinstance(load, ConstantPower) else "current",
        )
    limit, unit = (max_power, "W") if kind == "power" else (max_current, "A")
    above = np.flatnonzero(values > limit)
    if not above.size:
        return None
    where = f": row {above[0] + 1}" if isinstance(load, Piecewise) else ""
    return where, float(values[above[0]]), unit, limit


def parse_load(spec: str) -> Load:
    """Parse a load given on the command line.

    ``current:2.0`` (A), ``power:8`` (W), or the path of a CSV profile.
    """
    kind, sep, number = spec.partition(":")
    if sep and kind in KINDS:
        try:
            value = float(number)
        except ValueError:
            raise InputError(f"load {spec!r}: {number!r} is not a number") from None
        if not math.isfinite(value):
            raise InputError(f"load {spec!r}: value must be finite")
        if value < 0:
            raise InputError(
                f"load {spec!r}: {kind} must be non-negative (the model has no charger)"
            )
        return ConstantCurrent(value) if kind == "current" else ConstantPower(value)
    if sep and not Path(spec).exists():
        raise InputError(
            f"load {spec!r}: unknown load kind {kind!r} (use current:A, power:W or a CSV file)"
        )
    return read_profile(spec)
