"""Integration front door (the paper's computing space), built on diffrax.

:func:`solve` integrates any ``dy/dt = f(t, y, args)`` and, optionally, stops at an event —
the first time ``event(t, y, args)`` crosses from positive to non-positive — whose time is found
by Newton root finding on the solver's dense interpolant, not read off the step grid. The
battery conveniences below (:func:`simulate_battery`, :func:`eod_time`) are thin wrappers.

All functions are pure and traceable: ``jax.jit`` and ``jax.vmap`` them to batch over parameter
or initial-state samples (:func:`eod_times` does exactly that).

The integrator is itself an uncertainty source (the paper's *method / numerical error*);
:func:`simulate_battery` and :func:`eod_time` take the solver and tolerances so a study can
measure it (see ``tests/test_solve.py``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from uavuq_bayes.physics import battery as bat

T_MAX = 36_000.0  # s, default horizon of an EOD search: 10 h, beyond any UAV discharge
EMPTY_FRACTION = 1e-3  # surface mole fraction below which an electrode counts as exhausted

SOLVERS: dict[str, type[diffrax.AbstractSolver]] = {
    "tsit5": diffrax.Tsit5,
    "dopri5": diffrax.Dopri5,
    "dopri8": diffrax.Dopri8,
    "heun": diffrax.Heun,
    "euler": diffrax.Euler,
    "kvaerno5": diffrax.Kvaerno5,
}


class Solution(eqx.Module):
    """A trajectory: states ``ys[k]`` at times ``ts[k]``; ``t_event`` is ``inf`` if none fired.

    Save times after an event are filled with ``inf`` (diffrax's convention); :attr:`valid`
    masks them.
    """

    ts: jax.Array
    ys: jax.Array
    t_event: jax.Array
    event_happened: jax.Array
    num_steps: jax.Array

    @property
    def valid(self) -> jax.Array:
        return jnp.isfinite(self.ts)

    @property
    def y_final(self) -> jax.Array:
        """The state at the final time (the event time when one fired)."""
        return self.ys[jnp.argmax(jnp.where(self.valid, self.ts, -jnp.inf))]


def _controller(rtol, atol, fixed_dt, jump_ts):
    if fixed_dt is not None:
        return diffrax.ConstantStepSize()
    pid = diffrax.PIDController(rtol=rtol, atol=atol)
    if jump_ts is None:
        return pid
    return diffrax.ClipStepSizeController(pid, jump_ts=jump_ts)


def solve(
    vector_field: Callable,
    y0: jax.Array,
    t_end: float,
    *,
    args=None,
    saveat: jax.Array | None = None,
    event: Callable | None = None,
    solver: str = "tsit5",
    rtol: float = 1e-8,
    atol: float = 1e-8,
    dt0: float | None = None,
    fixed_dt: float | None = None,
    jump_ts: jax.Array | None = None,
    max_steps: int = 100_000,
    t0: float = 0.0,
) -> Solution:
    """Integrate ``dy/dt = vector_field(t, y, args)`` from ``t0`` to ``t_end``.

    ``saveat`` are the output times; the final time (the event time when one fired) is saved
    after them, and unreached save times are ``inf``. ``fixed_dt`` selects a constant step instead of
    the adaptive PID controller. ``jump_ts`` are input discontinuities to step onto exactly.
    """
    term = diffrax.ODETerm(vector_field)
    ts = None if saveat is None else jnp.asarray(saveat, dtype=jnp.float64)
    diffrax_event = None
    if event is not None:
        diffrax_event = diffrax.Event(
            lambda t, y, args, **kw: event(t, y, args),
            root_finder=optx.Newton(rtol=1e-12, atol=1e-12),
            direction=False,
        )
    sol = diffrax.diffeqsolve(
        term,
        SOLVERS[solver](),
        t0,
        t_end,
        fixed_dt if fixed_dt is not None else dt0,
        y0,
        args=args,
        saveat=diffrax.SaveAt(ts=ts, t1=True),
        stepsize_controller=_controller(rtol, atol, fixed_dt, jump_ts),
        event=diffrax_event,
        max_steps=max_steps,
        throw=False,
    )
    # With an early stop diffrax fills the unreached save slots with inf and puts the final
    # (event) time at the first of them, so the last finite save time is the final time.
    t_final = jnp.max(jnp.where(jnp.isfinite(sol.ts), sol.ts, -jnp.inf))
    happened = jnp.asarray(False) if event is None else jnp.any(jnp.asarray(sol.event_mask))
    return Solution(
        ts=sol.ts,
        ys=sol.ys,
        t_event=jnp.where(happened, t_final, jnp.inf),
        event_happened=happened,
        num_steps=sol.stats["num_steps"],
    )


def battery_vector_field(t, x, args):
    """``dx/dt`` of a cell under a load: ``args = (BatteryParams, load)``."""
    params, load = args
    return bat.derivatives(params, x, load.current(t, bat.voltage(params, x)))


def _eod_condition(t, x, args):
    params, _ = args
    return bat.voltage(params, x) - params.V_EOD


def _empty_condition(t, x, args):
    """Positive while both electrodes' surfaces hold charge; past zero the model's logarithms
    (A.6) diverge and the solver would crawl to its step limit."""
    params, _ = args
    x_sp, x_sn = x[bat.Q_S_P] / params.q_s_max, x[bat.Q_S_N] / params.q_s_max
    return jnp.minimum(x_sn, 1.0 - x_sp) - EMPTY_FRACTION


def simulate_battery(
    params: bat.BatteryParams,
    load,
    t_end: float | None = None,
    *,
    dt: float = 1.0,
    x0: jax.Array | None = None,
    until_eod: bool = True,
    solver: str = "tsit5",
    rtol: float = 1e-8,
    atol: float = 1e-8,
    fixed_dt: float | None = None,
    max_steps: int = 100_000,
) -> Solution:
    """Discharge a cell under ``load``, saving every ``dt`` seconds.

    Stops at ``t_end`` or, with ``until_eod``, at the end-of-discharge crossing ``V = V_EOD``,
    whichever comes first (``t_end=None`` with ``until_eod`` runs to EOD). Without
    ``until_eod`` the event is the cell running empty (an electrode surface within
    :data:`EMPTY_FRACTION` of exhaustion), beyond which the model is not defined.
    """
    if t_end is None:
        if not until_eod:
            raise ValueError("give t_end, or until_eod=True")
        t_end = T_MAX
    x0 = bat.initial_state(params) if x0 is None else x0
    n = int(t_end // dt) + 1
    return solve(
        battery_vector_field,
        x0,
        t_end,
        args=(params, load),
        saveat=jnp.arange(n) * dt,
        event=_eod_condition if until_eod else _empty_condition,
        solver=solver,
        rtol=rtol,
        atol=atol,
        fixed_dt=fixed_dt,
        jump_ts=load.jump_times,
        max_steps=max_steps,
    )


def eod_time(
    params: bat.BatteryParams,
    load,
    x0: jax.Array | None = None,
    *,
    t_max: float = T_MAX,
    solver: str = "tsit5",
    rtol: float = 1e-8,
    atol: float = 1e-8,
    t0: float = 0.0,
    max_steps: int = 100_000,
) -> jax.Array:
    """Time of the end-of-discharge event (s); ``inf`` if it does not occur before ``t_max``."""
    x0 = bat.initial_state(params) if x0 is None else x0
    sol = solve(
        battery_vector_field,
        x0,
        t_max,
        args=(params, load),
        event=_eod_condition,
        solver=solver,
        rtol=rtol,
        atol=atol,
        jump_ts=load.jump_times,
        max_steps=max_steps,
        t0=t0,
    )
    return sol.t_event


def eod_times(
    params: bat.BatteryParams,
    load,
    samples: Mapping[str, jax.Array] | None = None,
    x0: jax.Array | None = None,
    **kw,
) -> jax.Array:
    """:func:`eod_time` batched with ``vmap`` over parameter samples and/or initial states.

    ``samples`` maps :class:`~uavuq_bayes.physics.battery.BatteryParams` field names to arrays
    with a leading sample axis (e.g. ``{"q_mobile": q, "R_o": r}``); ``x0`` is ``(n, 8)``.
    """
    samples = dict(samples or {})

    def one(sample, x):
        return eod_time(dataclasses.replace(params, **sample), load, x, **kw)

    return jax.vmap(one, in_axes=(0, None if x0 is None else 0))(samples, x0)


def load_limits(params: bat.BatteryParams) -> tuple[float, float]:
    """``(I_max, P_max)`` (A, W): the most current and power the cell can deliver at all.

    A full cell behind its Ohmic resistance ``R_o`` (A.7) delivers at most its short-circuit
    current ``V_full / R_o`` and at most ``V_full^2 / (4 R_o)`` (matched load); the
    overpotentials only lower both. A load beyond them asks for a cell the model is not.
    """
    v_full = float(bat.voltage(params, bat.initial_state(params)))
    r_o = float(params.R_o)
    return v_full / r_o, v_full**2 / (4.0 * r_o)


def check_load(params: bat.BatteryParams, load, source: str = "load") -> None:
    """Refuse a load beyond :func:`load_limits` of ``params``, naming the row and the limit."""
    from uavuq_bayes.errors import InputError
    from uavuq_bayes.inputs import limit_violation

    i_max, p_max = load_limits(params)
    found = limit_violation(load, i_max, p_max)
    if found is not None:
        where, value, unit, limit = found
        what, bound = (
            ("current", "short-circuit current") if unit == "A" else ("power", "matched-load power")
        )
        raise InputError(
            f"{source}{where}: {what} {value:g} {unit} is more than the cell can deliver "
            f"(at most {limit:.4g} {unit}, its {bound} at full charge)"
        )


@dataclasses.dataclass(frozen=True)
class EarlyStop:
    """Why a discharge ended before it was asked to: at ``t_s`` (s), for ``reason``."""

    t_s: float
    reason: str

    def message(self) -> str:
        return f"stopped at {self.t_s:.1f} s: {self.reason}"


def early_stop(
    params: bat.BatteryParams,
    sol: Solution,
    t_end: float,
    *,
    until_eod: bool,
    max_steps: int,
    horizon: bool = False,
) -> EarlyStop | None:
    """Why ``sol`` ended before ``t_end`` (s), or without the EOD it was run to; ``None`` if
    it ran as asked. ``horizon``: ``t_end`` was the search horizon, not the user's time."""
    valid = jnp.isfinite(sol.ts)
    t_final = float(jnp.max(jnp.where(valid, sol.ts, -jnp.inf)))
    if bool(sol.event_happened):
        if until_eod:
            return None
        v = float(bat.voltage(params, sol.y_final))
        return EarlyStop(
            t_final, f"the cell is empty (electrode surface charge exhausted, {v:.2f} V), "
            f"before the {t_end:g} s asked",
        )  # fmt: skip
    if t_final >= t_end * (1.0 - 1e-12):
        if not until_eod:
            return None
        limit = f"the {t_end:g} s search horizon" if horizon else f"--t-end {t_end:g} s"
        return EarlyStop(t_final, f"end of discharge not reached by {limit}")
    x = sol.y_final
    x_sp, x_sn = x[bat.Q_S_P] / params.q_s_max, x[bat.Q_S_N] / params.q_s_max
    if not bool(jnp.all(jnp.isfinite(x))):
        reason = "the state left the range the model is valid for"
    elif float(x_sn) < EMPTY_FRACTION or float(x_sp) > 1.0 - EMPTY_FRACTION:
        v = float(bat.voltage(params, x))
        reason = f"the cell is empty (electrode surface charge exhausted, {v:.2f} V)"
    elif int(sol.num_steps) >= max_steps:
        reason = f"the solver's step limit ({max_steps} steps)"
    else:
        reason = "the solver failed"
    return EarlyStop(t_final, f"{reason}, before the {t_end:g} s asked")


def battery_trajectory(
    params: bat.BatteryParams,
    load,
    t_end: float | None = None,
    *,
    dt: float = 1.0,
    until_eod: bool = True,
    **kw,
) -> dict[str, jax.Array]:
    """Named outputs of :func:`simulate_battery`, with the EOD crossing as the last sample.

    Returns ``time_s, current_a, voltage_v, temperature_c, soc`` (arrays), ``eod_s``
    (``inf`` if EOD was not reached) and ``stop``, an :class:`EarlyStop` when the discharge
    ended before ``t_end`` or without the EOD asked for (else ``None``).
    """
    sol = simulate_battery(params, load, t_end, dt=dt, until_eod=until_eod, **kw)
    stop = early_stop(
        params, sol, T_MAX if t_end is None else t_end, until_eod=until_eod,
        max_steps=kw.get("max_steps", 100_000), horizon=t_end is None,
    )  # fmt: skip
    # Without an event the appended final time repeats the last grid time: drop the repeat.
    keep = sol.valid & jnp.concatenate([jnp.diff(sol.ts) != 0, jnp.array([True])])
    ts, ys = sol.ts[keep], sol.ys[keep]
    v = jax.vmap(lambda x: bat.voltage(params, x))(ys)
    return {
        "time_s": ts,
        "current_a": jax.vmap(load.current)(ts, v),
        "voltage_v": v,
        "temperature_c": jax.vmap(bat.temperature_c)(ys),
        "soc": jax.vmap(lambda x: bat.state_of_charge(params, x))(ys),
        "eod_s": sol.t_event if until_eod else jnp.inf,
        "stop": stop,
    }
