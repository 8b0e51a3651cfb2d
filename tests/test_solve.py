"""The integrator: event location, batching, and its own numerical error."""

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from uavuq_bayes import inputs, solve
from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import battery as bat

DEFAULT = bat.BatteryParams()
LOAD = inputs.ConstantCurrent(2.0)


def test_eod_time_is_the_interpolated_crossing_not_a_step_boundary():
    sol = solve.simulate_battery(DEFAULT, LOAD, dt=1.0)
    t_eod = float(sol.t_event)
    assert t_eod != round(t_eod)  # not on the output grid
    assert float(bat.voltage(DEFAULT, sol.y_final)) == pytest.approx(DEFAULT.V_EOD, abs=1e-9)


def test_solver_numerical_error_on_eod_and_voltage_is_below_a_millisecond_and_microvolt():
    """The paper's method / numerical-error uncertainty, measured: two solvers, two tolerances."""
    loose = solve.battery_trajectory(DEFAULT, LOAD, dt=10.0, solver="tsit5", rtol=1e-6, atol=1e-6)
    tight = solve.battery_trajectory(
        DEFAULT, LOAD, dt=10.0, solver="dopri8", rtol=1e-12, atol=1e-12
    )
    d_eod = abs(float(loose["eod_s"]) - float(tight["eod_s"]))
    n = min(len(loose["time_s"]), len(tight["time_s"])) - 1
    d_v = float(
        np.max(np.abs(np.asarray(loose["voltage_v"][:n]) - np.asarray(tight["voltage_v"][:n])))
    )
    # Forward Euler at 1 s, the paper's Eq. (2) scheme, for scale.
    euler = solve.battery_trajectory(DEFAULT, LOAD, dt=10.0, solver="euler", fixed_dt=1.0)
    d_eod_euler = abs(float(euler["eod_s"]) - float(tight["eod_s"]))
    print(
        f"\nnumerical error vs dopri8 1e-12: tsit5 1e-6 |dEOD| = {d_eod:.2e} s, "
        f"max|dV| = {d_v:.2e} V; euler 1 s |dEOD| = {d_eod_euler:.2e} s"
    )
    assert d_eod < 1e-3 * float(tight["eod_s"]) / 100  # far below the 0.1 % reference budget
    assert d_v < 1e-4
    assert d_eod_euler > d_eod


def test_batched_eod_times_equal_one_at_a_time():
    q = jnp.array([7000.0, 7600.0, 8200.0])
    batch = solve.eod_times(DEFAULT, LOAD, {"q_mobile": q})
    # Each value as a 0-d array: a Python float is static to the solver's jit, a compilation
    # per value.
    single = [float(solve.eod_time(dataclasses.replace(DEFAULT, q_mobile=v), LOAD)) for v in q]
    np.testing.assert_allclose(np.asarray(batch), single, rtol=1e-10)
    assert np.all(np.diff(np.asarray(batch)) > 0)


def test_piecewise_jump_is_stepped_onto():
    load = inputs.piecewise([0.0, 100.0], [0.0, 3.0])
    out = solve.battery_trajectory(DEFAULT, load, 200.0, dt=1.0, until_eod=False)
    v = np.asarray(out["voltage_v"])
    # At rest for 100 s the terminal voltage does not move; the step then pulls it down.
    assert np.ptp(v[:100]) < 1e-9
    assert v[150] < v[99] - 0.05


def test_load_limits_are_the_short_circuit_current_and_the_matched_load_power():
    i_max, p_max = solve.load_limits(DEFAULT)
    v_full = float(bat.voltage(DEFAULT, bat.initial_state(DEFAULT)))
    assert i_max == pytest.approx(v_full / DEFAULT.R_o)
    assert p_max == pytest.approx(v_full * i_max / 4)
    solve.check_load(DEFAULT, inputs.ConstantCurrent(0.99 * i_max))
    with pytest.raises(InputError, match=r"mission.csv: row 2: power 40 W .*at most 37.47 W"):
        solve.check_load(DEFAULT, inputs.piecewise([0.0, 1.0], [8.0, 40.0], "power"), "mission.csv")


def test_a_discharge_past_empty_stops_there_and_says_so():
    out = solve.battery_trajectory(DEFAULT, LOAD, 5000.0, dt=50.0, until_eod=False)
    stop = out["stop"]
    assert 3600 < stop.t_s < 3700 and "the cell is empty" in stop.message()
    assert float(out["time_s"][-1]) == pytest.approx(stop.t_s)
    assert np.isinf(float(out["eod_s"]))
    ran = solve.battery_trajectory(DEFAULT, LOAD, 500.0, dt=50.0, until_eod=False)
    assert ran["stop"] is None
