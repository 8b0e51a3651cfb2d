"""The cell state at the prediction time, filtered from the flight so far (extended Kalman filter).

Model (Appendix A with the paper's Eq. 2): between measurements the state follows the battery
equations under the measured current, with Eq. (2)'s independent process noise on ``q_s_p`` and
``q_b_p`` (variance ``sigma_q^2 dt``); each measurement is the terminal voltage plus Gaussian
sensor noise ``sigma_v`` (V). The filter starts from a charged cell whose state of charge is
uncertain with the spread of the registry's ``soc_0`` (its location is for cells of unknown
history; a flight starts from a charge, so the mean here is full charge).

Measurements are used every ``update_dt`` seconds (default 10 s) rather than at the logger's
rate: consecutive 1 Hz voltages add little beyond the sensor-noise average, and the cost is that
of a forecast, not of a replay. The predicted mean follows the logged current in RK4 substeps
of at most 1 s, so the coulombs drawn are those the data show; the covariance is propagated with
a cheaper linearisation over the whole interval. The lag voltages get a small process-noise floor
too: the load's steps between samples leave millivolt errors in them, which the filter should not
explain away as charge.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from uavuq_bayes import datasets, parallel
from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics.integrators import rk4_step
from uavuq_bayes.uncertainty import taxonomy

UPDATE_DT = 10.0  # s, time between measurement updates
SUBSTEP = 1.0  # s, largest RK4 substep of the predicted mean (the logger's usual rate)
FLIGHT_COLUMNS = ("time_s", "current_a", "voltage_v")
# Variance floor of the state (C^2 on the charges, V^2 on the voltages, K^2 on T_b): keeps the
# covariance positive definite where neither noise nor the prior spread reaches.
_FLOOR = jnp.array([1e-6] * 4 + [1e-6] * 3 + [1e-6])


class Flight(eqx.Module):
    """Logged flight data: ``time_s`` (s, increasing), ``current_a`` (A), ``voltage_v`` (V).

    ``current_a[k]`` is the current that flowed over ``(time_s[k-1], time_s[k]]`` and
    ``voltage_v[k]`` the voltage at ``time_s[k]`` (the convention of :mod:`uavuq_bayes.datasets`).
    """

    time_s: jax.Array
    current_a: jax.Array
    voltage_v: jax.Array


def read_flight(path: str | Path) -> Flight:
    """Read and validate a flight log (``time_s, current_a, voltage_v``; a battery data file)."""
    frame = datasets.load_battery(path)
    if len(frame) < 2:
        raise InputError(f"{path}: a flight log needs at least two rows")
    return Flight(*(jnp.asarray(frame[c].to_numpy(dtype=float)) for c in FLIGHT_COLUMNS))


def _prior(params: bat.BatteryParams):
    """Mean and covariance of the state at the start of a flight (full charge, soc spread)."""
    sigma_soc = float(taxonomy.get("soc_0").prior().base_dist.scale)
    mean = bat.initial_state(params, 1.0)
    d_soc = jax.jacfwd(lambda s: bat.initial_state(params, s))(1.0)
    return mean, sigma_soc**2 * jnp.outer(d_soc, d_soc) + jnp.diag(_FLOOR)


def _rk4(params, x, currents, h):
    """Classical RK4 steps of ``h`` (s), one per entry of ``currents`` (A, held over the step)."""

    def f(y, i):
        return bat.derivatives(params, y, i)

    def sub(y, i):
        return rk4_step(lambda x: f(x, i), y, h), None

    return jax.lax.scan(sub, x, currents)[0]


def _grid(flight: Flight, t_pred: float, update_dt: float):
    """The update grid from the first logged time to ``t_pred``.

    Each interval is cut into ``n_sub`` substeps (at most ``SUBSTEP`` long), each with the mean
    logged current over it (from the running charge integral, so the coulombs are the log's;
    each logged current is the one that flowed since the previous sample, held over that
    interval: a trapezoid would smear each step of the load over one sample);
    the measured voltage is read at the interval's end (linear between logged samples). The
    grid is padded with masked intervals to the length the whole log would need, so every
    ``t_pred`` of one log shares one compilation. Returns ``(h, currents (n, n_sub), voltage,
    valid)`` with ``h (n,)`` the substep lengths.
    """
    t = np.asarray(flight.time_s)
    i = np.asarray(flight.current_a)
    n = max(1, math.ceil((t_pred - t[0]) / update_dt - 1e-9))
    n_max = max(n, math.ceil((t[-1] - t[0]) / update_dt - 1e-9))
    n_sub = max(1, math.ceil(update_dt / SUBSTEP - 1e-9))
    times = np.linspace(t[0], t_pred, n * n_sub + 1)
    # current_a[k] flowed over (time_s[k-1], time_s[k]] (uavuq_bayes.datasets' convention).
    charge = np.concatenate([[0.0], np.cumsum(np.diff(t) * i[1:])])
    currents = (np.diff(np.interp(times, t, charge)) / np.diff(times)).reshape(n, n_sub)
    h = np.full(n, (t_pred - t[0]) / (n * n_sub))
    voltage = np.interp(times[n_sub::n_sub], t, np.asarray(flight.voltage_v))
    pad = n_max - n
    valid = np.concatenate([np.ones(n, bool), np.zeros(pad, bool)])
    return (
        np.pad(h, (0, pad)),
        np.pad(currents, ((0, pad), (0, 0))),
        np.pad(voltage, (0, pad)),
        valid,
    )


class StateBelief(eqx.Module):
    """Gaussian belief about the cell state at time ``t`` (s): ``mean (n, 8)``, ``cov (n, 8, 8)``.

    One row per posterior draw: the filtered state depends on the parameters it was filtered with.
    """

    t: float
    mean: jax.Array
    cov: jax.Array


def filter_states(
    params: bat.BatteryParams,
    flight: Flight,
    t_pred: float,
    draws: dict,
    *,
    update_dt: float = UPDATE_DT,
    source: str = "flight data",
) -> StateBelief:
    """The filtered state at ``t_pred`` (s) for each posterior draw.

    ``draws`` maps ``q_mobile``, ``R_o``, ``sigma_v``, ``sigma_q_sp``, ``sigma_q_bp`` to ``(n,)``
    arrays. Uses the data from the first logged time up to ``t_pred``, which must lie within
    the log.
    """
    t = np.asarray(flight.time_s)
    if not t[0] < t_pred <= t[-1]:
        raise InputError(
            f"{source}: t_pred = {t_pred:g} s lies outside the logged data ({t[0]:g} to {t[-1]:g} s)"
        )
    if not update_dt > 0:
        raise InputError(f"update interval must be positive, got {update_dt:g}")
    grid = tuple(jnp.asarray(a) for a in _grid(flight, t_pred, update_dt))
    names = ("q_mobile", "R_o", "sigma_v", "sigma_q_sp", "sigma_q_bp")
    # The draws are spread over the cores the process exposes (uavuq_bayes.parallel).
    batch, n = parallel.shard_rows({k: jnp.asarray(draws[k]) for k in names})
    mean, cov = _filter_batch(params, grid, batch)
    return StateBelief(float(t_pred), mean[:n], cov[:n])


@eqx.filter_jit
def _filter_batch(params, grid, draws):
    def one(d):
        cell = dataclasses.replace(params, q_mobile=d["q_mobile"], R_o=d["R_o"])
        return _filter(cell, grid, d["sigma_v"], d["sigma_q_sp"], d["sigma_q_bp"])

    return jax.vmap(one)(draws)


def _filter(params, grid, sigma_v, sigma_q_sp, sigma_q_bp):
    """EKF over the update grid; returns the final mean ``(8,)`` and covariance ``(8, 8)``.

    The mean follows the logged current substep by substep; the covariance is propagated with
    the Jacobian of two RK4 steps over the interval at its mean current (a cheap linearisation,
    accurate for the Ohmic lag, the fastest mode, at the default 10 s interval).
    """
    q_rate = (
        jnp.zeros(len(bat.STATE_NAMES))
        .at[bat.Q_S_P]
        .set(sigma_q_sp**2)
        .at[bat.Q_B_P]
        .set(sigma_q_bp**2)
    )
    eye = jnp.eye(len(bat.STATE_NAMES))

    def step(carry, inp):
        x, p = carry
        h, currents, y_k, valid = inp
        dt = h * currents.shape[0]
        x_pred = _rk4(params, x, currents, h)
        mean_i = jnp.mean(currents)
        f_mat = jax.jacfwd(lambda y: _rk4(params, y, jnp.full(2, mean_i), dt / 2))(x)
        p = f_mat @ p @ f_mat.T + jnp.diag(q_rate * dt + _FLOOR * dt)  # Eq. (2): q dt
        v, g = jax.value_and_grad(lambda y: bat.voltage(params, y))(x_pred)
        s = g @ p @ g + sigma_v**2
        gain = p @ g / s
        x_new = x_pred + gain * (y_k - v)
        i_kg = eye - jnp.outer(gain, g)
        # Joseph form: stays symmetric positive definite in float64 over long logs.
        p_new = i_kg @ p @ i_kg.T + sigma_v**2 * jnp.outer(gain, gain)
        # Padding intervals leave the belief as it is.
        return (jnp.where(valid, x_new, x), jnp.where(valid, p_new, p)), None

    x0, p0 = _prior(params)
    (x, p), _ = jax.lax.scan(step, (x0, p0), grid)
    return x, p
