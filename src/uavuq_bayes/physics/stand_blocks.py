"""The thrust stand on a grid of sample blocks, two time scales apart: pure JAX.

:func:`~uavuq_bayes.physics.quasistatic.simulate_stand` steps the rotor's speed (mechanical
time constant of order 0.1 s) through the whole test, so a long discharge costs some hundred
thousand RK4 steps: too many for a likelihood that NUTS evaluates tens of thousands of times.
Here the same quasi-static equations (motor currents at their rotor-frame steady state) are
split by time scale, the singular-perturbation form of that model:

* **outer, slow**: the cell's states with the rotor at its steady speed ``w*(V, u)`` for the
  present bus voltage and throttle (:func:`steady_speed`, Newton on the torque balance), the
  bus current ``i*(V, u)`` algebraic; one block of constant throttle per step (up to
  ``block`` samples in the spin-up window after a change, up to ``HOLD_S`` after it), the
  current over the block by Heun's predictor-corrector with ``w*`` and ``i*`` linear in the bus
  voltage across the block (one Newton solve per block), and the cell over each half block by
  :func:`_cell_step`: its linear charge exchange exact, its lags exact toward their targets at
  the half's start. The voltage at the block's middle gives the quadratic through start,
  middle and end;
* **inner, fast**: after each throttle change the rotor's spin-up from the old steady speed to
  the new one on the bus voltage at the change (held: the cell's fastest lag, the Ohmic drop's
  ``t_o``, is some 60 times the mechanical time constant), by RK4 over the first ``window``
  samples, every change at once (``vmap``). What the spin-up adds to the steady speed, thrust
  and current (its period means less the steady values) is added to the outer solution; its
  extra charge enters the cell through the blocks' currents (a second outer pass).

Accuracy against :func:`~uavuq_bayes.physics.quasistatic.simulate_stand` at fine steps:
benchmarks/RESULTS.md ("Joint powertrain fit").

Block means: ``speed_rad_s``, ``current_a``, ``thrust_n`` are means of the sample-period means
over each block's samples; ``voltage_v`` the mean of the instantaneous pack voltages at the
block's sample times, linear in time between the block's ends.
"""

from __future__ import annotations

import math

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
    for _ in range(NEWTON_ITERATIONS):  # unrolled: a loop in the block scan costs more
        r, dr = _torque_slope(c, w, V, duty)
        w = jnp.maximum(w - r / dr, 0.0)
    return w


@steady_speed.defjvp
def _steady_speed_jvp(primals, tangents):
    c, V, duty = primals
    w = steady_speed(c, V, duty)
    dr_dw = _torque_slope(c, w, V, duty)[1]
    dr = jax.jvp(lambda p, v, u: _torque(p, w, v, u), primals, tangents)[1]
    # At rest (duty 0) the balance has its root at the boundary: no sensitivity.
    return w, jnp.where(w > 0.0, -dr / dr_dw, 0.0)


def _cell_step(params: pt.PowertrainParams, x, i_bus, h):
    """The cell's states after ``h`` (s) at a held pack current ``i_bus`` (A): the charges'
    linear surface-bulk exchange (A.1)-(A.3) exactly, every lag (A.8) and the temperature
    exactly toward its target at the step's start (exponential Euler)."""
    cell, i = params.battery, i_bus / params.n_parallel
    v_s, v_b = cell.v_s, cell.v_b
    k = (1.0 / v_s + 1.0 / v_b) / cell.t_diffusion
    decay = jnp.exp(-k * h)

    def electrode(q_s, q_b, i_s):  # i_s: current into the surface
        total = q_s + q_b + i_s * h
        dev = (q_b / v_b - q_s / v_s) * decay - i_s / (v_s * k) * (1.0 - decay)
        q_s1 = (total / v_b - dev) / (1.0 / v_s + 1.0 / v_b)
        return q_s1, total - q_s1

    q_s_p, q_b_p = electrode(x[bat.Q_S_P], x[bat.Q_B_P], i)
    q_s_n, q_b_n = electrode(x[bat.Q_S_N], x[bat.Q_B_N], -i)
    lags = slice(bat.V_O, bat.T_B + 1)
    tau = jnp.stack([cell.t_o, cell.t_sp, cell.t_sn, cell.tau_T])
    target = x[lags] + tau * bat.derivatives(cell, x, i)[lags]
    y = target + (x[lags] - target) * jnp.exp(-h / tau)
    return jnp.concatenate([jnp.stack([q_s_p, q_b_p, q_b_n, q_s_n]), y])


def _pack_voltage(params, x):
    return params.n_series * bat.voltage(params.battery, x)


def _steady(c: Train, V, u):
    w = steady_speed(c, V, u)
    return w, _bus_current(c, w, V, u)


def _outer(params: pt.PowertrainParams, d: Blocks, extra_current, x0):
    """Block by block: the cell under the steady current (plus ``extra_current``, the block's
    mean spin-up excess), Heun's predictor-corrector on the current with the steady state
    linear in the bus voltage over the block. Returns per block the pack voltage at its start,
    middle and end, and the steady speed and current at the block's mean voltage."""

    c = train(params)

    def block(carry, inp):
        x, V0 = carry
        u, n, extra = inp
        h = n * d.period
        (w0, i0), (dw, di) = jax.jvp(lambda V: _steady(c, V, u), (V0,), (jnp.ones_like(V0),))
        V1p = _pack_voltage(params, _cell_step(params, x, i0 + extra, h))  # predictor
        i = i0 + extra + 0.5 * di * (V1p - V0)
        x_mid = _cell_step(params, x, i, 0.5 * h)
        x1 = _cell_step(params, x_mid, i, 0.5 * h)
        Vm, V1 = _pack_voltage(params, x_mid), _pack_voltage(params, x1)
        dV = (V0 + 4.0 * Vm + V1) / 6.0 - V0  # Simpson: the mean over the block's time
        return (x1, V1), (V0, Vm, V1, w0 + dw * dV, i0 + di * dV)

    start = (x0, _pack_voltage(params, x0))
    return jax.lax.scan(block, start, (d.throttle, d.count, extra_current))[1]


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
    (default: rested, full). Traceable in ``params`` (jit, vmap, grad)."""
    x0 = bat.initial_state(params.battery) if y0 is None else y0
    zero = jnp.zeros_like(d.count)
    V_change = _outer(params, d, zero, x0)[0][d.seg_first_block]
    excess = jax.vmap(lambda V, a, b: _spin_up(params, d, V, a, b))(
        V_change, d.seg_prev, d.seg_throttle
    )  # (n_segments, 3, n_window)
    per_block = jnp.einsum("bj,bqj->bq", d.weights, excess[d.segment])
    V0, Vm, V1, w, i = _outer(params, d, per_block[:, 2], x0)
    # The quadratic through the three voltages, averaged over the block's sample times j / n.
    n = d.count
    t1, t2 = (n + 1.0) / (2.0 * n), (n + 1.0) * (2.0 * n + 1.0) / (6.0 * n**2)
    voltage = V0 + (4.0 * Vm - 3.0 * V0 - V1) * t1 + 2.0 * (V0 - 2.0 * Vm + V1) * t2
    C_t = params.propeller.C_t
    return {
        "voltage_v": voltage,
        "current_a": i + per_block[:, 2],
        "speed_rad_s": w + per_block[:, 0],
        "thrust_n": C_t * w**2 + per_block[:, 1],
    }


def block_means(values: np.ndarray, d: Blocks) -> np.ndarray:
    """Means of a sampled column (row 0 the rest row) over every block's samples."""
    v = np.asarray(values, dtype=float)
    return np.array(
        [
            v[s : s + int(c)].mean()
            for s, c in zip(np.asarray(d.start), np.asarray(d.count), strict=True)
        ]
    )
