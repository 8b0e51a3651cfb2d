"""Coupled powertrain: energy balance, steady speed, spin-up, battery coupling, gradients."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import uavuq_bayes  # noqa: F401  (float64)
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.physics import propeller as prop

PARAMS = pt.PowertrainParams()
OPERATING_POINTS = ((12.0, 0.5), (4.0, 1.0))  # (supply V, duty)
T_END, DT_SAVE = 0.3, 1e-3
MODES = tuple(pt.mode(name) for name in pt.MODES)


@pytest.fixture(scope="module")
def runs():
    """Spin-ups from rest in the three modes at two operating points (one compile per mode)."""
    return {
        (mode.name, V, duty): pt.simulate_powertrain(
            PARAMS, duty, T_END, dt_save=DT_SAVE, mode=mode, supply_voltage=V
        )
        for mode in MODES
        for V, duty in OPERATING_POINTS
    }


def _steady(out):
    return float(np.mean(out["speed_rad_s"][-100:]))  # the last 0.1 s


@pytest.mark.parametrize("mode", MODES, ids=pt.MODES)
def test_energy_balance_of_a_spin_up_closes_within_1_percent(runs, mode):
    """Input = copper + friction + propeller work + change of magnetic and kinetic energy."""
    for V, duty in OPERATING_POINTS:
        y = runs[(mode.name, V, duty)]["state"]
        error = float(pt.energy_balance_error(PARAMS, y[0], y[-1], mode))
        assert abs(error) < 0.01 * float(y[-1, pt.E_IN])


@pytest.mark.parametrize("mode", MODES, ids=pt.MODES)
def test_steady_speed_matches_the_torque_back_emf_balance_within_0p25_percent(runs, mode):
    """The analytic balance keeps only the back-EMF fundamental; the trapezoid's harmonic
    currents and the PWM ripple shift the mean torque by well under 0.25 %."""
    for V, duty in OPERATING_POINTS:
        analytic = float(pt.steady_speed(PARAMS, V, duty))
        assert abs(_steady(runs[(mode.name, V, duty)]) / analytic - 1) < 2.5e-3


def test_dq_steady_state_is_the_analytic_balance(runs):
    for V, duty in OPERATING_POINTS:
        out = runs[("dq", V, duty)]
        np.testing.assert_allclose(
            out["speed_rad_s"][-1], pt.steady_speed(PARAMS, V, duty), rtol=1e-6
        )


def test_averaged_and_switching_modes_agree_on_steady_speed_within_2_percent(runs):
    for V, duty in OPERATING_POINTS:
        switching, averaged = (
            _steady(runs[("switching", V, duty)]),
            _steady(runs[("averaged", V, duty)]),
        )
        assert abs(switching / averaged - 1) < 0.02


@pytest.mark.parametrize("mode", MODES, ids=pt.MODES)
def test_speed_rises_from_rest_to_a_plateau(runs, mode):
    for V, duty in OPERATING_POINTS:
        w = np.asarray(runs[(mode.name, V, duty)]["speed_rad_s"])
        steady = _steady(runs[(mode.name, V, duty)])
        assert w[0] == 0.0 and steady > 0
        assert np.argmax(w > 0.9 * steady) < 20  # within 20 ms
        assert np.all(np.abs(w[50:] / steady - 1) < 0.03)  # settled after 50 ms


def test_spin_up_is_faster_with_smaller_inertia():
    def t90(J):
        params = dataclasses.replace(PARAMS, motor=dataclasses.replace(PARAMS.motor, J=J))
        w = pt.simulate_powertrain(
            params, 1.0, 0.1, dt_save=1e-4, mode=pt.DQ(), supply_voltage=4.0
        )["speed_rad_s"]
        return jnp.argmax(w > 0.9 * w[-1]) * 1e-4

    J = PARAMS.motor.J
    times = np.asarray(jax.vmap(t90)(jnp.array([0.5 * J, J, 4.0 * J])))
    assert np.all(np.diff(times) > 0), times


@pytest.fixture(scope="module")
def battery_run():
    """A 3-cell pack driving a heavier propeller for a minute (rotor-frame model)."""
    params = pt.PowertrainParams(
        battery=bat.BatteryParams(),
        propeller=prop.PropellerParams(c_q=1000 * 5.42e-7),
        n_series=3,
    )
    return params, pt.simulate_powertrain(params, 1.0, 60.0, dt_save=0.5, mode=pt.DQ())


def test_a_long_run_discharges_the_battery_by_the_charge_the_inverter_drew(battery_run):
    params, out = battery_run
    q = np.asarray(out["charge_drawn_c"])
    soc = np.asarray(out["soc"])
    assert q[-1] > 30.0  # coulombs: a real discharge
    np.testing.assert_allclose(soc[0] - soc, q / params.battery.q_mobile, rtol=1e-9, atol=1e-12)
    v = np.asarray(out["battery_voltage_v"])
    assert v[-1] < v[1] < v[0] <= 3 * 4.2
    y = out["state"]
    assert abs(float(pt.energy_balance_error(params, y[0], y[-1], pt.DQ()))) < 1e-6 * float(
        y[-1, pt.E_IN]
    )


def test_switching_mode_battery_current_is_the_charge_the_cell_loses():
    params = pt.PowertrainParams(battery=bat.BatteryParams())
    out = pt.simulate_powertrain(params, 1.0, 0.01, dt_save=1e-4, mode=pt.Switching())
    q_n = out["state"][:, pt.BATTERY][:, [bat.Q_B_N, bat.Q_S_N]].sum(axis=1)
    # atol: round-off of q_n (about 7.6e3 C, eps 2e-16) summed over 3200 steps is ~5e-9 C.
    np.testing.assert_allclose(q_n[0] - q_n, out["charge_drawn_c"], rtol=1e-9, atol=1e-8)
    assert float(out["charge_drawn_c"][-1]) > 0.0


def test_fixed_supply_reports_its_voltage_as_the_battery_voltage(runs):
    out = runs[("averaged", 12.0, 0.5)]
    np.testing.assert_array_equal(out["battery_voltage_v"], 12.0)
    assert "soc" not in out
    assert list(out)[: len(pt.OUTPUT_NAMES) - 1] == list(pt.OUTPUT_NAMES[:-1])


def test_dq_mode_gradients_match_finite_differences():
    """NUTS differentiates the rotor-frame model w.r.t. B, J, R_s, L_M, k_e."""

    def loss(motor):
        params = dataclasses.replace(PARAMS, motor=motor)
        out = pt.simulate_powertrain(
            params,
            0.5,
            0.02,
            dt_save=1e-3,
            mode=pt.DQ(),
            supply_voltage=12.0,
            rtol=1e-10,
            atol=1e-10,
        )
        return jnp.sum(out["speed_rad_s"] ** 2) * 1e-4 + jnp.sum(out["battery_current_a"])

    grad = jax.grad(loss)(PARAMS.motor)
    for name in ("B", "J", "R_s", "L_M", "k_e"):
        value = getattr(PARAMS.motor, name)
        step = 1e-5 * value
        up = loss(dataclasses.replace(PARAMS.motor, **{name: value + step}))
        down = loss(dataclasses.replace(PARAMS.motor, **{name: value - step}))
        np.testing.assert_allclose(getattr(grad, name), (up - down) / (2 * step), rtol=1e-4)


def test_fixed_step_averaged_mode_follows_the_adaptive_solve(runs):
    out = pt.simulate_powertrain(PARAMS, 0.5, T_END, dt_save=DT_SAVE, supply_voltage=12.0, dt=1e-4)
    adaptive = runs[("averaged", 12.0, 0.5)]["speed_rad_s"]
    np.testing.assert_allclose(out["speed_rad_s"], adaptive, atol=1e-3 * float(adaptive[-1]))


@pytest.mark.parametrize("mode", (pt.Averaged(), pt.DQ()), ids=("averaged", "dq"))
def test_fixed_rk4_steps_converge_and_close_the_energy_balance(mode):
    """dt = 2.2e-4 does not divide dt_save = 1e-3: five steps of 2e-4 are taken per interval,
    so halving dt (ten steps of 1e-4) must cut the error against a tight solve by 2^4 for the
    smooth dq field (measured 16.9) and by at least 2^2 for the averaged one, whose
    trapezoidal back-EMF has corners that RK4 steps across (measured 6.3, then 4.4)."""
    V, duty, t_end = 12.0, 0.5, 0.05
    tight = pt.simulate_powertrain(
        PARAMS, duty, t_end, dt_save=DT_SAVE, mode=mode, supply_voltage=V, rtol=1e-11, atol=1e-11
    )["state"]
    errors = {}
    for dt in (2.2e-4, 1e-4):
        y = pt.simulate_powertrain(
            PARAMS, duty, t_end, dt_save=DT_SAVE, mode=mode, supply_voltage=V, dt=dt
        )["state"]
        assert y.shape == tight.shape
        errors[dt] = float(jnp.max(jnp.abs(y[:, pt.mot.OMEGA_M] - tight[:, pt.mot.OMEGA_M])))
        balance = float(pt.energy_balance_error(PARAMS, y[0], y[-1], mode))
        assert abs(balance) < 1e-3 * float(y[-1, pt.E_IN])
    assert errors[2.2e-4] / errors[1e-4] > (12.0 if isinstance(mode, pt.DQ) else 3.5)


def test_switching_mode_refuses_a_step_that_cannot_resolve_the_carrier():
    with pytest.raises(ValueError, match="too large for the switching mode"):
        pt.simulate_powertrain(
            PARAMS, 0.5, 0.01, dt_save=1e-3, dt=1e-4, mode=pt.Switching(), supply_voltage=4.0
        )
    with pytest.raises(ValueError, match="supply_voltage"):
        pt.simulate_powertrain(PARAMS, 0.5, 0.01, dt_save=1e-3)


def test_a_mode_name_is_parsed_once_into_its_type_and_runs_the_same():
    assert [type(m) for m in MODES] == [pt.Switching, pt.Averaged, pt.DQ]
    assert pt.mode(pt.DQ()) == pt.DQ() and pt.VectorField("dq") == pt.VectorField(pt.DQ())
    with pytest.raises(ValueError, match=r"mode must be one of \('switching', 'averaged', 'dq'\)"):
        pt.mode("rotor")
    by_name, by_type = (
        pt.simulate_powertrain(PARAMS, 0.5, 0.01, dt_save=1e-3, mode=m, supply_voltage=12.0)
        for m in ("dq", pt.DQ())
    )
    for name in pt.OUTPUT_NAMES:
        if name in by_name:
            np.testing.assert_array_equal(by_name[name], by_type[name])


def test_a_name_where_a_mode_object_is_expected_is_refused_not_misread():
    y = pt.initial_state(PARAMS)
    with pytest.raises(TypeError, match="expected a Mode"):
        pt.energy_balance_error(PARAMS, y, y, "dq")
    with pytest.raises(TypeError, match="expected a Mode"):
        pt.outputs(PARAMS, 0.0, y, 0.5, 12.0, "dq")
