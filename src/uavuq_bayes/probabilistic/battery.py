"""Battery calibration model: discharge curves explained by the electrochemistry cell (App. A).

Generative story, top to bottom in :func:`battery_model`:

1. ``q_mobile`` and ``R_o`` from their registry priors (log-normal about the datasheet
   values); every other cell parameter is fixed (``fixed``: the user's parameter file, else
   the defaults; never a generator's truth). The cell starts rested and fully charged.
2. The noise-free trajectory under the measured current (:func:`block_voltage`).
3. Eq. (2) process noise ``sigma_q_sp``, ``sigma_q_bp`` on the positive-electrode charges,
   the current sensor's noise ``sigma_i`` through the Ohmic drop (a setting of the data, not
   calibrated: :func:`~uavuq_bayes.probabilistic.battery_blocks.prepare`) and voltage-sensor
   noise ``sigma_v``: the observed block means ``voltage_v`` are distributed as
   :class:`BlockKalman`, whose density is the Kalman-filter marginal likelihood.

**Likelihood: an extended Kalman filter on 10 s block means.** The charge exchange
(A.1)-(A.3) is linear in the charges, so the deviations ``d = (dq_s_p, dq_b_p)`` that Eq. (2)'s
shocks cause obey a linear SDE with constant coefficients; its exact transition and covariance
over each block are computed once from the data's sample times (Van Loan;
:mod:`~uavuq_bayes.probabilistic.battery_blocks`). The voltage sees
the deviation through the equilibrium potential of the positive surface (A.6), nonlinear in
``dq_s_p`` (:class:`CellVoltage`): the filter evaluates it and its slope at each block's
*predicted* deviation (an extended Kalman filter), not at the noise-free path, as a cubic
Taylor polynomial about the path (its derivatives in closed form outside the filter's loop;
within 20 uV of (A.6) over +-10 C of ``q_s_p``, where the linearisation at the path is off by
over 100 uV). The 1 Hz samples are averaged in blocks of :data:`BLOCK` samples: the filter
state carries the block mean of ``dq_s_p`` (exactly, with its covariance), so the observation
of a block is ``mean(V) + dV(d_mean) + e``, ``e ~ N(0, sigma_v^2 / n)``; the sequential part of
the filter is then a few hundred steps of 3x3 algebra instead of thousands. Latent non-centred
increments would put some 700 more dimensions into NUTS. The distribution's batch is the
blocks: ``log_prob`` gives each block's ``log p(y_b | y_<b)``, whose sum is the joint density.
tests/probabilistic/ checks the filter with a linear voltage against the dense Gaussian of the
block means. The block-mean voltage is the voltage at the block-mean state (charges and the
Ohmic lag are linear and averaged exactly from 1 Hz; the overpotential and temperature lags,
slow, on the block grid): against diffrax at rtol 1e-10 it is within 0.2 mV of the averaged
1 Hz voltage (0.06 mV across current steps), against progpy within 0.05 mV rms.

**The current sensor's noise.** The mean path follows the recorded current; the cell drew the
true one, which differs by the sensor's error ``e_k ~ N(0, sigma_i^2)`` per sample. Through
the Ohmic drop ``R_o i_o`` the voltage carries ``-R_o u``, ``u`` the error lagged by ``t_o``
(about 6 s): correlated over a few samples, so it does not average out in a block as white
noise would, and at a small ``sigma_v`` it is most of the noise a block holds
(benchmarks/RESULTS.md, "SBC"). The filter carries ``u`` at the block's end as a third state
beside the charge deviations, with its exact block transition and (end, mean) covariance.
The error's integral moves the charges far less than Eq. (2)'s random walk and is left out
(:mod:`~uavuq_bayes.probabilistic.battery_blocks`); the overpotential and temperature lags
(46 s and longer) stay on the recorded current.

**Where the filter is used.** Near end of discharge ``dV/dq_s_p`` grows fifty-fold. Blocks
after the measured charge delivered since the start exceeds :data:`CHARGE_FRACTION` of the
datasheet ``q_mobile`` (``fixed.q_mobile``, not the calibrated one) are not used: at 2 A that
is where the loaded voltage passes 3.4 V. With the filter linearised at the noise-free path
the knee gave tens of mV of error and an overconfident q_mobile posterior; the extended
filter's use of the knee is measured in benchmarks/RESULTS.md ("SBC").

Parameters enter the physics through :class:`~uavuq_bayes.physics.battery.BatteryParams`; the
Butler-Volmer targets of the lagged overpotentials come from
:func:`~uavuq_bayes.physics.battery.derivatives` (``x + tau dx/dt``) so that the law lives in
one place.
"""

from __future__ import annotations

import dataclasses
import json
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist
from numpyro import handlers
from numpyro.infer.reparam import Reparam

from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import recurrences
from uavuq_bayes.probabilistic.battery_blocks import (  # noqa: F401 (the model's data, re-exported)
    BLOCK,
    CHARGE_FRACTION,
    SIGMA_I,
    BatteryData,
    charge_matrix,
    prepare,
)
from uavuq_bayes.probabilistic.sites import sample
from uavuq_bayes.uncertainty.taxonomy import get

CALIBRATED = ("q_mobile", "R_o")
NOISE = ("sigma_v", "sigma_q_sp", "sigma_q_bp")
PARAMETER_NAMES = CALIBRATED + NOISE
_EDGE = 1e-9  # mole fractions held inside (0, 1) past end of discharge, where no data lie


def _experiment_voltage(params: bat.BatteryParams, d: dict, soc=1.0):
    """Block-mean voltage (V) and state ``(M, 8)`` along the noise-free path, one experiment
    that starts rested at state of charge ``soc``."""
    x0 = bat.initial_state(params, soc)
    lo, hi = _EDGE * params.q_s_max, (1.0 - _EDGE) * params.q_s_max
    q_s_p = jnp.clip(x0[bat.Q_S_P] + d["dq_s_p"], lo, hi)
    q_s_n = jnp.clip(x0[bat.Q_S_N] + d["dq_s_n"], lo, hi)
    q_b_p = x0[bat.Q_S_P] + x0[bat.Q_B_P] + d["moved"] - q_s_p
    q_b_n = x0[bat.Q_S_N] + x0[bat.Q_B_N] - d["moved"] - q_s_n
    v_o = params.R_o * d["i_o"]
    zero = jnp.zeros_like(q_s_p)
    state = jnp.stack([q_s_p, q_b_p, q_b_n, q_s_n, zero, zero, zero, zero + params.T_ambient])
    rates = bat.derivatives(params, state, d["current"])
    # (A.8) lag targets per kelvin: the overpotentials are proportional to temperature (A.7).
    g_p = params.t_sp * rates[bat.V_ETA_P] / params.T_ambient
    g_n = params.t_sn * rates[bat.V_ETA_N] / params.T_ambient

    def lag(tau):
        # Exact over held targets: the previous block's until this block's current starts,
        # y1 = c_y y + c_before target_before + c_now target. Coefficients from the (fixed)
        # time constants and sample times, outside the recurrence.
        a_before, a_lead = jnp.exp(-(d["dt"] - d["lead"]) / tau), jnp.exp(-d["lead"] / tau)
        return a_lead * a_before, a_lead * (1.0 - a_before), 1.0 - a_lead

    def previous(x, first):
        return jnp.concatenate([jnp.reshape(first, (1,)), x[:-1]])

    # Targets of the overpotential lags per kelvin of the cell temperature (the carry).
    c_p, b_p, n_p = lag(params.t_sp)
    c_n, b_n, n_n = lag(params.t_sn)
    c_t, b_t, n_t = lag(params.tau_T)
    target_p = b_p * previous(g_p, g_p[0]) + n_p * g_p
    target_n = b_n * previous(g_n, g_n[0]) + n_n * g_n
    # Temperature target T_ambient + heat * current, heat = tau_T eta / m_C.
    ambient = (b_t + n_t) * params.T_ambient
    current_t = (b_t * previous(d["current"], 0.0) + n_t * d["current"]) * params.tau_T / params.m_C
    # From block to block (v_p, v_n, temp) move by one affine map, the heat taken at the
    # lags' mean over the block (a slow lag's block mean to second order): v_p1 = c_p v_p +
    # temp target_p, likewise v_n1, temp1 = c_t temp + ambient + current_t (v_o + (v_p + v_p1
    # + v_n + v_n1) / 2); values at the block centre. Composed as a prefix of those maps.
    half = 0.5 * current_t
    m = ((c_p, zero, target_p), (zero, c_n, target_n),
         (half * (1.0 + c_p), half * (1.0 + c_n), c_t + half * (target_p + target_n)))  # fmt: skip
    # The start, rested at T_ambient, folded into the first block's offset.
    first = jnp.where(jnp.arange(zero.shape[0]) == 0, params.T_ambient, 0.0)
    b = (first * target_p, first * target_n, ambient + current_t * v_o + first * m[2][2])
    v_p, v_n, temp = recurrences.affine_system(m, b)
    x = jnp.stack([q_s_p, q_b_p, q_b_n, q_s_n, v_o, v_p, v_n, temp])
    return bat.voltage(params, x), x.T


class CellVoltage(eqx.Module):
    """Block-mean voltage of the cell as a function of the Eq. (2) deviation of ``q_s_p``.

    The noise acts on the positive-electrode charges only, and of them the voltage (A.7) sees
    ``q_s_p`` through the equilibrium potential ``V_U_p`` (A.6); the negative electrode and
    the lagged overpotentials stay on the noise-free path (the overpotential's own dependence
    on ``x_p`` is some fifty times weaker at these currents). So the voltage at ``q_s_p + dq``
    is the noise-free one plus ``V_U_p(q_s_p + dq) - V_U_p(q_s_p)`` at the block's noise-free
    temperature, taken as its cubic Taylor polynomial about the path: what the extended
    Kalman filter relinearises at every block's predicted deviation. The Ohmic drop sees the
    lagged current-sensor error ``u`` linearly: ``-R_o u`` (:attr:`ohmic`).
    """

    params: bat.BatteryParams
    q_s_p: jax.Array  # (E, M) C, noise-free block-mean q_s_p
    temperature: jax.Array  # (E, M) K

    @property
    def ohmic(self) -> jax.Array:
        """V/A, the voltage's change per ampere of the lagged current error (``-R_o``)."""
        return -self.params.R_o

    def blocks(self) -> tuple[jax.Array, ...]:
        """Per-block inputs of :meth:`change`: the first three derivatives of ``V_U_p`` in
        ``q_s_p`` (V/C, V/C^2, V/C^3) at the noise-free path, ``(E, M)`` each.

        In closed form, with ``x = q_s_p / q_s_max`` and ``y = 2x - 1``: the Redlich-Kister sum
        of (A.6) is ``Q(y) / F``, ``Q(y) = sum_k A_k [(1 + k/2) y^(k+1) - (k/2) y^(k-1)]`` (a
        polynomial), and the Nernst term is ``RT/F [log(1 - x) - log(x)]``.
        """
        p = self.params
        x = jnp.clip(self.q_s_p / p.q_s_max, _EDGE, 1.0 - _EDGE)
        a = jnp.asarray(p.A_p)
        k = jnp.arange(a.shape[0])
        q = jnp.zeros(a.shape[0] + 1).at[1:].add(a * (1 + k / 2)).at[:-2].add(-(a * k / 2)[1:])
        rt_f = bat.R_GAS * self.temperature / bat.FARADAY
        nernst = (
            -1.0 / (1.0 - x) - 1.0 / x,
            -1.0 / (1.0 - x) ** 2 + 1.0 / x**2,
            -2.0 / (1.0 - x) ** 3 - 2.0 / x**3,
        )
        out = []
        for m, n_m in enumerate(nernst, start=1):
            q_m = jnp.polyval(jnp.polyder(q[::-1], m), 2.0 * x - 1.0)
            out.append((rt_f * n_m + 2.0**m * q_m / bat.FARADAY) / p.q_s_max**m)
        return tuple(out)

    def change(self, block, dq):
        """``V(q_s_p + dq) - V(q_s_p)`` (V) and its derivative in ``dq`` (V/C), elementwise:
        the cubic Taylor polynomial about the noise-free path."""
        u1, u2, u3 = block
        return dq * (u1 + dq * (u2 / 2.0 + dq * u3 / 6.0)), u1 + dq * (u2 + dq * u3 / 2.0)

    def linear(self) -> LinearVoltage:
        """The linearisation about the noise-free path (``dq = 0``)."""
        slope = self.change(self.blocks(), jnp.zeros_like(self.q_s_p))[1]
        return LinearVoltage(slope, self.ohmic)


class LinearVoltage(eqx.Module):
    """``V = mean + slope dq + ohmic u``: a voltage linear in the deviations (the Kalman
    filter's case)."""

    slope: jax.Array  # (E, M) V/C
    ohmic: jax.Array  # V/A

    def blocks(self) -> tuple[jax.Array, ...]:
        return (self.slope,)

    def change(self, block, dq):
        (slope,) = block
        return slope * dq, slope


# The model's heavy pieces are compiled as units (``jax.jit``; inlined under an outer jit), so
# that numpyro's eager traces of the model (site discovery, starting point) compile a few
# functions instead of hundreds of one-op kernels (benchmarks/RESULTS.md, "Fit").
@jax.jit
def block_voltage(params: bat.BatteryParams, data: BatteryData):
    """Noise-free block-mean voltage (V), ``(E, M)``, and the cell's :class:`CellVoltage`."""
    names = ("dq_s_p", "dq_s_n", "moved", "i_o", "current", "dt", "lead")
    fields = {k: getattr(data, k) for k in names}
    mean, state = jax.vmap(lambda d: _experiment_voltage(params, d))(fields)
    return mean, CellVoltage(params, state[..., bat.Q_S_P], state[..., bat.T_B])


def _filter(y, mean, blocks, var_e, k, k_i, data_e, change):
    """Extended Kalman filter of one experiment's block means ``y``: ``log p(y_b | y_<b)``.

    The state is ``m = (d_end, u_end)``, the charge deviation and the lagged current error at
    the block's end, with covariance ``P``. Each block predicts ``(d_end, d_mean) = A d``
    (``A = [Phi; g]``, covariance ``A P_dd A' + k``) and ``(u_end, u_mean) = (a, c) u``
    (covariance ``(a, c) P_uu (a, c)' + k_i``), exactly, for both are linear; the two noise
    sources are independent, so the blocks' cross-covariance is ``A P_du (a, c)``. It observes
    ``y = mean + change(d_mean) + ohmic u_mean + e``, linearised at the predicted ``d_mean``:
    ``y_hat = mean + change(mu) + ohmic c u``, ``h = change'(mu)``. For a ``change`` linear in
    ``d_mean`` this is the exact Kalman filter. Written out in the scalar entries of ``m``,
    ``P`` (symmetric) and the predicted covariance instead of matrix products: the same
    algebra, but XLA fuses a step into a few loops instead of a dozen tiny matrix kernels.
    With ``k_i = 0`` the current error stays exactly 0 and every other entry is computed as
    without it. Padding blocks (after the last real one) run on, finite, and are dropped.
    """
    phi, g, phi_i, g_i, ohmic, real = data_e
    ins = (
        y, mean, var_e, phi[:, 0, 0], phi[:, 0, 1], phi[:, 1, 0], phi[:, 1, 1], g[:, 0], g[:, 1],
        k[:, 0, 0], k[:, 0, 1], k[:, 1, 1], k[:, 0, 2], k[:, 1, 2], k[:, 2, 2], blocks,
        phi_i, g_i, k_i[:, 0, 0], k_i[:, 0, 1], k_i[:, 1, 1], ohmic,
    )  # fmt: skip

    def step(carry, inp):
        m0, m1, m2, p00, p01, p11, p02, p12, p22 = carry
        y_b, mean_b, ve_b, f00, f01, f10, f11, g0, g1, k00, k01, k11, k02, k12, k22, blk = inp[:16]
        a, c, q00, q01, q11, w = inp[16:]
        rows = ((f00, f01), (f10, f11), (g0, g1))
        mu = [a0 * m0 + a1 * m1 for a0, a1 in rows]
        pa = [(a0 * p00 + a1 * p01, a0 * p01 + a1 * p11) for a0, a1 in rows]  # rows of A P
        x = [a0 * p02 + a1 * p12 for a0, a1 in rows]  # rows of A P_du

        def s3(i, j):
            return pa[i][0] * rows[j][0] + pa[i][1] * rows[j][1]

        c0, c1, c2 = s3(0, 2) + k02, s3(1, 2) + k12, s3(2, 2) + k22  # column of d_mean
        dv, h_b = change(blk, mu[2])
        # Covariances of the observed z = h d_mean + w u_mean with d_end and u_end.
        z0, z1 = c0 * h_b + w * (x[0] * c), c1 * h_b + w * (x[1] * c)
        zu = h_b * (x[2] * a) + w * (a * c * p22 + q01)
        s = h_b * h_b * c2 + (2.0 * h_b * w * (x[2] * c) + w * w * (c * c * p22 + q11)) + ve_b
        v = y_b - mean_b - dv - w * (c * m2)
        w0, w1, wu = z0 / s, z1 / s, zu / s  # gains of d_end, u_end
        new = (
            mu[0] + w0 * v,
            mu[1] + w1 * v,
            a * m2 + wu * v,
            s3(0, 0) + k00 - w0 * w0 * s,
            s3(0, 1) + k01 - w0 * w1 * s,
            s3(1, 1) + k11 - w1 * w1 * s,
            x[0] * a - w0 * wu * s,
            x[1] * a - w1 * wu * s,
            a * a * p22 + q00 - wu * wu * s,
        )
        return new, -0.5 * (jnp.log(2.0 * jnp.pi * s) + v * v / s)

    zero = jnp.zeros((), y.dtype)
    _, ll = jax.lax.scan(step, (zero,) * 9, ins)
    return jnp.where(real, ll, 0.0)


@jax.jit
def _log_prob(loc, voltage, sigma_v, sigma_q_sp, sigma_q_bp, d: BatteryData, value):
    """:meth:`BlockKalman.log_prob`: each observed block's ``log p(y_b | y_<b)``, ``(n,)``."""
    grid = jnp.zeros(d.shape, value.dtype).at[d.index[0], d.index[1]].set(value)
    var_e = sigma_v**2 / d.count
    noise = sigma_q_sp**2 * d.K_sp + sigma_q_bp**2 * d.K_bp
    per_block = (d.Phi, d.g, d.Phi_i, d.g_i, jnp.broadcast_to(voltage.ohmic, d.shape), d.mask)
    ll = jax.vmap(lambda *a: _filter(*a, voltage.change))(
        grid, loc, voltage.blocks(), var_e, noise, d.K_i, per_block
    )
    return ll[d.index[0], d.index[1]]


def _sqrt_psd(k: jax.Array) -> jax.Array:
    w, u = jnp.linalg.eigh(k)
    return u * jnp.sqrt(jnp.clip(w, 0.0))[..., None, :]


@jax.jit
def _sample(loc, voltage, sigma_v, sigma_q_sp, sigma_q_bp, d: BatteryData, keys):
    """:meth:`BlockKalman.sample`: one draw of the observed block means per key."""
    root_sp, root_bp, root_i = _sqrt_psd(d.K_sp), _sqrt_psd(d.K_bp), _sqrt_psd(d.K_i)

    def one(k):
        k_state, k_current, k_obs = jax.random.split(k, 3)
        shocks = jax.random.normal(k_state, d.shape + (2, 3))

        def step(z, inp):
            phi_b, g_b, r_sp, r_bp, w = inp
            noise = sigma_q_sp * r_sp @ w[0] + sigma_q_bp * r_bp @ w[1]
            return phi_b @ z + noise[:2], g_b @ z + noise[2]

        def path(phi, g, r_sp, r_bp, w):
            return jax.lax.scan(step, jnp.zeros(2), (phi, g, r_sp, r_bp, w))[1]

        def current_error(a, c, r, w):
            def lag(u, inp):
                a_b, c_b, r_b, w_b = inp
                noise = r_b @ w_b
                return a_b * u + noise[0], c_b * u + noise[1]

            return jax.lax.scan(lag, jnp.zeros(()), (a, c, r, w))[1]

        d_mean = jax.vmap(path)(d.Phi, d.g, root_sp, root_bp, shocks)
        u_mean = jax.vmap(current_error)(d.Phi_i, d.g_i, root_i,
                                         jax.random.normal(k_current, d.shape + (2,)))  # fmt: skip
        e = sigma_v / jnp.sqrt(d.count) * jax.random.normal(k_obs, d.shape)
        grid = loc + voltage.change(voltage.blocks(), d_mean)[0] + voltage.ohmic * u_mean + e
        return grid[d.index[0], d.index[1]]

    return jax.vmap(one)(keys)


class BlockKalman(dist.Distribution):
    """Block-mean voltages under Eq. (2) process noise and sensor noise (see module docstring).

    ``mean`` is the noise-free block-mean voltage ``(E, M)``, ``voltage`` the voltage's change
    with the deviation of ``q_s_p`` (:class:`CellVoltage`, or :class:`LinearVoltage`). The
    value is the flat vector of real blocks, one batch element each: ``log_prob`` gives each
    block's conditional term ``log p(y_b | y_<b)`` of the (extended) Kalman filter, whose sum
    is the joint density, so that pointwise tools (LOO) see one point per block; ``sample``
    draws the whole correlated vector: the exact linear-Gaussian deviations, then the voltage
    of the cell at them.
    """

    arg_constraints = {}
    support = dist.constraints.real

    def __init__(self, mean, voltage, sigma_v, sigma_q_sp, sigma_q_bp, data: BatteryData):
        self.loc, self.voltage, self.data = mean, voltage, data
        self.sigma_v, self.sigma_q_sp, self.sigma_q_bp = sigma_v, sigma_q_sp, sigma_q_bp
        super().__init__(batch_shape=(data.index.shape[1],), event_shape=())

    def log_prob(self, value):
        return _log_prob(self.loc, self.voltage, self.sigma_v, self.sigma_q_sp, self.sigma_q_bp,
                         self.data, value)  # fmt: skip

    def sample(self, key, sample_shape=()):
        n = int(np.prod(sample_shape))
        out = _sample(self.loc, self.voltage, self.sigma_v, self.sigma_q_sp, self.sigma_q_bp,
                      self.data, jax.random.split(key, max(n, 1)))  # fmt: skip
        return out.reshape(tuple(sample_shape) + self.batch_shape)


# NUTS coordinates (:func:`battery_model`). Any positive scale gives the same posterior; the
# scales are about the posterior standard deviations on the three shipped discharges, so that
# NUTS's coordinates are of unit scale from its first iteration (its identity starting mass
# matrix, its first step size) instead of spanning 0.0006 (R_o) to 1 (sigma_q_bp); a fit on
# less data has wider, still near-unit, ones.
# ``log theta = log c + scale * theta_z``, ``c`` the prior's median (log-normal) or scale
# (half-normal):
LOG_SCALES = {"q_mobile": 0.0025, "R_o": 0.0006, "sigma_v": 0.04, "sigma_q_sp": 0.1}
# ``theta = scale * softplus(theta_z)`` (C/s^0.5): for sigma_q_bp, which the data identify
# weakly and whose posterior density stays positive at 0 (see :func:`battery_model`).
SOFTPLUS_SCALES = {"sigma_q_bp": 0.3}


def _centre(prior: dist.Distribution) -> float:
    if isinstance(prior, dist.LogNormal):
        return math.exp(float(prior.base_dist.loc))
    if isinstance(prior, dist.HalfNormal):
        return float(prior.scale)
    raise TypeError(f"no NUTS coordinate for a {type(prior).__name__} prior")


def _to_coordinate(name: str) -> list:
    """Transforms from the parameter ``name`` to its NUTS coordinate ``name + "_z"``."""
    t = dist.transforms
    if name in SOFTPLUS_SCALES:
        return [t.AffineTransform(0.0, 1.0 / SOFTPLUS_SCALES[name]), t.SoftplusTransform().inv]
    scale = LOG_SCALES[name]
    centre = _centre(get(name).prior())
    return [t.ExpTransform().inv, t.AffineTransform(-math.log(centre) / scale, 1.0 / scale)]


class _Coordinate(Reparam):
    """numpyro reparameterisation of a parameter site onto its NUTS coordinate ``<name>_z``:
    the site's prior carried exactly through :func:`_to_coordinate`, the parameter the
    deterministic image of the coordinate."""

    def __call__(self, name, fn, obs):
        if obs is not None:
            raise ValueError(f"{name}: an observed site has no NUTS coordinate")
        to_z = dist.transforms.ComposeTransform(_to_coordinate(name))
        z = numpyro.sample(f"{name}_z", dist.TransformedDistribution(fn, to_z),
                           infer={"uncertainty": get(name).category.value})  # fmt: skip
        return None, to_z.inv(z)


def _parameter(name: str):
    """Site ``name`` with its registry prior, sampled on its NUTS coordinate ``name_z``."""
    with handlers.reparam(config={name: _Coordinate()}):
        return sample(name)


def battery_model(data: BatteryData, fixed: bat.BatteryParams, voltage_v=None):
    """Priors, noise-free path, Eq. (2) process noise and sensor noise; see the module docstring.

    The parameters keep their registry priors and names (deterministic sites); NUTS runs on
    coordinates ``<name>_z`` that change nothing in the posterior of the parameters:

    * ``q_mobile, R_o, sigma_v, sigma_q_sp``: ``log theta`` centred and scaled by
      :data:`LOG_SCALES`, so the posterior in these coordinates is about unit-scale;
    * ``sigma_q_bp = 0.3 softplus(z)``. The data identify it weakly and the likelihood stays
      positive at 0. In ``log sigma_q_bp`` (NUTS's default) the posterior then has an
      exponential tail (density ``~ sigma``) far longer than its body (1 against 0.4):
      trajectories of 30-500 steps and a bulk ESS of 18 in 300 draws. As ``|x|`` it is
      bimodal (modes +-0.8, narrow against their spread: step size 0.29). In ``z`` it is
      unimodal with a tail of the body's length.
    """
    q_mobile, R_o, sigma_v, sigma_q_sp, sigma_q_bp = (_parameter(n) for n in PARAMETER_NAMES)
    params = dataclasses.replace(fixed, q_mobile=q_mobile, R_o=R_o)
    mean, H = block_voltage(params, data)
    numpyro.sample(
        "voltage_v", BlockKalman(mean, H, sigma_v, sigma_q_sp, sigma_q_bp, data), obs=voltage_v
    )


def battery_params_from_posterior(
    idata, fixed: bat.BatteryParams | None = None
) -> bat.BatteryParams:
    """Posterior draws as one batched :class:`BatteryParams` (leading axis: chain x draw).

    The calibrated fields are the draws; the others the fit's fixed values (the posterior's
    ``fixed_parameters`` attribute) or ``fixed``. ``jax.vmap`` over it with ``in_axes`` of
    :func:`batch_axes` to run the physics per draw.
    """
    if fixed is None:
        recorded = idata.posterior.attrs.get("fixed_parameters") or idata.attrs.get(
            "fixed_parameters"
        )
        fixed = bat.BatteryParams(**json.loads(recorded)) if recorded else bat.BatteryParams()
    draws = {k: jnp.asarray(idata.posterior[k].values.reshape(-1)) for k in CALIBRATED}
    return dataclasses.replace(fixed, **draws)


def batch_axes(params: bat.BatteryParams):
    """``in_axes`` for ``jax.vmap`` over :func:`battery_params_from_posterior`'s result."""
    axes = jax.tree.map(lambda _: None, params)
    return eqx.tree_at(
        lambda p: [getattr(p, k) for k in CALIBRATED],
        axes,
        [0] * len(CALIBRATED),
        is_leaf=lambda x: x is None,
    )
