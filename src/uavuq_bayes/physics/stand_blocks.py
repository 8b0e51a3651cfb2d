"""The thrust stand on a grid of sample blocks, two time scales apart: pure JAX.

:func:`~uavuq_bayes.physics.quasistatic.simulate_stand` steps the rotor's speed (mechanical
time constant of order 0.1 s) through the whole test, so a long discharge costs some hundred
thousand RK4 steps: too many for a likelihood that NUTS evaluates tens of thousands of times.
Here the same quasi-static equations (motor currents at their rotor-frame steady state) are
split by time scale, the singular-perturbation form of that model:

* **outer, slow**: the cell's states with the rotor at its steady speed ``w*(V, u)`` for the
  present bus voltage and throttle (:func:`steady_speed`, Newton on the torque balance), the
  bus current ``i*(V, u)`` algebraic; one block of up to ``block`` samples of constant
  throttle per step, the current over the block by Heun's predictor-corrector and the cell
  integrated by RK4 under it (``n_rk`` steps per half block, the voltage at the block's
  middle for the quadratic through start, middle and end);
* **inner, fast**: after each throttle change the rotor's spin-up from the old steady speed to
  the new one on the bus voltage at the change (held: the cell's fastest lag, the Ohmic drop's
  ``t_o``, is some 60 times the mechanical time constant), by RK4 over the first ``window``
  samples, every change at once (``vmap``). What the spin-up adds to the steady speed, thrust
  and current (its period means less the steady values) is added to the outer solution; its
  extra charge enters the cell through the blocks' currents (a second outer pass).

Accuracy against :func:`~uavuq_bayes.physics.quasistatic.simulate_stand` at fine steps:
tests/physics/test_stand_blocks.py and benchmarks/RESULTS.md.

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
from uavuq_bayes.physics import quasistatic as qs

NEWTON_ITERATIONS = 8
BATTERY_MAX_STEP_S = 5.0  # s, longest RK4 step of the cell (its fastest lag t_o is about 6 s)
WINDOW_S = 1.0  # s after a throttle change integrated by the inner solution
INNER_MAX_STEP_S = 0.005  # s, longest RK4 step of the spin-up


class Blocks(eqx.Module):
    """One stand test cut into blocks: runs of at most ``block`` samples of one throttle.

    Block ``b`` holds samples ``start[b] .. start[b] + count[b] - 1`` (1-based sample ``k``:
    the period ``(t_{k-1}, t_k]``); ``segment[b]`` is its run of constant throttle,
    ``offset[b]`` the place of its first sample in that run. The inner solution of segment
    ``s`` starts at ``t = (seg_start[s] - 1) T`` from the steady state of ``seg_prev[s]``.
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
    n_rk: int = eqx.field(static=True)  # RK4 steps of the cell per half block
    n_window: int = eqx.field(static=True)  # samples of the inner solution
    n_sub: int = eqx.field(static=True)  # inner RK4 steps per sample


def blocks(throttle: np.ndarray, period: float, block: int) -> Blocks:
    """:class:`Blocks` of a test whose sample ``k >= 1`` has ``throttle[k]`` over ``(t_{k-1},
    t_k]`` (row 0 the stand at rest): runs of constant throttle cut into blocks of ``block``
    samples, the first sample of each run a block of its own (it holds the throttle change)."""
    u = np.asarray(throttle, dtype=float)[1:]
    change = np.flatnonzero(np.diff(u) != 0.0) + 1
    seg_starts = np.concatenate([[0], change])  # 0-based in u
    seg_ends = np.concatenate([change, [u.size]])
    n_window = max(1, math.ceil(WINDOW_S / period - 1e-9))
    n_sub = max(1, math.ceil(period / INNER_MAX_STEP_S - 1e-9))
    starts, counts, segs, offsets = [], [], [], []
    first_block = []
    for s, (a, e) in enumerate(zip(seg_starts, seg_ends, strict=True)):
        first_block.append(len(starts))
        edges = [a, a + 1, *range(a + 1 + block, e, block), e]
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
    longest = float(counts.max()) * period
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
        n_rk=max(1, math.ceil(0.5 * longest / BATTERY_MAX_STEP_S - 1e-9)),
        n_window=n_window,
        n_sub=n_sub,
    )


def _torque(params: pt.PowertrainParams, w, V, duty):
    m = pt.loaded_motor(params)
    i_q, _ = qs.steady_currents(params, w, V, duty)
    return 1.5 * mot.K1 * m.k_e * i_q - m.B * w - params.propeller.C_q * w * jnp.abs(w)


@jax.custom_jvp
def steady_speed(params: pt.PowertrainParams, V, duty) -> jax.Array:
    """Steady rotor speed (rad/s) at bus ``V`` and throttle ``duty``: Newton on the torque
    balance from the root of its quadratic without the inductance (as
    :func:`~uavuq_bayes.physics.powertrain.steady_speed`, which bisects). Differentiated by the
    implicit function theorem, not through the iterations."""
    m = pt.loaded_motor(params)
    ke1 = mot.K1 * m.k_e
    u = duty * esc_mod.fundamental_phase_voltage(params.esc, V, 1.0)
    c_q = params.propeller.C_q
    b = m.B + 1.5 * ke1**2 / m.R_s
    c = jnp.maximum(1.5 * ke1 * u.real / m.R_s, 0.0)
    w0 = 2.0 * c / (b + jnp.sqrt(b**2 + 4.0 * c_q * c))

    def newton(_, w):
        r, dr = jax.jvp(lambda w: _torque(params, w, V, duty), (w,), (jnp.ones_like(w),))
        return jnp.maximum(w - r / dr, 0.0)

    return jax.lax.fori_loop(0, NEWTON_ITERATIONS, newton, w0)


@steady_speed.defjvp
def _steady_speed_jvp(primals, tangents):
    params, V, duty = primals
    w = steady_speed(params, V, duty)
    dr_dw = jax.jvp(lambda w: _torque(params, w, V, duty), (w,), (jnp.ones_like(w),))[1]
    dr = jax.jvp(lambda p, v, u: _torque(p, w, v, u), primals, tangents)[1]
    # At rest (duty 0) the balance has its root at the boundary: no sensitivity.
    return w, jnp.where(w > 0.0, -dr / dr_dw, 0.0)


def _cell_rk4(params: pt.PowertrainParams, x, i_bus, h, n: int):
    """The cell's states after ``h`` (s) at a held pack current ``i_bus`` (A), ``n`` RK4 steps."""
    cell, i = params.battery, i_bus / params.n_parallel
    dt = h / n

    for _ in range(n):  # a few steps: unrolled, a nested loop costs more than it saves
        k1 = bat.derivatives(cell, x, i)
        k2 = bat.derivatives(cell, x + 0.5 * dt * k1, i)
        k3 = bat.derivatives(cell, x + 0.5 * dt * k2, i)
        k4 = bat.derivatives(cell, x + dt * k3, i)
        x = x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x


def _pack_voltage(params, x):
    return params.n_series * bat.voltage(params.battery, x)


def _outer(params: pt.PowertrainParams, d: Blocks, extra_current, x0):
    """Block by block: the cell under the steady current (plus ``extra_current``, the block's
    mean spin-up excess). Returns per block the pack voltage at its start, middle and end, and
    the steady speed and current at the block's mean voltage."""

    def block(x, inp):
        u, n, extra = inp
        h = n * d.period
        V0 = _pack_voltage(params, x)
        i0 = qs.bus_current(params, steady_speed(params, V0, u), V0, u) + extra
        V1p = _pack_voltage(params, _cell_rk4(params, x, i0, h, 1))  # predictor
        i1 = qs.bus_current(params, steady_speed(params, V1p, u), V1p, u) + extra
        i = 0.5 * (i0 + i1)
        x_mid = _cell_rk4(params, x, i, 0.5 * h, d.n_rk)
        x1 = _cell_rk4(params, x_mid, i, 0.5 * h, d.n_rk)
        Vm, V1 = _pack_voltage(params, x_mid), _pack_voltage(params, x1)
        V_mean = (V0 + 4.0 * Vm + V1) / 6.0  # Simpson: the mean over the block's time
        w = steady_speed(params, V_mean, u)
        return x1, (V0, Vm, V1, w, qs.bus_current(params, w, V_mean, u))

    return jax.lax.scan(block, x0, (d.throttle, d.count, extra_current))[1]


def _spin_up(params: pt.PowertrainParams, d: Blocks, V, u_prev, u):
    """Period means over the first ``n_window`` samples after a change from the steady state
    of ``u_prev`` to throttle ``u`` on a held bus ``V``, less the steady values at ``u``:
    ``(speed, thrust, current)``, each ``(n_window,)``."""
    h = d.period / d.n_sub
    C_t = params.propeller.C_t
    J = pt.loaded_motor(params).J

    def f(y):
        w = y[0]
        return jnp.stack(
            [
                _torque(params, w, V, u) / J,
                w,
                C_t * w * jnp.abs(w),
                qs.bus_current(params, w, V, u),
            ]
        )

    def rk4(y, _):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4), None

    def sample(y, _):
        y1 = jax.lax.scan(rk4, y, None, length=d.n_sub)[0]
        return y1, y1[1:] - y[1:]

    w0 = steady_speed(params, V, u_prev)
    y0 = jnp.stack([w0, 0.0 * w0, 0.0 * w0, 0.0 * w0])
    means = jax.lax.scan(sample, y0, None, length=d.n_window)[1] / d.period
    w_inf = steady_speed(params, V, u)
    steady = jnp.stack([w_inf, C_t * w_inf**2, qs.bus_current(params, w_inf, V, u)])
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
