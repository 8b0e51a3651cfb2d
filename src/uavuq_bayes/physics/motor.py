"""Brushless DC motor with trapezoidal back-EMF (paper Appendix B; Gorospe et al. 2017).

State ``x = [i_a, i_b, omega_m, theta_e]`` (A, A, rad/s, rad): two phase currents of the
wye-connected stator (``i_c = -i_a - i_b``), the rotor's mechanical speed and its *electrical*
angle ``theta_e`` (``d theta_e / dt = pole_pairs omega_m``; never wrapped, the shape functions
wrap it), which sets the trapezoidal back-EMF. Inputs: the line voltages ``v_ab, v_bc`` (V)
and the load torque ``T_l`` (N m).

Phase equations (balanced machine, ``L_M`` = self minus mutual inductance, ``R_s`` per phase,
neutral at potential ``v_n``)::

    v_x - v_n = R_s i_x + L_M di_x/dt + e_x,    e_x = k_e omega_m f_x(theta_e),   x = a, b, c

Differencing them gives the line equations ``v_ab = R_s (i_a - i_b) + L_M d(i_a - i_b)/dt +
e_a - e_b`` and ``v_bc = ... (i_b - i_c) ...``; with ``i_c = -i_a - i_b`` the currents
``i_a - i_b`` and ``i_b - i_c = i_a + 2 i_b`` invert to::

    d/dt [i_a]   = -R_s/L_M [i_a] + 1/(3 L_M) [ 2  1] [v_ab] - 1/(3 L_M) [ 2 -1 -1] [e_a]
         [i_b]             [i_b]              [-1  1] [v_bc]              [-1  2 -1] [e_b]
                                                                                    [e_c]

The printed (B.3) differs: it lacks the factor 1/3, and its second row (``[1 1]`` on the
voltages, ``[1 0 -1]`` on the back-EMFs) is the equation of ``i_a - i_c = 2 i_a + i_b``, not of
``i_b`` (tests/physics/test_motor.py checks both statements against the phase equations).

Mechanics (B.1): ``J d omega_m/dt = T_e - B omega_m - T_l``. Electrical torque (B.2),
``T_e = e . i / omega_m``, is written without the singularity at rest by cancelling
``omega_m`` from the back-EMFs: ``T_e = k_e f(theta_e) . i``.

Back-EMF shapes ``f_x`` (Rambabu 2007; progpy ``dcmotor.backemf``): unit trapezoids with 120
electrical degrees flat and 60-degree ramps, phase a flat at +1 on ``[0, 2 pi/3]``, b and c
lagging by ``2 pi/3`` and ``4 pi/3``. ``k_e`` is the per-phase back-EMF constant (the height of
the trapezoid per rad/s, V s/rad = N m/A); the line-to-line back-EMF peaks at ``2 k_e omega_m``.

Rotor-frame fundamental model (electrical-period average, used by the powertrain's ``"dq"``
mode). Keeping only the fundamental of the back-EMF, ``e_x = K1 k_e omega_m sin(psi - phi_x)``
with ``psi = theta_e + pi/6`` and ``K1 = 12/pi^2`` (the fundamental of the unit trapezoid), and
writing each phase quantity as ``Im((q + j d) e^{j(psi - phi_x)})``, the phase equations become,
for the phasor ``i_q + j i_d`` of the currents and ``v_q + j v_d`` of the phase voltages::

    L_M di_q/dt = v_q - R_s i_q + omega_e L_M i_d - K1 k_e omega_m       (omega_e = p omega_m)
    L_M di_d/dt = v_d - R_s i_d - omega_e L_M i_q
    T_e = 3/2 K1 k_e i_q,     P_in = 3/2 (v_q i_q + v_d i_d)

smooth and non-oscillatory, so an adaptive solver takes steps limited only by ``L_M / R_s``. It
drops the torque ripple and the harmonic currents of the trapezoid: for the default motor the
steady speeds of the two models differ by 0.01-0.1 % (tests/physics/test_powertrain.py).

Default parameters (:class:`MotorParams`): the reference's ``DCMotor`` (progpy 1.7; a 360 Kv,
28-pole outrunner): ``L_M = L - M = 83e-6 H``, ``R_s = 0.081 ohm``, ``k_e = 0.0265 V s/rad``,
``pole_pairs = 28 / 2``, ``J = 26.967e-6 kg m^2`` (rotor plus propeller, as there). Its
``B = 0`` cannot carry a log-normal prior, so ``B = 1e-4 N m s/rad`` is assumed here: with it the
no-load DC current at a 10 V supply is about 0.25 A, the order of no-load currents of motors of
this class. It is an assumption, not a datasheet value.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp

STATE_NAMES = ("i_a", "i_b", "omega_m", "theta_e")
STATE_UNITS = ("A", "A", "rad/s", "rad")
I_A, I_B, OMEGA_M, THETA_E = range(len(STATE_NAMES))
DQ_STATE_NAMES = ("i_q", "i_d", "omega_m", "theta_e")  # the "dq" mode's motor state
I_Q, I_D = I_A, I_B
POSITIVE_FIELDS = ("B", "J", "R_s", "L_M", "k_e")
K1 = 12.0 / math.pi**2  # fundamental amplitude of the unit trapezoid (120 deg flat)
EMF_PHASE_OFFSET = math.pi / 6.0  # rad: phase a's back-EMF fundamental is sin(theta_e + pi/6)
_PHASE_SHIFTS = (0.0, 2.0 * math.pi / 3.0, 4.0 * math.pi / 3.0)


class MotorParams(eqx.Module):
    """BLDC motor parameters (Appendix B), SI units; defaults as in the module docstring."""

    B: float = 1e-4  # N m s/rad, viscous friction (assumed; the reference has 0)
    J: float = 26.967e-6  # kg m^2, rotor and load inertia (progpy DCMotor)
    R_s: float = 0.081  # ohm, phase resistance (progpy DCMotor)
    L_M: float = 83e-6  # H, self minus mutual inductance (progpy L - M)
    k_e: float = 0.0265  # V s/rad, per-phase back-EMF constant = torque constant (progpy K)
    pole_pairs: int = eqx.field(static=True, default=14)  # -, progpy Po = 28 poles


def initial_state() -> jax.Array:
    """A motor at rest, unpowered, rotor at electrical angle 0."""
    return jnp.zeros(len(STATE_NAMES))


def back_emf_shape(theta_e) -> jax.Array:
    """Unit trapezoids ``(f_a, f_b, f_c)`` at electrical angle ``theta_e`` (rad), shape (3,)."""
    shifted = jnp.stack([theta_e, theta_e - 2.0 * math.pi / 3.0, theta_e - 4.0 * math.pi / 3.0])
    # Angular distance from the centre (pi/3) of the flat top, in [0, pi].
    # Wrapped by floor, not jnp.mod: XLA's float remainder is far slower in the hot loop
    # (benchmarks/RESULTS.md, "Powertrain").
    z = (shifted - math.pi / 3.0 + math.pi) / (2.0 * math.pi)
    distance = jnp.abs(2.0 * math.pi * (z - jnp.floor(z)) - math.pi)
    return jnp.clip((math.pi / 2.0 - distance) / (math.pi / 6.0), -1.0, 1.0)


# Three-vector products are written as sums of elementwise products, not jnp.dot: XLA does
# not fuse a dot into the elementwise code around it, so each one was a kernel of its own in
# every stage of every step (with them fused, the switching scan runs 15 % faster).


def phase_currents(x: jax.Array) -> jax.Array:
    """``(i_a, i_b, i_c)`` (A) with ``i_c = -i_a - i_b``."""
    return jnp.stack([x[I_A], x[I_B], -x[I_A] - x[I_B]])


def back_emf(params: MotorParams, x: jax.Array) -> jax.Array:
    """Phase back-EMFs ``(e_a, e_b, e_c)`` (V)."""
    return params.k_e * x[OMEGA_M] * back_emf_shape(x[THETA_E])


def electrical_torque(params: MotorParams, x: jax.Array) -> jax.Array:
    """``T_e = e . i / omega_m = k_e f(theta_e) . i`` (N m), (B.2) without the 1/omega."""
    return params.k_e * jnp.sum(back_emf_shape(x[THETA_E]) * phase_currents(x))


def derivatives(params: MotorParams, x: jax.Array, v_ab, v_bc, T_l) -> jax.Array:
    """``dx/dt`` (A/s, A/s, rad/s^2, rad/s): (B.1) and the two-current form of (B.3)."""
    f = back_emf_shape(x[THETA_E])
    e = params.k_e * x[OMEGA_M] * f
    i = phase_currents(x)
    inv_3l = 1.0 / (3.0 * params.L_M)
    di_a = (2.0 * v_ab + v_bc - 2.0 * e[0] + e[1] + e[2]) * inv_3l - params.R_s * x[
        I_A
    ] / params.L_M
    di_b = (-v_ab + v_bc + e[0] - 2.0 * e[1] + e[2]) * inv_3l - params.R_s * x[I_B] / params.L_M
    torque = params.k_e * jnp.sum(f * i)
    domega = (torque - params.B * x[OMEGA_M] - T_l) / params.J
    return jnp.stack([di_a, di_b, domega, params.pole_pairs * x[OMEGA_M]])


def input_power(x: jax.Array, v_ab, v_bc) -> jax.Array:
    """Electrical power into the stator terminals (W): ``sum_x v_x i_x`` in line voltages.

    With ``i_c = -i_a - i_b`` the neutral drops out: ``(v_ab + v_bc) i_a + v_bc i_b``.
    """
    return (v_ab + v_bc) * x[I_A] + v_bc * x[I_B]


def copper_loss(params: MotorParams, x: jax.Array) -> jax.Array:
    """Ohmic loss in the three phases (W): ``R_s sum i_x^2``."""
    i = phase_currents(x)
    return params.R_s * jnp.sum(i * i)


def magnetic_energy(params: MotorParams, x: jax.Array) -> jax.Array:
    """Energy stored in the phase inductances (J): ``L_M sum i_x^2 / 2``."""
    i = phase_currents(x)
    return 0.5 * params.L_M * jnp.sum(i * i)


def kinetic_energy(params: MotorParams, x: jax.Array) -> jax.Array:
    """Rotational kinetic energy (J): ``J omega_m^2 / 2``."""
    return 0.5 * params.J * x[OMEGA_M] ** 2


def mechanical_spin_up(params: MotorParams, omega_n, t) -> jax.Array:
    """Speed (rad/s) of (B.1) under the constant torque that holds ``omega_n`` (paper Fig. 8).

    Back-EMF dynamics and load neglected, as in the paper's figure: ``J dw/dt = B (omega_n -
    w)`` from rest, ``w(t) = omega_n (1 - exp(-B t / J))``. Broadcasts over arrays of ``B``,
    ``J`` (fields of ``params``), ``omega_n`` and ``t``.
    """
    return omega_n * -jnp.expm1(-params.B * t / params.J)


def dq_derivatives(params: MotorParams, x: jax.Array, v_q, v_d, T_l) -> jax.Array:
    """``dx/dt`` of the rotor-frame fundamental model, ``x = [i_q, i_d, omega_m, theta_e]``."""
    omega = x[OMEGA_M]
    x_l = params.pole_pairs * omega * params.L_M  # reactance omega_e L_M (ohm)
    emf = K1 * params.k_e * omega
    di_q = (v_q - params.R_s * x[I_Q] + x_l * x[I_D] - emf) / params.L_M
    di_d = (v_d - params.R_s * x[I_D] - x_l * x[I_Q]) / params.L_M
    domega = (dq_torque(params, x) - params.B * omega - T_l) / params.J
    return jnp.stack([di_q, di_d, domega, params.pole_pairs * omega])


def dq_torque(params: MotorParams, x: jax.Array) -> jax.Array:
    """Electrical torque (N m) of the fundamental model: ``3/2 K1 k_e i_q``."""
    return 1.5 * K1 * params.k_e * x[I_Q]


def dq_phase_currents(x: jax.Array) -> jax.Array:
    """``(i_a, i_b, i_c)`` (A) of the fundamental model's state (they sum to zero)."""
    psi = x[THETA_E] + EMF_PHASE_OFFSET - jnp.asarray(_PHASE_SHIFTS)
    return x[I_Q] * jnp.sin(psi) + x[I_D] * jnp.cos(psi)


def dq_input_power(x: jax.Array, v_q, v_d) -> jax.Array:
    """Power into the stator (W), fundamental model: ``3/2 (v_q i_q + v_d i_d)``."""
    return 1.5 * (v_q * x[I_Q] + v_d * x[I_D])


def dq_copper_loss(params: MotorParams, x: jax.Array) -> jax.Array:
    """Ohmic loss (W), fundamental model: ``3/2 R_s (i_q^2 + i_d^2)``."""
    return 1.5 * params.R_s * (x[I_Q] ** 2 + x[I_D] ** 2)


def dq_magnetic_energy(params: MotorParams, x: jax.Array) -> jax.Array:
    """Energy in the inductances (J), fundamental model: ``3/4 L_M (i_q^2 + i_d^2)``."""
    return 0.75 * params.L_M * (x[I_Q] ** 2 + x[I_D] ** 2)


def problems(params: MotorParams) -> list[str]:
    """What is physically impossible in ``params`` (empty: nothing); see :mod:`uavuq_bayes.physical`."""
    out = []
    for name in POSITIVE_FIELDS:
        value = float(getattr(params, name))
        if not value > 0.0 or not math.isfinite(value):
            out.append(f"{name} must be positive, got {value:g}")
    if not isinstance(params.pole_pairs, int) or params.pole_pairs < 1:
        out.append(f"pole_pairs must be a positive integer, got {params.pole_pairs!r}")
    return out
