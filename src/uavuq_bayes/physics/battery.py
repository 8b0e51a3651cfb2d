"""Li-ion electrochemistry battery model (Daigle & Kulkarni 2013; paper Appendix A).

Each electrode (positive ``p``, negative ``n``) is split into a surface (``s``) and a bulk
(``b``) control volume; Li ions diffuse between them and the applied current moves ions from
the negative surface to the positive surface. The state is the paper's (A.9) vector plus the
lumped cell temperature of the reference implementation::

    x = [q_s_p, q_b_p, q_b_n, q_s_n, V_o, V_eta_p, V_eta_n, T_b]      (C, C, C, C, V, V, V, K)

The input is the applied current ``i_app`` (A, positive on discharge), the output the
terminal voltage ``V`` (V). The end-of-discharge (EOD) event is ``V < V_EOD``.

Charge balance (A.1), as it should read. The printed (A.1) is garbled by the PDF conversion
(``i_app - i_app`` in the bulk equations). Conservation of ions in each electrode gives::

    dq_s_p/dt =  i_app + qdot_bs_p        dq_b_p/dt = -qdot_bs_p
    dq_s_n/dt = -i_app + qdot_bs_n        dq_b_n/dt = -qdot_bs_n
    qdot_bs_l = (c_b_l - c_s_l) / t_diffusion,   c_j_l = q_j_l / v_j          (A.2, A.3)

so that ``q_p + q_n = q_max`` is constant (charge conservation; ``x_p + x_n = 1``) and the
bulk only exchanges ions with the surface of the same electrode. This is the form the
reference implementation (progpy ``BatteryElectroChemEOD``) integrates.

Voltages (A.6, A.7): Nernst equilibrium potential with the Redlich-Kister activity correction
(N_p = 12, N_n = 0 non-zero terms for the default cell), Butler-Volmer surface overpotentials
and an Ohmic drop, each lagged by a first-order filter (A.8). The (A.6) mole fractions are the
*surface* mole fractions ``x_s_l = q_s_l / q_s_max``, as in Daigle & Kulkarni (2013).

Thermal sub-model of the reference: ``dT_b/dt = (V_o + V_eta_n + V_eta_p) i_app / m_C +
(T_ambient - T_b) / tau_T`` (heat from the overpotentials, Newtonian cooling).

Parameters are an immutable pytree; quantities derived from them (``q_max``, the volumes, the
initial charges) are properties, computed on demand and never stored twice.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp

R_GAS = 8.3144621  # J/(mol K), universal gas constant (value of the reference)
FARADAY = 96487.0  # C/mol, Faraday's constant (value of the reference)

STATE_NAMES = ("q_s_p", "q_b_p", "q_b_n", "q_s_n", "V_o", "V_eta_p", "V_eta_n", "T_b")
STATE_UNITS = ("C", "C", "C", "C", "V", "V", "V", "K")
Q_S_P, Q_B_P, Q_B_N, Q_S_N, V_O, V_ETA_P, V_ETA_N, T_B = range(len(STATE_NAMES))

# Redlich-Kister coefficients (J/mol) of the default 18650 cell (Daigle & Kulkarni 2013).
A_P_DEFAULT = (
    -31593.7, 0.106747, 24606.4, -78561.9, 13317.9, 307387.0, 84916.1,
    -1.07469e06, 2285.04, 990894.0, 283920.0, -161513.0, -469218.0,
)  # fmt: skip
A_N_DEFAULT = (86.19,) + (0.0,) * 12


def _array(x) -> jax.Array:
    return jnp.asarray(x, dtype=jnp.float64)


class BatteryParams(eqx.Module):
    """Parameters of one cell, in SI units; defaults are the 18650 cell of the reference.

    Names follow the paper's symbols in snake case. Only independent quantities are fields:
    the minimum mole fractions follow from ``x_p_min = 1 - x_n_max`` and ``x_n_min = 1 -
    x_p_max`` (total ions are shared between the electrodes), the rest are properties.
    """

    q_mobile: float = 7600.0  # C, mobile Li-ion charge
    x_n_max: float = 0.6  # -, maximum mole fraction, negative electrode
    x_p_max: float = 1.0  # -, maximum mole fraction, positive electrode
    R_o: float = 0.117215  # ohm, lumped Ohmic resistance
    alpha: float = 0.5  # -, Butler-Volmer transfer coefficient
    S_n: float = 0.000437545  # m^2, negative electrode surface area
    S_p: float = 0.00030962  # m^2, positive electrode surface area
    k_n: float = 2120.96  # A/m^2, lumped Butler-Volmer rate constant, negative
    k_p: float = 248898.0  # A/m^2, lumped Butler-Volmer rate constant, positive
    volume: float = 2e-5  # m^3, interior volume of one electrode
    vol_s_fraction: float = 0.1  # -, surface share of the electrode volume
    t_diffusion: float = 7e6  # s m^3 / m^3 (C s / (C/m^3)), bulk-surface diffusion time
    t_o: float = 6.08671  # s, Ohmic-drop lag
    t_sn: float = 1001.38  # s, negative surface-overpotential lag
    t_sp: float = 46.4311  # s, positive surface-overpotential lag
    U_0p: float = 4.03  # V, reference potential, positive
    U_0n: float = 0.01  # V, reference potential, negative
    A_p: jax.Array = eqx.field(converter=_array, default=A_P_DEFAULT)  # J/mol
    A_n: jax.Array = eqx.field(converter=_array, default=A_N_DEFAULT)  # J/mol
    V_EOD: float = 3.0  # V, end-of-discharge threshold
    T_ambient: float = 292.1  # K, ambient (and initial) temperature
    m_C: float = 37.04  # J/K, lumped heat capacity of the reference's thermal model
    tau_T: float = 100.0  # s, thermal time constant

    @property
    def x_n_min(self):
        return 1.0 - self.x_p_max

    @property
    def x_p_min(self):
        return 1.0 - self.x_n_max

    @property
    def q_max(self):
        """Total Li ions (C): ``q_p + q_n``."""
        return self.q_mobile / (self.x_n_max - self.x_n_min)

    @property
    def q_s_max(self):
        return self.q_max * self.vol_s_fraction

    @property
    def v_s(self):
        return self.volume * self.vol_s_fraction

    @property
    def v_b(self):
        return self.volume * (1.0 - self.vol_s_fraction)


POSITIVE_FIELDS = (
    "q_mobile", "R_o", "S_n", "S_p", "k_n", "k_p", "volume", "t_diffusion",
    "t_o", "t_sn", "t_sp", "T_ambient", "m_C", "tau_T",
)  # fmt: skip


def initial_state(params: BatteryParams, soc: float = 1.0) -> jax.Array:
    """State of a rested cell at state of charge ``soc`` (1 = fully charged), T = T_ambient.

    Ions are spread over surface and bulk in proportion to their volumes (no gradient).
    """
    x_n = params.x_n_min + soc * (params.x_n_max - params.x_n_min)
    q_n = params.q_max * x_n
    q_p = params.q_max - q_n
    f = params.vol_s_fraction
    zero = jnp.zeros_like(q_n)
    return jnp.stack(
        [q_p * f, q_p * (1 - f), q_n * (1 - f), q_n * f, zero, zero, zero,
         zero + params.T_ambient]
    )  # fmt: skip


def redlich_kister(A: jax.Array, x: jax.Array) -> jax.Array:
    """Activity correction V_INT (V) of (A.6) for mole fraction ``x``.

    ``sum_k A_k [(2x-1)^(k+1) - 2 k x (1-x) (2x-1)^(k-1)] / F``, i.e. ``y P(y) - 2 x (1-x)
    P'(y)`` with ``y = 2x - 1`` and ``P(y) = sum_k A_k y^k``, both by Horner's rule (exact
    for ``y < 0``, and some ten times cheaper to differentiate than building the powers).
    """
    y = 2.0 * x - 1.0
    k = jnp.arange(A.shape[0])
    p = jnp.polyval(A[::-1], y)
    dp = jnp.polyval((k * A)[:0:-1], y)
    return (y * p - 2.0 * x * (1.0 - x) * dp) / FARADAY


def equilibrium_potentials(params: BatteryParams, x: jax.Array):
    """``(V_U_p, V_U_n)`` (V): Nernst terms plus Redlich-Kister corrections (A.6)."""
    x_sp = x[Q_S_P] / params.q_s_max
    x_sn = x[Q_S_N] / params.q_s_max
    rt_f = R_GAS * x[T_B] / FARADAY
    v_up = params.U_0p + rt_f * jnp.log((1.0 - x_sp) / x_sp) + redlich_kister(params.A_p, x_sp)
    v_un = params.U_0n + rt_f * jnp.log((1.0 - x_sn) / x_sn) + redlich_kister(params.A_n, x_sn)
    return v_up, v_un


def voltage(params: BatteryParams, x: jax.Array) -> jax.Array:
    """Terminal voltage (V), (A.7): ``V_U_p - V_U_n - V_o - V_eta_p - V_eta_n``.

    A function of the state only: the lagged voltages are states, so a power load's current
    ``i = P / V(x)`` is explicit and exact (no algebraic loop).
    """
    v_up, v_un = equilibrium_potentials(params, x)
    return v_up - v_un - x[V_O] - x[V_ETA_P] - x[V_ETA_N]


def temperature_c(x: jax.Array) -> jax.Array:
    """Cell temperature in degrees Celsius."""
    return x[T_B] - 273.15


def derivatives(params: BatteryParams, x: jax.Array, i_app: jax.Array) -> jax.Array:
    """``dx/dt`` for applied current ``i_app`` (A, positive on discharge): (A.1)-(A.8)."""
    x_sp = x[Q_S_P] / params.q_s_max
    x_sn = x[Q_S_N] / params.q_s_max
    # Bulk-to-surface diffusion (A.2, A.3).
    qdot_bs_p = (x[Q_B_P] / params.v_b - x[Q_S_P] / params.v_s) / params.t_diffusion
    qdot_bs_n = (x[Q_B_N] / params.v_b - x[Q_S_N] / params.v_s) / params.t_diffusion
    # Butler-Volmer overpotentials (A.6, A.7): J_l = i / S_l, J_l0 = k_l (1-x)^a x^(1-a);
    # written as ((1-x) x)^a, the reference's form, identical for the default a = 0.5.
    rt_fa = R_GAS * x[T_B] / (FARADAY * params.alpha)
    j_p0 = params.k_p * ((1.0 - x_sp) * x_sp) ** params.alpha
    j_n0 = params.k_n * ((1.0 - x_sn) * x_sn) ** params.alpha
    v_eta_p = rt_fa * jnp.arcsinh(i_app / params.S_p / (2.0 * j_p0))
    v_eta_n = rt_fa * jnp.arcsinh(i_app / params.S_n / (2.0 * j_n0))
    v_o = i_app * params.R_o
    eta_total = x[V_O] + x[V_ETA_P] + x[V_ETA_N]
    return jnp.stack(
        [
            i_app + qdot_bs_p,
            -qdot_bs_p,
            -qdot_bs_n,
            -i_app + qdot_bs_n,
            (v_o - x[V_O]) / params.t_o,  # (A.8)
            (v_eta_p - x[V_ETA_P]) / params.t_sp,
            (v_eta_n - x[V_ETA_N]) / params.t_sn,
            eta_total * i_app / params.m_C + (params.T_ambient - x[T_B]) / params.tau_T,
        ]
    )


def mole_fractions(params: BatteryParams, x: jax.Array):
    """Electrode mole fractions ``(x_p, x_n)`` (A.5); they sum to one."""
    return (x[Q_S_P] + x[Q_B_P]) / params.q_max, (x[Q_S_N] + x[Q_B_N]) / params.q_max


def state_of_charge(params: BatteryParams, x: jax.Array) -> jax.Array:
    """Charge-based state of charge: negative-electrode ions over their full-charge amount."""
    q_n = x[Q_S_N] + x[Q_B_N]
    return (q_n - params.q_max * params.x_n_min) / params.q_mobile


def problems(params: BatteryParams) -> list[str]:
    """What is physically impossible in ``params`` (empty: nothing); see :mod:`uavuq_bayes.physical`."""
    out = []
    for name in POSITIVE_FIELDS:
        value = float(getattr(params, name))
        if not (value > 0.0 and math.isfinite(value)):
            out.append(f"{name} must be positive, got {value:g}")
    for name in ("x_n_max", "x_p_max", "vol_s_fraction", "alpha"):
        value = float(getattr(params, name))
        if not 0.0 < value <= 1.0:
            out.append(f"{name} must lie in (0, 1], got {value:g}")
    if not float(params.x_n_max) > float(params.x_n_min):
        out.append("x_n_max must exceed 1 - x_p_max")
    return out
