"""The thrust stand on a grid of sample blocks, two time scales apart: pure JAX.

:func:`~uavuq_bayes.physics.quasistatic.simulate_stand` steps the rotor's speed (mechanical
time constant of order 0.1 s) through the whole test, so a long discharge costs some hundred
thousand RK4 steps: too many for a likelihood that NUTS evaluates tens of thousands of times.
Here the same quasi-static equations (motor currents at their rotor-frame steady state) are
split by time scale, the singular-perturbation form of that model:

* **outer, slow**: the cell's states with the rotor following its steady speed ``w*(V, u)``
  for the present bus voltage and throttle (:func:`steady_speed`, Newton on the torque
  balance), less its first-order lag behind a sagging bus (:func:`_following`), the bus
  current algebraic; one block of constant throttle per element (up to ``block`` samples in
  the spin-up window after a change, up to ``HOLD_S`` after it), the pack current held over
  each block. The block currents are a fixed point: a sweep (:func:`_sweep`) takes them to
  the cell over every block at once (with the lags' targets known, each state component is a
  scalar affine recurrence: the charges' linear surface-bulk exchange exact, every lag exact
  toward its target at the block's start) and back to the steady currents at the blocks'
  mean voltages. Sweeping, not stepping block by block, keeps the nonlinear work (the
  Newton solves, the open-circuit voltage, the overpotentials) vectorised over the blocks
  and out of the sequential loop, which is only multiply-adds;
* **inner, fast**: after each throttle change the rotor's spin-up from the old steady speed to
  the new one on the bus voltage at the change (held: the cell's fastest lag, the Ohmic drop's
  ``t_o``, is some 60 times the mechanical time constant), by RK4 over the first ``window``
  samples, every change at once (``vmap``). What the spin-up adds to the steady speed, thrust
  and current (its period means less the steady values) is added to the outer solution; its
  extra charge enters the cell through the blocks' currents.

Accuracy against :func:`~uavuq_bayes.physics.quasistatic.simulate_stand` at fine steps:
benchmarks/RESULTS.md ("Joint powertrain fit").

Block means: ``speed_rad_s``, ``current_a``, ``thrust_n`` are means of the sample-period means
over each block's samples; ``voltage_v`` the mean of the instantaneous pack voltages at the
block's sample times: the equilibrium part quadratic through the block's start, middle and
end, the lagged overpotentials exact toward their held targets.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import esc as esc_mod
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.physics.integrators import rk4_step

NEWTON_ITERATIONS = 3  # from the root without the inductance: converged to 1e-6 rad/s
WINDOW_S = 1.0  # s after a throttle change resolved by the inner solution
INNER_MAX_STEP_S = 0.01  # s, longest RK4 step of the spin-up (mechanical time constant ~0.1 s)
HOLD_S = 10.0  # s, longest block after the spin-up window
SETTLED_A = 1e-9  # A, change of every block current at which the sweeps have settled
MAX_SWEEPS = 100
DIFFERENTIATED_SWEEPS = 6


class Blocks(eqx.Module):
    """One stand test cut into blocks: runs of samples of one throttle.

    Block ``b`` holds samples ``start[b] .. start[b] + count[b] - 1`` (1-based sample ``k``:
    the period ``(t_{k-1}, t_k]``); ``segment[b]`` is its run of constant throttle. Inside the
    spin-up window (the first ``n_window`` samples of a run) blocks hold at most ``block``
    samples, after it at most ``HOLD_S`` seconds. The inner solution of segment ``s`` starts at
    the run's first sample from the steady state of ``seg_prev[s]``.
    """

    throttle: jax.Array  # (n_blocks,)
    count: jax.Array  # (n_blocks,) samples, float
    start: jax.Array  # (n_blocks,) int, first sample (1-based)
    segment: jax.Array  # (n_blocks,) int
    since: jax.Array  # (n_blocks,) s, from the run's throttle change to the block's start
    weights: jax.Array  # (n_blocks, n_window): 1 / count on the block's samples in the window
    seg_throttle: jax.Array  # (n_segments,)
    seg_prev: jax.Array  # (n_segments,) throttle before the change (0 for the first: at rest)
    seg_first_block: jax.Array  # (n_segments,) int, the block where the segment starts
    period: float = eqx.field(static=True)  # s
    n_window: int = eqx.field(static=True)  # samples of the inner solution
    n_sub: int = eqx.field(static=True)  # inner RK4 steps per sample


def blocks(throttle: np.ndarray, period: float, block: int) -> Blocks:
    """:class:`Blocks` of a test whose sample ``k >= 1`` has ``throttle[k]`` over ``(t_{k-1},
    t_k]`` (row 0 the stand at rest): runs of constant throttle cut into blocks of ``block``
    samples inside the spin-up window and of up to ``HOLD_S`` after it, the first sample of
    each run a block of its own (it holds the throttle change)."""
    u = np.asarray(throttle, dtype=float)[1:]
    change = np.flatnonzero(np.diff(u) != 0.0) + 1
    seg_starts = np.concatenate([[0], change])  # 0-based in u
    seg_ends = np.concatenate([change, [u.size]])
    n_window = max(1, math.ceil(WINDOW_S / period - 1e-9))
    hold = max(block, math.floor(HOLD_S / period + 1e-9))
    n_sub = max(1, math.ceil(period / INNER_MAX_STEP_S - 1e-9))
    starts, counts, segs, offsets = [], [], [], []
    first_block = []
    for s, (a, e) in enumerate(zip(seg_starts, seg_ends, strict=True)):
        first_block.append(len(starts))
        w = min(e, a + n_window)
        edges = [a, a + 1, *range(a + 1 + block, w, block), w, *range(w + hold, e, hold), e]
        edges = sorted(set(x for x in edges if x <= e))
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            starts.append(lo + 1)
            counts.append(hi - lo)
            segs.append(s)
            offsets.append(lo - a)
    starts, counts, offsets = (np.asarray(x) for x in (starts, counts, offsets))
    j = np.arange(n_window)
    inside = (j[None, :] >= offsets[:, None]) & (j[None, :] < (offsets + counts)[:, None])
    weights = inside / counts[:, None]
    return Blocks(
        throttle=jnp.asarray(u[starts - 1]),
        count=jnp.asarray(counts, dtype=float),
        start=jnp.asarray(starts),
        segment=jnp.asarray(segs),
        since=jnp.asarray(offsets * float(period)),
        weights=jnp.asarray(weights),
        seg_throttle=jnp.asarray(u[seg_starts]),
        seg_prev=jnp.asarray(np.concatenate([[0.0], u[seg_starts[1:] - 1]])),
        seg_first_block=jnp.asarray(first_block),
        period=float(period),
        n_window=n_window,
        n_sub=n_sub,
    )


class Train(eqx.Module):
    """The motor, ESC and propeller constants the stand's algebra needs, in real arithmetic:
    the ESC's phasor per volt of bus and unit throttle (``u1``, linear in both) is computed
    once, not at every evaluation."""

    ke1: jax.Array  # V s/rad, K1 k_e
    R: jax.Array  # ohm, R_s + R_on
    pL: jax.Array  # H, pole_pairs L_M
    B: jax.Array  # N m s/rad
    C_q: jax.Array  # N m s^2
    C_t: jax.Array  # N s^2
    J: jax.Array  # kg m^2, rotor and propeller
    u1_re: jax.Array  # -, phasor of the phase voltage per bus volt at unit throttle
    u1_im: jax.Array
    k_sw: jax.Array  # s, f_st t_sw / 2: switching loss per volt and ampere


def train(params: pt.PowertrainParams) -> Train:
    """:class:`Train` of ``params`` (:func:`~uavuq_bayes.physics.powertrain.loaded_motor`)."""
    m = pt.loaded_motor(params)
    u1 = esc_mod.fundamental_phase_voltage(params.esc, 1.0, 1.0)
    return Train(
        mot.K1 * m.k_e, m.R_s, m.pole_pairs * m.L_M, m.B, params.propeller.C_q,
        params.propeller.C_t, m.J, u1.real, u1.imag, 0.5 * params.esc.f_st * params.esc.t_sw,
    )  # fmt: skip


def _currents(c: Train, w, V, duty):
    """``(i_q, i_d, U_re, U_im)``: :func:`~uavuq_bayes.physics.quasistatic.steady_currents`
    and the phase-voltage phasor, in real arithmetic."""
    u_re, u_im = duty * V * c.u1_re, duty * V * c.u1_im
    x = c.pL * w
    e_re = u_re - c.ke1 * w
    z2 = c.R**2 + x**2
    return (e_re * c.R + u_im * x) / z2, (u_im * c.R - e_re * x) / z2, u_re, u_im


def _torque(c: Train, w, V, duty):
    i_q = _currents(c, w, V, duty)[0]
    return 1.5 * c.ke1 * i_q - c.B * w - c.C_q * w * jnp.abs(w)


def _bus_current(c: Train, w, V, duty):
    """:func:`~uavuq_bayes.physics.quasistatic.bus_current` in real arithmetic."""
    i_q, i_d, u_re, u_im = _currents(c, w, V, duty)
    s = i_q**2 + i_d**2
    abs_sum = jnp.where(s > 0.0, 6.0 / jnp.pi * jnp.sqrt(jnp.where(s > 0.0, s, 1.0)), 0.0)
    return 1.5 * (u_re * i_q + u_im * i_d) / V + c.k_sw * abs_sum


def _torque_slope(c: Train, w, V, duty):
    """``(torque, d torque / d w)`` at speed ``w``."""
    return jax.jvp(lambda w: _torque(c, w, V, duty), (w,), (jnp.ones_like(w),))


@jax.custom_jvp
def steady_speed(c: Train, V, duty) -> jax.Array:
    """Steady rotor speed (rad/s) at bus ``V`` and throttle ``duty``: Newton on the torque
    balance from the root of its quadratic without the inductance (as
    :func:`~uavuq_bayes.physics.powertrain.steady_speed`, which bisects). Differentiated by the
    implicit function theorem, not through the iterations."""
    b = c.B + 1.5 * c.ke1**2 / c.R
    a = jnp.maximum(1.5 * c.ke1 * duty * V * c.u1_re / c.R, 0.0)
    w = 2.0 * a / (b + jnp.sqrt(b**2 + 4.0 * c.C_q * a))

    def newton(_, w):
        r, dr = _torque_slope(c, w, V, duty)
        return jnp.maximum(w - r / dr, 0.0)

    return jax.lax.fori_loop(0, NEWTON_ITERATIONS, newton, w)


@steady_speed.defjvp
def _steady_speed_jvp(primals, tangents):
    c, V, duty = primals
    w = steady_speed(c, V, duty)
    dr_dw = _torque_slope(c, w, V, duty)[1]
    dr = jax.jvp(lambda p, v, u: _torque(p, w, v, u), primals, tangents)[1]
    # At rest (duty 0) the balance has its root at the boundary: no sensitivity.
    return w, jnp.where(w > 0.0, -dr / dr_dw, 0.0)


_LAGS = (bat.V_O, bat.V_ETA_P, bat.V_ETA_N, bat.T_B)


class _Steps(eqx.Module):
    """What a sweep needs that does not change between sweeps: every block's length and the
    per-block decay of each recurrence over the whole block and over its first half."""

    h: jax.Array  # (n,) s
    a: jax.Array  # (6, n): surface-bulk deviation (two electrodes), then the four lags
    a_half: jax.Array  # (6, n)
    time_mean: jax.Array  # (3, n): a voltage lag's mean share of its start over the block
    sample_mean: jax.Array  # (3, n): the same over the block's sample times


def _steps(params: pt.PowertrainParams, d: Blocks) -> _Steps:
    cell = params.battery
    h = d.count * d.period
    k = (1.0 / cell.v_s + 1.0 / cell.v_b) / cell.t_diffusion  # 1/s, surface-bulk exchange
    rate = jnp.stack([k, k, 1.0 / cell.t_o, 1.0 / cell.t_sp, 1.0 / cell.t_sn, 1.0 / cell.tau_T])
    a = jnp.exp(-rate[:, None] * h)
    lag_rate, lag_a = rate[2:5, None], a[2:5]
    r = jnp.exp(-lag_rate * d.period)  # over one sample period
    return _Steps(
        h, a, jnp.exp(-rate[:, None] * (0.5 * h)),
        time_mean=-jnp.expm1(-lag_rate * h) / (lag_rate * h),
        sample_mean=r * (1.0 - lag_a) / (d.count * -jnp.expm1(-lag_rate * d.period)),
    )  # fmt: skip


def _bounded(params: pt.PowertrainParams, x):
    """``x`` with the surface charges inside ``(0, q_s_max)``: an iterate far from the
    solution may have drawn more than the cell holds; at the solution this changes nothing."""
    q_max = params.battery.q_s_max
    q = jnp.clip(x[jnp.array([bat.Q_S_P, bat.Q_S_N])], 1e-6 * q_max, (1.0 - 1e-6) * q_max)
    return x.at[bat.Q_S_P].set(q[0]).at[bat.Q_S_N].set(q[1])


def _cell_blocks(params: pt.PowertrainParams, s: _Steps, x0, i_bus, guess):
    """The cell's states ``(8, n)`` at every block's start, middle and end, the pack current
    ``i_bus`` held over each block: the charges' linear surface-bulk exchange (A.1)-(A.3)
    exactly, every lag (A.8) and the temperature exactly toward its target at the block's
    start (exponential Euler), the targets evaluated on ``guess`` (the previous sweep's
    states at the blocks' starts). With the targets known, every state component is a
    scalar affine recurrence along the blocks, one short ``scan``."""
    cell = params.battery
    i = i_bus / params.n_parallel
    v_s, v_b = cell.v_s, cell.v_b
    k = (1.0 / v_s + 1.0 / v_b) / cell.t_diffusion
    lags = jnp.array(_LAGS)
    tau = jnp.stack([cell.t_o, cell.t_sp, cell.t_sn, cell.tau_T])[:, None]
    target = guess[lags] + tau * bat.derivatives(cell, guess, i)[lags]  # (4, n)
    i_s = jnp.stack([i, -i])  # into each electrode's surface (positive, negative)
    toward = jnp.concatenate([-i_s / (v_s * k), target])  # (6, n) each recurrence's target

    def deviation(x):  # bulk less surface concentration per electrode, then the lags
        return jnp.concatenate([
            jnp.stack([x[bat.Q_B_P] / v_b - x[bat.Q_S_P] / v_s,
                       x[bat.Q_B_N] / v_b - x[bat.Q_S_N] / v_s]),
            x[lags],
        ])  # fmt: skip

    def block(y, ab):
        y = ab[0] * y + ab[1]
        return y, y

    y0 = deviation(x0)
    b = toward * (1.0 - s.a)
    ends = jax.lax.scan(block, y0, (s.a.T, b.T), unroll=8)[1].T
    starts = jnp.concatenate([y0[:, None], ends[:, :-1]], axis=1)
    mids = s.a_half * starts + toward * (1.0 - s.a_half)
    total0 = jnp.stack([x0[bat.Q_S_P] + x0[bat.Q_B_P], x0[bat.Q_S_N] + x0[bat.Q_B_N]])
    total_end = total0[:, None] + jnp.cumsum(i_s * s.h, axis=1)
    total_start = total_end - i_s * s.h

    def state(total, y):
        q_s = (total / v_b - y[:2]) / (1.0 / v_s + 1.0 / v_b)
        q_b = total - q_s
        return jnp.stack([q_s[0], q_b[0], q_b[1], q_s[1], *y[2:]])

    return (state(total_start, starts), state(total_start + 0.5 * i_s * s.h, mids),
            state(total_end, ends), target[:3])  # fmt: skip


def _pack_voltage(params, x):
    return params.n_series * bat.voltage(params.battery, _bounded(params, x))


def _steady(c: Train, V, u):
    w = steady_speed(c, V, u)
    return w, _bus_current(c, w, V, u)


class _Sweep(NamedTuple):
    current: jax.Array  # (n,) A, the next sweep's block currents
    guess: jax.Array  # (8, n) the cell's states at the blocks' starts
    start_voltage: jax.Array  # (n,) V, pack voltage at every block's start
    voltage: jax.Array  # (n,) V, the pack voltages' mean over the block's sample times
    speed: jax.Array  # (n,) rad/s, mean over the block


def _sweep(params, c: Train, s: _Steps, d: Blocks, x0, extra, i_bus, guess) -> _Sweep:
    """One Picard sweep over every block at once: the cell under the block currents
    ``i_bus``, then the speed and current at each block's mean voltage (:func:`_following`),
    plus ``extra`` (the spin-up's excess). A block's mean pack voltage is its equilibrium
    part's (Simpson's rule through the block's start, middle and end over its time; the
    quadratic through them over its sample times) less its lags' exact means toward their
    held targets."""
    *states, target = _cell_blocks(params, s, x0, i_bus, guess)
    n_s = params.n_series

    def equilibrium(x):
        v_up, v_un = bat.equilibrium_potentials(params.battery, _bounded(params, x))
        return n_s * (v_up - v_un)

    E0, Em, E1 = (equilibrium(x) for x in states)
    lags = states[0][jnp.array(_LAGS[:3])]
    n = d.count
    t1, t2 = (n + 1.0) / (2.0 * n), (n + 1.0) * (2.0 * n + 1.0) / (6.0 * n**2)
    over_samples = E0 + (4.0 * Em - 3.0 * E0 - E1) * t1 + 2.0 * (E0 - 2.0 * Em + E1) * t2
    over_time = (E0 + 4.0 * Em + E1) / 6.0
    lag_time = n_s * jnp.sum(target + (lags - target) * s.time_mean, axis=0)
    lag_samples = n_s * jnp.sum(target + (lags - target) * s.sample_mean, axis=0)
    V0 = E0 - n_s * jnp.sum(lags, axis=0)
    V1 = E1 - n_s * jnp.sum(states[2][jnp.array(_LAGS[:3])], axis=0)
    w, i = _following(c, d, over_time - lag_time, (V1 - V0) / s.h)
    return _Sweep(i + extra, _bounded(params, states[0]), V0, over_samples - lag_samples, w)


def _following(c: Train, d: Blocks, V, dV_dt):
    """Mean speed and bus current over each block of a rotor on a bus at ``V`` moving at
    ``dV_dt`` (V/s): the steady state ``w*(V)`` less the rotor's first-order lag behind it,
    ``tau_m dw*/dt`` with ``tau_m = J / (-d torque / d w)``, built up as ``1 - exp(-t /
    tau_m)`` from the run's throttle change (before it the spin-up's excess holds the bus),
    and the current's change with that speed: the quasi-steady expansion's first term (a
    sagging pack leaves the rotor some tenths of a rad/s behind its steady speed)."""
    u = d.throttle
    one = jnp.ones_like(V)
    (w, i), (dw_dV, _) = jax.jvp(lambda V: _steady(c, V, u), (V,), (one,))
    slope = _torque_slope(c, w, V, u)[1]
    tau = c.J / jnp.maximum(-slope, 1e-12)
    h = d.count * d.period
    built = 1.0 + tau / h * (jnp.exp(-(d.since + h) / tau) - jnp.exp(-d.since / tau))
    lag = -tau * dw_dV * dV_dt * built  # w - w*: negative while the bus sags
    di_dw = jax.jvp(lambda w: _bus_current(c, w, V, u), (w,), (one,))[1]
    return w + lag, i + di_dw * lag


def _solve(params, c, s, d, x0, extra, i_bus, guess) -> _Sweep:
    """Sweeps from the block currents ``i_bus`` until they settle (to ``SETTLED_A``, at most
    ``MAX_SWEEPS``); the last sweep."""

    def unsettled(carry):
        k, change, _ = carry
        return (k < MAX_SWEEPS) & (change > SETTLED_A)

    def again(carry):
        k, _, last = carry
        out = _sweep(params, c, s, d, x0, extra, last.current, last.guess)
        return k + 1, jnp.max(jnp.abs(out.current - last.current)), out

    zero = jnp.zeros_like(i_bus)
    start = (jnp.asarray(0), jnp.asarray(jnp.inf), _Sweep(i_bus, guess, zero, zero, zero))
    return jax.lax.while_loop(unsettled, again, start)[2]


def _sweeps(params, c, s, d, x0, extra, last: _Sweep, n: int) -> _Sweep:
    """``n`` sweeps from ``last``'s block currents: one traced body, a ``scan``."""

    def again(last, _):
        return _sweep(params, c, s, d, x0, extra, last.current, last.guess), None

    return jax.lax.scan(again, last, None, length=n)[0]


def _spin_up(params: pt.PowertrainParams, d: Blocks, V, u_prev, u):
    """Period means over the first ``n_window`` samples after a change from the steady state
    of ``u_prev`` to throttle ``u`` on a held bus ``V``, less the steady values at ``u``:
    ``(speed, thrust, current)``, each ``(n_window,)``; RK4, ``n_sub`` steps per sample."""
    c = train(params)
    h = d.period / d.n_sub

    def f(y):
        w = y[0]
        return jnp.stack(
            [_torque(c, w, V, u) / c.J, w, c.C_t * w * jnp.abs(w), _bus_current(c, w, V, u)]
        )

    def rk4(y, _):
        return rk4_step(f, y, h), None

    def sample(y, _):
        y1 = jax.lax.scan(rk4, y, None, length=d.n_sub)[0]
        return y1, y1[1:] - y[1:]

    w0 = steady_speed(c, V, u_prev)
    y0 = jnp.stack([w0, 0.0 * w0, 0.0 * w0, 0.0 * w0])
    means = jax.lax.scan(sample, y0, None, length=d.n_window)[1] / d.period
    w_inf = steady_speed(c, V, u)
    steady = jnp.stack([w_inf, c.C_t * w_inf**2, _bus_current(c, w_inf, V, u)])
    return (means - steady).T


def simulate_blocks(params: pt.PowertrainParams, d: Blocks, y0=None) -> dict:
    """Block means of a stand test (module docstring): ``voltage_v``, ``current_a``,
    ``speed_rad_s``, ``thrust_n``, each ``(n_blocks,)``. ``y0``: the cell's state at ``t = 0``
    (default: rested, full). Traceable in ``params`` (jit, vmap, grad).

    The outer solution is the fixed point of the block currents: a sweep (:func:`_sweep`)
    maps them to the cell's states over every block at once and back to the steady currents
    at the blocks' voltages. Sweeps from the currents at the full pack's voltage settle it
    (the spin-up's excess found at the settled voltages of the throttle changes, then settled
    again), outside the derivative; ``DIFFERENTIATED_SWEEPS`` more sweeps from the settled
    currents carry it, the excess found again after the first half of them. At the fixed
    point those leave the values as they are, and their derivative converges to the fixed
    point's as fast as the sweeps contract (a derivative with an error that small still
    gives an exact sampler: the leapfrog map stays reversible and volume-preserving)."""
    x0 = bat.initial_state(params.battery) if y0 is None else y0
    fixed = jax.lax.stop_gradient(params)
    n = d.count.shape[0]
    zero = jnp.zeros(n)

    def settle(p):
        c, s = train(p), _steps(p, d)
        guess = jnp.broadcast_to(x0[:, None], (x0.shape[0], n))
        start = _steady(c, _pack_voltage(p, x0) + zero, d.throttle)[1]
        out = _solve(p, c, s, d, x0, zero, start, guess)
        excess = _excess(p, d, out.start_voltage[d.seg_first_block])
        out = _solve(p, c, s, d, x0, excess[:, 2], out.current + excess[:, 2], out.guess)
        return out, excess

    out, excess = jax.lax.stop_gradient(settle(fixed))
    c, s = train(params), _steps(params, d)
    first = DIFFERENTIATED_SWEEPS // 2 + 1
    out = _sweeps(params, c, s, d, x0, excess[:, 2], out, first)
    new = _excess(params, d, out.start_voltage[d.seg_first_block])
    out = out._replace(current=out.current + new[:, 2] - excess[:, 2])
    excess = new
    out = _sweeps(params, c, s, d, x0, excess[:, 2], out, DIFFERENTIATED_SWEEPS - first)
    w = out.speed
    return {
        "voltage_v": out.voltage,
        "current_a": out.current,
        "speed_rad_s": w + excess[:, 0],
        "thrust_n": params.propeller.C_t * w**2 + excess[:, 1],
    }


def _excess(params, d: Blocks, V_change) -> jax.Array:
    """Each block's mean spin-up excess ``(n_blocks, 3)``: speed, thrust, current."""
    excess = jax.vmap(lambda V, a, b: _spin_up(params, d, V, a, b))(
        V_change, d.seg_prev, d.seg_throttle
    )  # (n_segments, 3, n_window)
    return jnp.einsum("bj,bqj->bq", d.weights, excess[d.segment])


def block_means(values: np.ndarray, d: Blocks) -> np.ndarray:
    """Means of a sampled column (row 0 the rest row) over every block's samples."""
    v = np.asarray(values, dtype=float)
    return np.array(
        [
            v[s : s + int(c)].mean()
            for s, c in zip(np.asarray(d.start), np.asarray(d.count), strict=True)
        ]
    )
