"""Synthetic powertrain faults with a magnitude ``m`` and an onset time ``t0`` (s).

From ``t0`` on (healthy before) a fault changes one parameter of the powertrain:

=====================  ==================================================  =============
kind                   change at ``t >= t0``                               magnitude
=====================  ==================================================  =============
``switch_open``        switch-matrix element ``(i, j)`` -> ``(1 - m) SM_ij``  ``(0, 1]``
``pwm_frequency_drop`` ESC reference frequency ``f -> (1 - m) f``          ``(0, 1)``
``winding_resistance`` motor phase resistance ``R_s -> (1 + m) R_s``       ``> 0``
``friction``           motor viscous friction ``B -> (1 + m) B``           ``> 0``
``battery_resistance`` cell Ohmic resistance ``R_o -> (1 + m) R_o``        ``> 0``
``capacity_fade``      cell capacity ``q_mobile -> (1 - m) q_mobile``      ``(0, 1)``
=====================  ==================================================  =============

``switch_open`` with ``m = 1`` is the failed MOSFET of the paper (Eq. 1, Figure 6; element
``(2, 3)`` there, 1-based ``(row, column)`` here too); ``m < 1`` a partly conducting one.
``pwm_frequency_drop`` with ``m = 0.05`` is Figure 5's ``f* = 0.95 f``: Eq. (3) degrades ``f``
slowly over many flights (:func:`~uavuq_bayes.uncertainty.distributions.degraded_frequency`), so
within one flight the fault is the frequency an aged MOSFET has left, reached at ``t0``. The
reference phase ``2 pi int f dt`` stays continuous across the step. ``capacity_fade`` is a loss
of active material: the cell's charges shrink with its capacity, so the mole fractions, hence the
voltage, are continuous at ``t0`` and the same current then drains the cell faster.

What the measured outputs can show (checked in tests/health/test_faults.py):

* ``pwm_frequency_drop`` has no effect under rotor commutation (the ESC's default): the
  references follow the rotor angle and ``f`` is not used (physics/esc.py). Only open-loop
  commutation uses ``f``.
* A ``switch_open`` on the third row of the matrix changes only ``v_ca``, which the motor model
  does not consume (it takes ``v_ab``, ``v_bc``; physics/esc.py): no effect in any mode, so
  :func:`make_fault` refuses it, as it refuses zero elements (no switch there).
* In the :class:`~uavuq_bayes.physics.esc.DQ` mode a switch fault acts through the positive-sequence voltage alone; the
  DC and negative-sequence parts it also makes (their copper loss and a torque ripple at twice
  the electrical frequency, zero on average) are dropped.

:class:`Fault` holds every kind as factors on the parameters (1 where a kind leaves a parameter
alone), so faults of different kinds stack into one batch and ``jax.vmap`` runs a whole campaign
through one compilation. :func:`trajectory` integrates a faulted run in two segments, healthy to
``t0`` and faulted from the state reached there, both with :func:`uavuq_bayes.solve.solve`;
onset, magnitude and kind are all traced.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp

from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import esc as esc_mod
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.solve import solve


@dataclasses.dataclass(frozen=True)
class FaultKind:
    """One kind of fault: what it changes and the magnitudes it accepts."""

    name: str
    component: str  # "esc" | "motor" | "battery"
    parameter: str
    change: str  # the change in words, with m the magnitude
    max_magnitude: float  # inclusive upper bound of m (inf: any increase)
    max_inclusive: bool = True


KINDS: dict[str, FaultKind] = {
    k.name: k
    for k in (
        FaultKind("switch_open", "esc", "switch_matrix", "SM_ij -> (1 - m) SM_ij", 1.0),
        FaultKind("pwm_frequency_drop", "esc", "f", "f -> (1 - m) f", 1.0, False),
        FaultKind("winding_resistance", "motor", "R_s", "R_s -> (1 + m) R_s", float("inf")),
        FaultKind("friction", "motor", "B", "B -> (1 + m) B", float("inf")),
        FaultKind("battery_resistance", "battery", "R_o", "R_o -> (1 + m) R_o", float("inf")),
        FaultKind("capacity_fade", "battery", "q_mobile", "q_mobile -> (1 - m) q_mobile", 1.0, False),
    )
}  # fmt: skip
DEFAULT_SWITCH = (2, 3)  # 1-based (row, column): the paper's Figure 6
_DQ = pt.DQ()
# The cell's four charge states within the powertrain state.
_CHARGES = slice(pt.BATTERY.start + bat.Q_S_P, pt.BATTERY.start + bat.Q_S_N + 1)


def _f64(x) -> jax.Array:
    return jnp.asarray(x, dtype=jnp.float64)


class Fault(eqx.Module):
    """A fault as factors on the parameters it changes, from ``onset`` (s; ``inf``: never).

    ``switch_matrix`` multiplies the ESC matrix element by element; the other fields multiply
    the parameter of their name. Build one with :func:`make_fault` or :func:`healthy`.
    """

    onset: jax.Array = eqx.field(converter=_f64)
    switch_matrix: jax.Array = eqx.field(converter=_f64, default=((1.0,) * 3,) * 3)
    f: jax.Array = eqx.field(converter=_f64, default=1.0)
    R_s: jax.Array = eqx.field(converter=_f64, default=1.0)
    B: jax.Array = eqx.field(converter=_f64, default=1.0)
    R_o: jax.Array = eqx.field(converter=_f64, default=1.0)
    q_mobile: jax.Array = eqx.field(converter=_f64, default=1.0)


def healthy() -> Fault:
    """No fault."""
    return Fault(onset=jnp.inf)


def make_fault(kind: str, magnitude: float, onset: float, element=DEFAULT_SWITCH) -> Fault:
    """The fault ``kind`` of ``magnitude`` from ``onset`` (s); ``element``: 1-based ``(row,
    column)`` of the switch for ``switch_open``. :class:`InputError` for impossible values."""
    spec = KINDS.get(kind)
    if spec is None:
        raise InputError(f"unknown fault type {kind!r} (known: {', '.join(KINDS)})")
    m = float(magnitude)
    problem = magnitude_problem(kind, m)
    if problem:
        raise InputError(f"fault {kind}: magnitude {problem}, got {m:g}")
    if not float(onset) >= 0.0:
        raise InputError(f"fault {kind}: onset must be a non-negative time (s), got {onset!r}")
    if kind == "switch_open":
        problem = switch_problem(element)
        if problem:
            raise InputError(f"fault switch_open: element {problem}")
        row, col = (int(i) for i in element)
        return Fault(onset=onset, switch_matrix=jnp.ones((3, 3)).at[row - 1, col - 1].set(1.0 - m))
    factor = 1.0 - m if kind in ("pwm_frequency_drop", "capacity_fade") else 1.0 + m
    return Fault(onset=onset, **{spec.parameter: factor})


def magnitude_problem(kind: str, m: float) -> str | None:
    """What is wrong with magnitude ``m`` of the fault ``kind`` (None: nothing)."""
    spec = KINDS[kind]
    within = m <= spec.max_magnitude if spec.max_inclusive else m < spec.max_magnitude
    if m > 0.0 and within:
        return None
    return f"must lie in (0, {spec.max_magnitude:g}{']' if spec.max_inclusive else ')'}"


def switch_problem(element) -> str | None:
    """What is wrong with ``element``, 1-based ``(row, column)``, as the switch of a
    ``switch_open`` (None: nothing)."""
    try:
        row, col = (int(i) for i in element)
    except (TypeError, ValueError):
        return f"must be [row, column], got {element!r}"
    if not (1 <= row <= 3 and 1 <= col <= 3):
        return f"({row}, {col}) is outside the 3x3 matrix"
    if esc_mod.HEALTHY_SWITCH_MATRIX[row - 1][col - 1] == 0.0:
        return f"({row}, {col}) is 0, no switch drives it"
    if row == 3:
        return (
            f"({row}, {col}) only changes v_ca, which the motor model does not use (it takes "
            "v_ab and v_bc): no observable effect"
        )
    return None


def stack(faults) -> Fault:
    """A batch of faults (leading axis), for ``jax.vmap``."""
    return jax.tree.map(lambda *leaves: jnp.stack(leaves), *faults)


def degraded(params: pt.PowertrainParams, fault: Fault) -> pt.PowertrainParams:
    """The powertrain parameters after the fault's onset."""
    motor = params.motor
    motor = dataclasses.replace(motor, R_s=motor.R_s * fault.R_s, B=motor.B * fault.B)
    esc = dataclasses.replace(
        params.esc, f=params.esc.f * fault.f, switch_matrix=params.esc.switch_matrix * fault.switch_matrix
    )  # fmt: skip
    battery = params.battery
    if battery is not None:
        battery = dataclasses.replace(
            battery, R_o=battery.R_o * fault.R_o, q_mobile=battery.q_mobile * fault.q_mobile
        )
    return dataclasses.replace(params, motor=motor, esc=esc, battery=battery)


def onset_state(params: pt.PowertrainParams, fault: Fault, y: jax.Array) -> jax.Array:
    """The state carried across the onset: capacity fade shrinks the cell's charges with it."""
    if params.battery is None:
        return y
    return y.at[_CHARGES].multiply(fault.q_mobile)


def esc_time_shift(fault: Fault, onset) -> jax.Array:
    """Offset (s) added to the ESC's clock after ``onset``: the ESC phase is ``2 pi f t`` for a
    constant ``f``, so after ``f -> k f`` the clock runs from ``onset / k`` to keep the reference
    phase ``2 pi int f dt`` continuous (a fixed shift of the carrier's phase with it)."""
    return onset * (1.0 / fault.f - 1.0)


def _duty_at(duty, t):
    return duty(t) if callable(duty) else duty


class _Field(eqx.Module):
    """``pt.rates`` with a time-varying throttle and a shifted ESC clock."""

    mode: pt.Mode = eqx.field(static=True)

    def __call__(self, t, y, args):
        params, duty, voltage, shift = args
        return pt.rates(params, t + shift, y, _duty_at(duty, t), voltage, self.mode)


def _check_mode(mode: pt.Mode) -> None:
    if not isinstance(mode, pt.Averaged | pt.DQ):
        raise ValueError(
            f"faulted runs integrate with solve(): mode must be Averaged or DQ, got {mode!r} "
            "(the switching mode's carrier ripple is not seen by sensors sampling at <= 1 kHz)"
        )


def trajectory(
    params: pt.PowertrainParams,
    fault: Fault,
    duty: float | Callable,
    ts: jax.Array,
    *,
    mode: pt.Mode = _DQ,
    voltage=None,
    y0: jax.Array | None = None,
    solver: str = "kvaerno5",
    rtol: float = 1e-6,
    atol: float = 1e-6,
    max_steps: int = 100_000,
) -> jax.Array:
    """States ``(len(ts), n_state)`` at the increasing times ``ts`` of a run with ``fault`` from
    ``y0`` (default: at rest, battery full) at ``t = 0``.

    ``duty`` is the throttle, a number or a function of time; ``voltage`` a fixed supply (V) for
    ``params`` without a battery. Healthy to ``min(onset, ts[-1])``, then the :func:`degraded`
    parameters from the :func:`onset_state`. ``kvaerno5`` (implicit) is the default solver: at
    hover the ``"dq"`` currents are stiff (an explicit solver needs ~0.5 ms steps) and nothing
    else moves fast. Traceable in every array argument (jit, vmap, grad).
    """
    _check_mode(mode)
    ts = _f64(ts)
    voltage = jnp.asarray(jnp.nan if voltage is None else voltage, dtype=jnp.float64)
    y0 = pt.initial_state(params) if y0 is None else y0
    onset = jnp.minimum(fault.onset, ts[-1])
    field = _Field(mode)
    kw = dict(solver=solver, rtol=rtol, atol=atol, max_steps=max_steps)

    def segment(y, inputs):
        segment_params, start, stop, save, shift, faulted = inputs
        y = jnp.where(faulted, onset_state(params, fault, y), y)
        args = (segment_params, duty, voltage, shift)
        sol = solve(field, y, stop, t0=start, args=args, saveat=save, **kw)
        return sol.ys[-1], sol.ys[:-1]

    # The two segments as one scan over a single solve: one compilation of the solver, not two.
    both = jax.tree.map(lambda h, d: jnp.stack([h, d]), params, degraded(params, fault))
    inputs = (
        both,
        jnp.stack([0.0, onset]),
        jnp.stack([onset, ts[-1]]),
        jnp.stack([jnp.minimum(ts, onset), jnp.maximum(ts, onset)]),
        jnp.stack([0.0, esc_time_shift(fault, onset)]),
        jnp.array([False, True]),
    )
    _, (before, after) = jax.lax.scan(segment, y0, inputs)
    return jnp.where((ts < onset)[:, None], before, after)


def params_at(params: pt.PowertrainParams, fault: Fault, t) -> pt.PowertrainParams:
    """The parameters in force at time ``t``: healthy before the onset, degraded from it."""
    faulted = t >= fault.onset
    return jax.tree.map(lambda h, d: jnp.where(faulted, d, h), params, degraded(params, fault))


def outputs(params, fault, t, y, duty, voltage=None, mode: pt.Mode = _DQ) -> dict[str, jax.Array]:
    """:func:`uavuq_bayes.physics.powertrain.outputs` of a faulted run at one ``(t, y)``."""
    onset = jnp.minimum(fault.onset, t)
    shift = jnp.where(t >= fault.onset, esc_time_shift(fault, onset), 0.0)
    out = pt.outputs(params_at(params, fault, t), t + shift, y, _duty_at(duty, t), voltage, mode)
    return {**out, "time_s": jnp.asarray(t, dtype=jnp.float64)}


def simulate(
    params: pt.PowertrainParams,
    fault: Fault,
    duty: float | Callable,
    t_end: float,
    *,
    dt_save: float,
    mode: pt.Mode | str = _DQ,
    supply_voltage=None,
    **kw,
) -> dict[str, jax.Array]:
    """A faulted :func:`~uavuq_bayes.physics.powertrain.simulate_powertrain`: the outputs
    :data:`~uavuq_bayes.physics.powertrain.OUTPUT_NAMES` every ``dt_save`` s from rest, and
    ``"state"``. ``mode``: a mode or its name (:func:`~uavuq_bayes.physics.powertrain.mode`);
    ``supply_voltage`` (V) replaces the battery by a fixed supply; ``kw`` go to
    :func:`trajectory`."""
    mode = pt.mode(mode)
    _check_mode(mode)
    if supply_voltage is not None:
        params = dataclasses.replace(params, battery=None)
    elif params.battery is None:
        raise ValueError("give supply_voltage, or params with a battery")
    params = jax.tree.map(_f64, params)
    duty = duty if callable(duty) else _f64(duty)
    supply_voltage = None if supply_voltage is None else _f64(supply_voltage)
    ts = jnp.arange(int(t_end / dt_save * (1.0 + 1e-12)) + 1) * dt_save
    ys = _simulate(params, fault, duty, ts, supply_voltage, mode, kw)
    out = jax.vmap(lambda t, y: outputs(params, fault, t, y, duty, supply_voltage, mode))(ts, ys)
    return {**{n: out[n] for n in pt.OUTPUT_NAMES if n in out}, "state": ys}


@eqx.filter_jit
def _simulate(params, fault, duty, ts, supply_voltage, mode, kw):
    return trajectory(params, fault, duty, ts, mode=mode, voltage=supply_voltage, **kw)
