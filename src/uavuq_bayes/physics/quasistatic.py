"""The coupled powertrain on a thrust stand, quasi-static in the motor's currents: pure JAX.

A thrust-stand test (a throttle schedule held over each sample period) of one rotor's train
fed by its pack (:class:`~uavuq_bayes.physics.powertrain.PowertrainParams` with a battery,
``n_series`` by ``n_parallel`` cells). The motor's electrical time constant (``L_M / R_s``, a
fraction of a millisecond) is far below everything sampled, so its currents are taken at their
rotor-frame steady state for the present speed, bus voltage and throttle (the phasor balance of
:func:`~uavuq_bayes.physics.powertrain.steady_speed`, solved for the currents at a given speed);
the rotor's speed (mechanical time constant of order 0.1 s) and the cell's states stay
dynamic::

    I = (U - K1 k_e w) / (R + j p w L_M),       U = duty u_1(V),  R = R_s + R_on
    J dw/dt = 3/2 K1 k_e Re(I) - B w - C_q w^2,  J = J_rotor + J_propeller
    i_bus = (3/2 Re(U conj(I)) + P_sw) / V,      V = n_s V_cell(x),  dx/dt = f(x, i_bus / n_p)

Between throttle changes the speed settles on the steady state, so the model is the rotor-frame
(``DQ``) powertrain with its electrical transient removed: no stiffness, steps limited by the
mechanical time constant. Accumulators give exact period means of the speed, the thrust ``C_t
w^2`` and the bus current, the quantities a stand logs. Classical RK4, ``n_sub`` steps per
period, in one ``lax.scan``: traceable in the parameters (jit, vmap, grad).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import esc as esc_mod
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.physics.integrators import rk4_step

OMEGA, INT_OMEGA, INT_THRUST, CHARGE = range(4)  # speed, its integral, thrust and charge integrals
BATTERY = slice(4, 4 + len(bat.STATE_NAMES))


def steady_currents(params: pt.PowertrainParams, speed, V, duty):
    """Rotor-frame steady currents ``(i_q, i_d)`` (A) at ``speed`` (rad/s), bus ``V``, throttle
    ``duty``."""
    m = pt.loaded_motor(params)
    u = duty * esc_mod.fundamental_phase_voltage(params.esc, V, 1.0)
    x_l = m.pole_pairs * speed * m.L_M
    e = u - mot.K1 * m.k_e * speed
    z2 = m.R_s**2 + x_l**2
    return (e.real * m.R_s + e.imag * x_l) / z2, (e.imag * m.R_s - e.real * x_l) / z2


def bus_current(params: pt.PowertrainParams, speed, V, duty) -> jax.Array:
    """Current (A) into the ESC from a bus at ``V`` with the currents at their steady state."""
    i_q, i_d = steady_currents(params, speed, V, duty)
    u = duty * esc_mod.fundamental_phase_voltage(params.esc, V, 1.0)
    s = i_q**2 + i_d**2
    abs_sum = jnp.where(s > 0.0, 6.0 / jnp.pi * jnp.sqrt(jnp.where(s > 0.0, s, 1.0)), 0.0)
    p_in = 1.5 * (u.real * i_q + u.imag * i_d)
    return (p_in + esc_mod.switching_loss(params.esc, V, abs_sum)) / V


def initial_state(params: pt.PowertrainParams, soc=1.0) -> jax.Array:
    """Rotor at rest, integrals at zero, cells rested at ``soc``."""
    return jnp.concatenate([jnp.zeros(4), bat.initial_state(params.battery, soc)])


def pack_voltage(params: pt.PowertrainParams, y: jax.Array) -> jax.Array:
    return params.n_series * bat.voltage(params.battery, y[BATTERY])


def derivatives(params: pt.PowertrainParams, y: jax.Array, duty) -> jax.Array:
    """``dy/dt`` of ``[w, int w, int C_t w^2, Q, cell state]`` at throttle ``duty``."""
    m = pt.loaded_motor(params)
    w = y[OMEGA]
    V = pack_voltage(params, y)
    i_q, _ = steady_currents(params, w, V, duty)
    torque = 1.5 * mot.K1 * m.k_e * i_q - m.B * w - params.propeller.C_q * w * jnp.abs(w)
    i_bus = bus_current(params, w, V, duty)
    head = jnp.stack([torque / m.J, w, params.propeller.C_t * w * jnp.abs(w), i_bus])
    return jnp.concatenate(
        [head, bat.derivatives(params.battery, y[BATTERY], i_bus / params.n_parallel)]
    )


@eqx.filter_jit
def simulate_stand(params: pt.PowertrainParams, throttle, period: float, n_sub: int, y0=None):
    """A stand test: ``throttle[k]`` (k >= 1) held over ``(t_{k-1}, t_k]``, ``t_k = k period``.

    Returns ``time_s, throttle, voltage_v`` (pack, at ``t_k``), ``current_a``, ``speed_rad_s``,
    ``thrust_n`` (means over the period ending at ``t_k``; row 0: the state at rest, zeros) and
    ``state`` (at every ``t_k``). ``y0`` defaults to :func:`initial_state`. Compiled once per
    ``period``, ``n_sub`` and shape (Python floats among the parameters are static: pass arrays
    to trace them).
    """
    throttle = jnp.asarray(throttle, dtype=jnp.float64)
    y0 = initial_state(params) if y0 is None else y0
    h = period / n_sub

    def rk4(y, duty):
        return rk4_step(lambda x: derivatives(params, x, duty), y, h), None

    def sample(y, duty):
        y1 = jax.lax.scan(rk4, y, jnp.broadcast_to(duty, (n_sub,)))[0]
        return y1, y1

    ys = jax.lax.scan(sample, y0, throttle[1:])[1]
    ys = jnp.concatenate([y0[None], ys])
    d = jnp.diff(ys, axis=0) / period
    zero = jnp.zeros(1)
    return {
        "time_s": jnp.arange(throttle.shape[0]) * period,
        "throttle": throttle,
        "voltage_v": jax.vmap(lambda y: pack_voltage(params, y))(ys),
        "current_a": jnp.concatenate([zero, d[:, CHARGE]]),
        "speed_rad_s": jnp.concatenate([zero, d[:, INT_OMEGA]]),
        "thrust_n": jnp.concatenate([zero, d[:, INT_THRUST]]),
        "state": ys,
    }
