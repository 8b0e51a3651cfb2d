"""BLDC motor (Appendix B): the two-current equations, back-EMF, torque, fundamental model."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import uavuq_bayes  # noqa: F401  (float64)
from uavuq_bayes import physical
from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import motor as mot

PARAMS = mot.MotorParams()
RNG = np.random.default_rng(20190923)


def _random_case():
    x = jnp.array([RNG.normal(0, 3), RNG.normal(0, 3), RNG.uniform(10, 500), RNG.uniform(0, 40)])
    legs = RNG.uniform(0.0, 12.0, size=3)  # leg potentials v_a, v_b, v_c (V)
    return x, legs


def _phase_model_current_rates(params, x, legs):
    """d(i_a, i_b, i_c)/dt from the three phase equations with a floating neutral.

    Summing them with i_a + i_b + i_c = 0 fixes the neutral: v_n = (sum v - sum e) / 3.
    """
    e = np.asarray(mot.back_emf(params, x))
    i = np.asarray(mot.phase_currents(x))
    v_n = (legs.sum() - e.sum()) / 3.0
    return (legs - v_n - params.R_s * i - e) / params.L_M


def test_two_current_equations_follow_from_the_phase_equations():
    for _ in range(20):
        x, legs = _random_case()
        v_ab, v_bc = legs[0] - legs[1], legs[1] - legs[2]
        dx = np.asarray(mot.derivatives(PARAMS, x, v_ab, v_bc, 0.01))
        np.testing.assert_allclose(
            dx[:2], _phase_model_current_rates(PARAMS, x, legs)[:2], rtol=1e-12
        )


def test_printed_b3_lacks_one_third_and_its_second_row_is_the_equation_of_i_a_minus_i_c():
    x, legs = _random_case()
    v = np.array([legs[0] - legs[1], legs[1] - legs[2]])
    e = np.asarray(mot.back_emf(PARAMS, x))
    i = np.asarray(mot.phase_currents(x))
    L, R = PARAMS.L_M, PARAMS.R_s
    printed = (
        -R / L * i[:2]
        + np.array([[2, 1], [1, 1]]) @ v / L
        - np.array([[2, -1, -1], [1, 0, -1]]) @ e / L
    )
    true = _phase_model_current_rates(PARAMS, x, legs)
    assert abs(printed[1] - true[1]) > 1.0  # the printed second row is not di_b/dt
    # Row 1: the input terms are three times those of di_a/dt.
    np.testing.assert_allclose(printed[0] + R / L * i[0], 3 * (true[0] + R / L * i[0]), rtol=1e-12)
    # Row 2: L d(i_a - i_c)/dt + R (i_a - i_c) = v_ab + v_bc - e_a + e_c.
    np.testing.assert_allclose(
        printed[1] + R / L * i[1], (true[0] - true[2]) + R / L * (i[0] - i[2]), rtol=1e-12
    )


def test_back_emf_shape_matches_the_reference_trapezoids():
    from progpy.models.dcmotor import backemf

    thetas = np.linspace(0.0, 2 * np.pi, 721, endpoint=False)
    ours = np.asarray(jax.vmap(mot.back_emf_shape)(thetas))
    np.testing.assert_allclose(ours, [backemf(float(th)) for th in thetas], atol=1e-12)
    # The angle is never wrapped in the state: shapes are 2 pi periodic.
    np.testing.assert_allclose(
        mot.back_emf_shape(0.3 + 2e3 * np.pi), mot.back_emf_shape(0.3), atol=1e-9
    )


def test_derivatives_match_the_reference_dcmotor_when_its_neutral_carries_no_current():
    """progpy's DCMotor ties the neutral to ground; with sum(v - e) = 0 no neutral current
    flows and the two models must agree term by term (currents, speed, angle)."""
    from progpy.models import DCMotor

    B = 2e-4
    ref = DCMotor(B=B)
    params = mot.MotorParams(B=B)
    x = jnp.array([1.5, -0.4, 120.0, 2.0])
    e = np.asarray(mot.back_emf(params, x))
    legs = e + np.array([0.3, -0.1, -0.2])  # sum(v - e) = 0
    t_l = 3e-3
    state = ref.StateContainer({"i_a": 1.5, "i_b": -0.4, "i_c": -1.1, "v_rot": 120.0, "theta": 2.0})
    u = ref.InputContainer({"v_a": legs[0], "v_b": legs[1], "v_c": legs[2], "t_l": t_l})
    dt = 1e-7
    before = np.array(state.matrix[:, 0], dtype=float)
    after = np.array(ref.next_state(state, u, dt).matrix[:, 0], dtype=float)
    rate_ref = (after - before) / dt
    dx = np.asarray(mot.derivatives(params, x, legs[0] - legs[1], legs[1] - legs[2], t_l))
    np.testing.assert_allclose(dx[[0, 1, 2, 3]], rate_ref[[0, 1, 3, 4]], rtol=1e-6)


def test_electrical_torque_is_emf_dot_current_over_speed_and_finite_at_rest():
    x, _ = _random_case()
    e, i = mot.back_emf(PARAMS, x), mot.phase_currents(x)
    np.testing.assert_allclose(
        mot.electrical_torque(PARAMS, x), jnp.dot(e, i) / x[mot.OMEGA_M], rtol=1e-12
    )
    at_rest = x.at[mot.OMEGA_M].set(0.0)
    torque = mot.electrical_torque(PARAMS, at_rest)
    assert np.isfinite(torque) and abs(torque) > 0
    grad = jax.grad(lambda w: mot.electrical_torque(PARAMS, x.at[mot.OMEGA_M].set(w)))(0.0)
    assert grad == 0.0


def test_input_power_is_the_sum_of_phase_powers():
    x, legs = _random_case()
    i = np.asarray(mot.phase_currents(x))
    p = mot.input_power(x, legs[0] - legs[1], legs[1] - legs[2])
    np.testing.assert_allclose(p, legs @ i, rtol=1e-12)


def test_k1_is_the_fundamental_of_the_unit_trapezoid():
    theta = np.linspace(0.0, 2 * np.pi, 36_000, endpoint=False)
    f_a = np.asarray(jax.vmap(mot.back_emf_shape)(theta))[:, 0]
    fundamental = 2 * np.mean(f_a * np.sin(theta + mot.EMF_PHASE_OFFSET))
    np.testing.assert_allclose(fundamental, mot.K1, rtol=1e-8)
    np.testing.assert_allclose(
        2 * np.mean(f_a * np.cos(theta + mot.EMF_PHASE_OFFSET)), 0.0, atol=1e-9
    )


def test_dq_model_is_the_phase_model_with_sinusoidal_back_emf():
    """Driving the abc equations with the fundamental back-EMF and balanced sinusoidal
    voltages, the phase currents built from (i_q, i_d) obey the dq rates."""
    x_dq = jnp.array([2.0, -0.7, 150.0, 1.1])
    v_q, v_d = 3.0, 0.4
    psi = x_dq[3] + mot.EMF_PHASE_OFFSET - jnp.array([0.0, 2 * math.pi / 3, 4 * math.pi / 3])
    i_abc = mot.dq_phase_currents(x_dq)
    e_abc = mot.K1 * PARAMS.k_e * x_dq[2] * jnp.sin(psi)
    v_abc = v_q * jnp.sin(psi) + v_d * jnp.cos(psi)
    di_abc = (v_abc - PARAMS.R_s * i_abc - e_abc) / PARAMS.L_M
    dx = mot.dq_derivatives(PARAMS, x_dq, v_q, v_d, 0.0)

    def currents(state):
        return mot.dq_phase_currents(state)

    _, di_from_dq = jax.jvp(currents, (x_dq,), (dx,))
    np.testing.assert_allclose(di_from_dq, di_abc, rtol=1e-10)
    np.testing.assert_allclose(
        mot.dq_torque(PARAMS, x_dq), jnp.dot(e_abc, i_abc) / x_dq[2], rtol=1e-10
    )
    np.testing.assert_allclose(
        mot.dq_input_power(x_dq, v_q, v_d), jnp.dot(v_abc, i_abc), rtol=1e-10
    )


def test_mechanical_spin_up_rises_to_omega_n_faster_with_smaller_inertia():
    omega_n = 675 * 2 * math.pi / 60  # rad/s, paper Fig. 8
    ts = jnp.linspace(0.0, 5.0, 501)
    slow = mot.mechanical_spin_up(PARAMS, omega_n, ts)
    fast = mot.mechanical_spin_up(mot.MotorParams(J=PARAMS.J / 2), omega_n, ts)
    assert slow[0] == 0.0 and bool(jnp.all(jnp.diff(slow) > 0))
    tau = PARAMS.J / PARAMS.B
    np.testing.assert_allclose(
        mot.mechanical_spin_up(PARAMS, omega_n, tau), omega_n * (1 - math.exp(-1))
    )
    assert bool(jnp.all(fast[1:] > slow[1:]))
    # It solves J dw/dt = B (omega_n - w).
    w, dw = jax.jvp(lambda t: mot.mechanical_spin_up(PARAMS, omega_n, t), (0.3,), (1.0,))
    np.testing.assert_allclose(PARAMS.J * dw, PARAMS.B * (omega_n - w), rtol=1e-12)


def test_validate_rejects_non_positive_parameters():
    for name in mot.POSITIVE_FIELDS:
        with pytest.raises(InputError, match=f"{name} must be positive"):
            physical.check(mot.MotorParams(**{name: 0.0}), "motor.yaml")
    with pytest.raises(InputError, match="pole_pairs"):
        physical.check(mot.MotorParams(pole_pairs=0))
    assert physical.check(PARAMS) is PARAMS
