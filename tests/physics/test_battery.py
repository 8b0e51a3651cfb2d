"""The electrochemistry battery against NASA's progpy and against its own invariants."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uavuq_bayes import inputs, physical, solve
from uavuq_bayes.physics import battery as bat

progpy_models = pytest.importorskip("progpy.models")

DEFAULT = bat.BatteryParams()


def progpy_discharge(load_fn, dt=0.5):
    """progpy's BatteryElectroChemEOD to EOD with RK4 at ``dt``, sampled every second."""
    model = progpy_models.BatteryElectroChemEOD()

    def future_loading(t, x=None):
        v = 4.19 if x is None else float(np.squeeze(model.output(x)["v"]))
        return model.InputContainer({"i": load_fn(t, v)})

    result = model.simulate_to_threshold(
        future_loading, dt=dt, save_freq=1.0, integration_method="rk4", events=["EOD"]
    )
    times = np.asarray(result.times)
    volts = np.array([float(np.squeeze(z["v"])) for z in result.outputs])
    return times, volts


LOADS = {
    "current_2a": (inputs.ConstantCurrent(2.0), lambda t, v: 2.0),
    "power_8w": (inputs.ConstantPower(8.0), lambda t, v: 8.0 / v),
    "piecewise_current": (
        inputs.piecewise([0.0, 600.0, 1500.0], [1.0, 3.0, 2.0]),
        lambda t, v: 1.0 if t < 600.0 else (3.0 if t < 1500.0 else 2.0),
    ),
}


@pytest.mark.parametrize("name", list(LOADS))
def test_voltage_and_eod_match_progpy_within_2mv_and_0p1_percent(name):
    load, load_fn = LOADS[name]
    ref_t, ref_v = progpy_discharge(load_fn)
    ours = solve.battery_trajectory(DEFAULT, load, dt=1.0)
    eod = float(ours["eod_s"])
    # progpy stops on the first step past the threshold: its EOD is known to within dt.
    assert abs(eod - ref_t[-1]) / ref_t[-1] < 1e-3, (eod, ref_t[-1])
    common = ref_t[ref_t <= min(eod, ref_t[-1]) - 1.0]
    v_ours = np.interp(common, np.asarray(ours["time_s"]), np.asarray(ours["voltage_v"]))
    v_ref = np.interp(common, ref_t, ref_v)
    rms = float(np.sqrt(np.mean((v_ours - v_ref) ** 2)))
    assert rms <= 2e-3, rms


@jax.jit
def _discharge(q_mobile, R_o, t_diffusion, current):
    params = dataclasses.replace(DEFAULT, q_mobile=q_mobile, R_o=R_o, t_diffusion=t_diffusion)
    sol = solve.simulate_battery(
        params, inputs.ConstantCurrent(current), 20_000.0, dt=20.0, max_steps=20_000
    )
    q_total = jnp.sum(sol.ys[:, :4], axis=1)
    x_p, x_n = jax.vmap(lambda x: bat.mole_fractions(params, x))(sol.ys)
    v = jax.vmap(lambda x: bat.voltage(params, x))(sol.ys)
    return sol.valid, q_total, x_p + x_n, v, params.q_max, sol.event_happened


realistic = dict(
    q_mobile=st.floats(6000.0, 9000.0),
    R_o=st.floats(0.05, 0.25),
    t_diffusion=st.floats(3e6, 1.5e7),
    current=st.floats(0.5, 4.0),
)


@settings(max_examples=20, deadline=None)
@given(**realistic)
def test_charge_conserved_mole_fractions_sum_to_one_voltage_non_increasing(
    q_mobile, R_o, t_diffusion, current
):
    valid, q_total, x_sum, v, q_max, reached = _discharge(q_mobile, R_o, t_diffusion, current)
    valid = np.asarray(valid)
    q_total, x_sum, v = (np.asarray(a)[valid] for a in (q_total, x_sum, v))
    assert bool(reached)
    np.testing.assert_allclose(q_total, float(q_max), rtol=1e-9)
    np.testing.assert_allclose(x_sum, 1.0, rtol=1e-9)
    assert np.all(np.isfinite(v))
    # Non-increasing up to the solver tolerance (1e-8 relative on ~4 V).
    assert np.all(np.diff(v) <= 1e-6), np.max(np.diff(v))


def test_initial_state_is_full_charge_with_reference_voltage():
    x0 = bat.initial_state(DEFAULT)
    assert float(bat.state_of_charge(DEFAULT, x0)) == pytest.approx(1.0)
    # progpy's initial output voltage for the default cell is 4.19135 V.
    assert float(bat.voltage(DEFAULT, x0)) == pytest.approx(4.191350, abs=1e-6)


def test_derivatives_are_differentiable_in_parameters():
    def eod(q_mobile, R_o):
        params = dataclasses.replace(DEFAULT, q_mobile=q_mobile, R_o=R_o)
        return solve.eod_time(params, inputs.ConstantCurrent(2.0))

    d_q, d_r = jax.grad(eod, argnums=(0, 1))(7600.0, 0.117215)
    assert np.isfinite(d_q) and d_q > 0  # more charge, later EOD
    assert np.isfinite(d_r) and d_r < 0  # more resistance, earlier EOD
    # EOD ~ q_mobile / i: the sensitivity is of order 1/i = 0.5 s per coulomb.
    assert 0.2 < float(d_q) < 0.6


def test_validate_rejects_negative_resistance_and_zero_capacity():
    from uavuq_bayes.errors import InputError

    with pytest.raises(InputError, match="R_o must be positive"):
        physical.check(dataclasses.replace(DEFAULT, R_o=-0.1))
    with pytest.raises(InputError, match="q_mobile must be positive"):
        physical.check(dataclasses.replace(DEFAULT, q_mobile=0.0))
