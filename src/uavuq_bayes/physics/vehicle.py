"""A multirotor: one battery pack driving ``n_rotors`` identical ESC-motor-propeller trains,
its hover operating point and its hover endurance.

:func:`multirotor` is a real operating point, a 1.1 kg quadrotor of the 450 class on a 4S2P pack
of the calibrated cell (:class:`~uavuq_bayes.physics.battery.BatteryParams` defaults), an ESC
with conduction and switching losses, 780 Kv outrunners of the 2212 size and APC 10x4.7 Slow
Flyer propellers whose coefficients are the UIUC static test's. It sits beside the reference's
defaults (``PowertrainParams()``, which the fault campaign, the main workflow and their tests
use) and becomes the default powertrain in a later step of the coupled-powertrain work.

Hover (:func:`operating_point`) is the rotor-frame (``DQ``) steady state at the speed whose
thrust carries ``m g / n_rotors``: the torque ``C_q w^2 + B w`` sets ``i_q``; the ESC's
fundamental ``U = duty u_1`` (``u_1`` the phasor at full throttle, its phase fixed by the rotor
commutation) balances ``U = K1 k_e w + (R_s + R_on + j p w L_M)(i_q + j i_d)``, two real
equations for the throttle and ``i_d``. The bus power per rotor is the bridge's output plus the
switching loss; the pack carries ``n_rotors`` times the bus current, each string ``1 /
n_parallel`` of it. "Throttle" is the modulation index of the sine references (0..1); an ESC's
six-step throttle reaches ``4 / pi`` times the fundamental at full command, so the same
operating point reads about 0.79 times lower on such an ESC.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp

from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import esc as esc_mod
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.physics import propeller as prop
from uavuq_bayes.physics.integrators import rk4_step

G_0 = 9.80665  # m/s^2, standard gravity

# APC 10x4.7 Slow Flyer, static test (V = 0): (rpm, C_T, C_P), C_T = T / (rho n^2 D^4), C_P =
# P / (rho n^3 D^5), n in rev/s. UIUC Propeller Data Site, volume 1 (Brandt & Selig 2011),
# file apcsf_10x4.7_static_kt0835.txt (https://m-selig.ae.illinois.edu/props/volume-1/
# propDB-volume-1.html), as mirrored in github.com/amr120/UIUC_Propellers (commit fa933af,
# UIUC-propDB/volume-1/data/).
APC_SF_10X4_7_STATIC = (
    (2377, 0.1059, 0.0431), (2676, 0.1079, 0.0437), (2947, 0.1079, 0.0437),
    (3234, 0.1104, 0.0444), (3494, 0.1117, 0.0450), (3762, 0.1143, 0.0460),
    (4029, 0.1158, 0.0466), (4319, 0.1177, 0.0474), (4590, 0.1200, 0.0484),
    (4880, 0.1223, 0.0494), (5147, 0.1237, 0.0500), (5417, 0.1252, 0.0508),
    (5715, 0.1263, 0.0513), (5960, 0.1278, 0.0520), (6226, 0.1286, 0.0524),
    (6528, 0.1299, 0.0531),
)  # fmt: skip
# The preset's coefficients: the row nearest the hover speed (about 4050 rpm). Over the table
# C_T runs 0.106-0.130 and C_P 0.043-0.053 (Reynolds-number effects a constant omits).
HOVER_ROW = 6


def k_e_of_kv(kv: float) -> float:
    """Per-phase back-EMF constant ``k_e`` (V s/rad) of a motor sold as ``kv`` rpm/V.

    The label is the no-load speed per bus volt under six-step drive, where the line-to-line
    back-EMF peak (``2 k_e w`` for the trapezoid, :mod:`~uavuq_bayes.physics.motor`) meets the
    bus: ``k_e = 60 / (2 pi kv) / 2``.
    """
    return 60.0 / (2.0 * math.pi * kv) / 2.0


def apc_10x4_7_sf(rho: float = 1.225) -> prop.PropellerParams:
    """APC 10x4.7 SF with the UIUC static coefficients at :data:`HOVER_ROW` (``c_t = C_T / (2
    pi)^2``, ``c_q = C_P / (2 pi)^3``) and an inertia ``m D^2 / 12`` of a slender bar of 14 g
    (the propeller's mass, assumed; an upper bound, the blades taper to the tip)."""
    _, c_T, c_P = APC_SF_10X4_7_STATIC[HOVER_ROW]
    D = 0.254  # m, 10 in
    return prop.PropellerParams(
        c_q=c_P / (2.0 * math.pi) ** 3, rho=rho, D=D, c_t=c_T / (2.0 * math.pi) ** 2,
        J=0.014 * D**2 / 12.0,
    )  # fmt: skip


def motor_780kv() -> mot.MotorParams:
    """A 780 Kv outrunner of the 2212 size (12 slots, 14 poles), the class sold for 10-inch
    propellers on 4S. ``k_e`` from the Kv (:func:`k_e_of_kv`); the rest assumed, of the order
    such motors measure: ``R_s = 0.10 ohm`` per phase (0.20 ohm line to line), ``L_M = 25 uH``,
    ``B = 1e-5 N m s/rad`` (a no-load loss of about 4.5 W, 0.45 A, at 10 V), rotor (bell and
    magnets, about 25 g at 14 mm) ``J = 5e-6 kg m^2`` without the propeller."""
    return mot.MotorParams(B=1e-5, J=5e-6, R_s=0.10, L_M=25e-6, k_e=k_e_of_kv(780.0), pole_pairs=7)


def esc_30a() -> esc_mod.ESCParams:
    """A 30 A class ESC: a 24 kHz carrier, 10 mOhm per conducting path (MOSFET plus traces),
    150 ns crossover per carrier period (assumed)."""
    return esc_mod.ESCParams(f_st=24_000.0, R_on=0.010, t_sw=150e-9)


class Vehicle(eqx.Module):
    """A multirotor: ``powertrain`` is one rotor's train with the vehicle's pack."""

    powertrain: pt.PowertrainParams
    mass: float  # kg, all-up
    n_rotors: int = eqx.field(static=True, default=4)
    g: float = G_0  # m/s^2

    @property
    def hover_thrust(self):
        """Thrust per rotor (N) that carries the vehicle: ``m g / n_rotors``."""
        return self.mass * self.g / self.n_rotors


def multirotor() -> Vehicle:
    """The 1.1 kg quadrotor (module docstring): 4S2P pack of the calibrated cell (about 0.38 kg
    of 18650 cells), :func:`esc_30a`, :func:`motor_780kv`, :func:`apc_10x4_7_sf`. To become the
    default powertrain in a later step."""
    return Vehicle(
        powertrain=pt.PowertrainParams(
            battery=bat.BatteryParams(),
            esc=esc_30a(),
            motor=motor_780kv(),
            propeller=apc_10x4_7_sf(),
            n_series=4,
            n_parallel=2,
        ),  # fmt: skip
        mass=1.10,
        n_rotors=4,
    )


class OperatingPoint(NamedTuple):
    """A steady state of one rotor's train at bus voltage ``V`` (SI units; powers in W)."""

    speed_rad_s: jax.Array
    throttle: jax.Array  # -, modulation index
    i_q: jax.Array  # A, torque-producing current phasor component (peak phase current)
    i_d: jax.Array  # A
    thrust_n: jax.Array
    torque_nm: jax.Array  # propeller load plus friction
    bus_current_a: jax.Array  # into this rotor's ESC
    bus_power_w: jax.Array
    shaft_power_w: jax.Array  # into the propeller
    copper_w: jax.Array
    friction_w: jax.Array
    conduction_w: jax.Array
    switching_w: jax.Array

    @property
    def rpm(self):
        return self.speed_rad_s * 30.0 / math.pi


def operating_point(params: pt.PowertrainParams, speed, V) -> OperatingPoint:
    """The rotor-frame steady state at ``speed`` (rad/s) from a bus at ``V`` (V).

    A throttle above 1 means the bus cannot hold that speed. Traceable (jit, vmap, grad).
    """
    m, esc = pt.loaded_motor(params), params.esc
    w = jnp.asarray(speed, dtype=jnp.float64)
    torque = params.propeller.C_q * w**2 + m.B * w
    ke1 = mot.K1 * m.k_e
    i_q = torque / (1.5 * ke1)
    u1 = esc_mod.fundamental_phase_voltage(esc, V, 1.0)
    x_l = m.pole_pairs * w * m.L_M
    # duty u1 = ke1 w + (R + j X)(i_q + j i_d): [[u1r, X], [u1i, -R]] [duty, i_d] = rhs.
    rhs_r, rhs_i = ke1 * w + m.R_s * i_q, x_l * i_q
    det = -m.R_s * u1.real - x_l * u1.imag
    duty = (-m.R_s * rhs_r - x_l * rhs_i) / det
    i_d = (u1.real * rhs_i - u1.imag * rhs_r) / det
    i2 = 1.5 * (i_q**2 + i_d**2)
    p_in = 1.5 * duty * (u1.real * i_q + u1.imag * i_d)
    abs_sum = 6.0 / math.pi * jnp.sqrt(i_q**2 + i_d**2)
    p_sw = esc_mod.switching_loss(esc, V, abs_sum)
    return OperatingPoint(
        speed_rad_s=w, throttle=duty, i_q=i_q, i_d=i_d,
        thrust_n=prop.thrust(params.propeller, w), torque_nm=torque,
        bus_current_a=(p_in + p_sw) / V, bus_power_w=p_in + p_sw,
        shaft_power_w=prop.load_torque(params.propeller, w) * w,
        copper_w=params.motor.R_s * i2, friction_w=m.B * w**2,
        conduction_w=esc.R_on * i2, switching_w=p_sw,
    )  # fmt: skip


def hover_speed(vehicle: Vehicle) -> jax.Array:
    """Rotor speed (rad/s) whose thrust is ``m g / n_rotors``."""
    return jnp.sqrt(vehicle.hover_thrust / vehicle.powertrain.propeller.C_t)


def hover(vehicle: Vehicle, V) -> OperatingPoint:
    """The hover operating point of one rotor from a pack at ``V`` (V)."""
    return operating_point(vehicle.powertrain, hover_speed(vehicle), V)


def _pack_current(vehicle: Vehicle, V) -> jax.Array:
    """Pack current (A) in hover at pack voltage ``V``: the bridge power is fixed by the speed,
    the switching loss grows with ``V``."""
    return vehicle.n_rotors * hover(vehicle, V).bus_current_a


def settled_hover_voltage(vehicle: Vehicle, soc=1.0, iterations: int = 30) -> jax.Array:
    """Pack voltage (V) in hover at ``soc`` with the cell's lagged voltages settled at the
    hover draw (what a steady reading at that charge shows): a fixed point of
    ``V = n_s V_cell(x(soc), i(V) / n_p)``."""
    p = vehicle.powertrain
    cell = p.battery
    x0 = bat.initial_state(cell, soc)

    def settle(V, _):
        i_cell = _pack_current(vehicle, V) / p.n_parallel
        d = bat.derivatives(cell, x0.at[bat.V_O : bat.V_ETA_N + 1].set(0.0), i_cell)
        lags = jnp.stack([d[bat.V_O] * cell.t_o, d[bat.V_ETA_P] * cell.t_sp,
                          d[bat.V_ETA_N] * cell.t_sn])  # fmt: skip
        return p.n_series * bat.voltage(cell, x0.at[bat.V_O : bat.V_ETA_N + 1].set(lags)), None

    V_open = p.n_series * bat.voltage(cell, x0)
    return jax.lax.scan(settle, V_open, None, length=iterations)[0]


class Endurance(NamedTuple):
    """Hover from a rested pack until it ends (``time_s``): at the cell's end-of-discharge
    voltage, or earlier where the throttle reaches 1 (``throttle_limited``)."""

    time_s: jax.Array
    end_voltage_v: jax.Array  # pack
    charge_c: jax.Array  # drawn from the pack
    energy_j: jax.Array  # drawn from the pack
    end_soc: jax.Array  # -, the cell's state of charge at the end (charge based)
    throttle_limited: jax.Array


def hover_endurance(vehicle: Vehicle, soc=1.0, dt: float = 1.0, t_max: float = 7200.0):
    """Hover from a pack rested at ``soc`` (the cell's equations, classical RK4 steps of ``dt``
    seconds, the end interpolated within the last step) until the pack reaches ``n_series
    V_EOD`` or the voltage below which the throttle would exceed 1; :class:`Endurance`."""
    p = vehicle.powertrain
    cell = p.battery
    ref = hover(vehicle, 1.0)
    V_throttle = ref.throttle  # throttle scales as 1 / V at a fixed speed
    V_end = jnp.maximum(p.n_series * cell.V_EOD, V_throttle)

    def pack(x):
        V = p.n_series * bat.voltage(cell, x)
        return V, _pack_current(vehicle, V)

    def f(x):
        return bat.derivatives(cell, x, pack(x)[1] / p.n_parallel)

    def step(carry):
        t, x, q, e, _, _ = carry
        V0, i0 = pack(x)
        x1 = rk4_step(f, x, dt)
        V1, i1 = pack(x1)
        # The charge and energy by the trapezoidal rule (the pack current is smooth).
        return t + dt, x1, q + 0.5 * dt * (i0 + i1), e + 0.5 * dt * (V0 * i0 + V1 * i1), V0, V1

    def going(carry):
        return (carry[5] > V_end) & (carry[0] < t_max)

    x0 = bat.initial_state(cell, soc)
    V_start = pack(x0)[0]
    zero = jnp.asarray(0.0)
    t, x, q, e, V0, V1 = jax.lax.while_loop(going, step, (zero, x0, zero, zero, V_start, V_start))
    back = jnp.clip((V_end - V1) / (V0 - V1), 0.0, 1.0) * dt  # linear within the last step
    i_end = _pack_current(vehicle, V_end)
    charge = q - back * i_end
    return Endurance(
        time_s=t - back, end_voltage_v=V_end, charge_c=charge,
        energy_j=e - back * V_end * i_end,
        end_soc=bat.state_of_charge(cell, x) + back * i_end / (p.n_parallel * cell.q_mobile),
        throttle_limited=V_throttle > p.n_series * cell.V_EOD,
    )  # fmt: skip
