"""The motor calibration model: its dq trajectory, its design, its predictive and a short fit."""

import dataclasses
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest
from numpyro.infer import Predictive

from uavuq_bayes import datagen, datasets
from uavuq_bayes.datagen import motor as datagen_motor
from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.probabilistic import motor as pm

DATA = Path(__file__).resolve().parents[2] / "data"
SET_A = datagen_motor.SETS[0]
NOMINAL = mot.MotorParams()
# Two prior corners (about +-3 sigma of the registry log-normals, Eq. 4).
CORNERS = (
    dataclasses.replace(NOMINAL, B=2.4e-4, J=3.6e-5, R_s=0.070, L_M=7.2e-5, k_e=0.0281),
    dataclasses.replace(NOMINAL, B=0.4e-4, J=2.0e-5, R_s=0.094, L_M=9.6e-5, k_e=0.0250),
)
HORIZON = 0.12  # s: the RK4 transient (60 ms) and 60 ms of the linearised tail
N_WINDOWS = round(HORIZON / 1e-3) + 1


@jax.jit
def spin_up_window_means(motor, duty, voltage):
    """The model's window means at each (duty, voltage); the motor's parameters are traced
    arguments, so every motor shares one compilation."""
    return jax.vmap(
        lambda d, v: pm.spin_up_means(motor, d, v, n_samples=N_WINDOWS, sample_period=1e-3)
    )(duty, voltage)


def window_means_by_diffrax(motor, duty, voltage, n):
    """Reference: the powertrain's own "dq" mode through diffrax at rtol 1e-10."""
    # Parameters, duty and voltage as arrays: Python floats would be static to diffrax's jit,
    # one compilation per motor and operating point.
    params = jax.tree.map(jnp.asarray, pt.PowertrainParams(motor=motor))
    out = pt.simulate_powertrain(
        params, jnp.asarray(duty), (n - 1) * 1e-3, dt_save=1e-3, mode="dq",
        supply_voltage=jnp.asarray(voltage), rtol=1e-10, atol=1e-10,
    )  # fmt: skip
    y = np.asarray(out["state"])
    speed = np.diff(y[:, mot.THETA_E], prepend=0.0) / (motor.pole_pairs * 1e-3)
    return speed, np.diff(y[:, pt.Q_DRAWN], prepend=0.0) / 1e-3


@pytest.mark.parametrize("motor", (NOMINAL, *CORNERS), ids=("nominal", "corner+", "corner-"))
def test_spin_up_means_match_diffrax_dq_within_6_mrad_s_and_6_ma(motor):
    n = N_WINDOWS
    speed, current = (
        np.asarray(a)
        for a in spin_up_window_means(motor, jnp.array([0.3, 1.0]), jnp.array([11.1, 14.8]))
    )
    for k, (duty, volt) in enumerate([(0.3, 11.1), (1.0, 14.8)]):
        ref_speed, ref_current = window_means_by_diffrax(motor, duty, volt, n)
        # sigma_omega = 0.5 rad/s, sigma_current = 0.05 A in the shipped data.
        assert np.abs(speed[k] - ref_speed).max() < 6e-3
        assert np.abs(current[k] - ref_current).max() < 6e-3
        # The linearised tail's error is second order in the distance from the equilibrium:
        # it shrinks as the rotor settles (about 1e-4 rad/s at the end here).
        tail = np.abs(speed[k] - ref_speed)[round(pm.TRANSIENT_S / 1e-3) + 1 :]
        assert tail[-1] < 1e-3 and tail[-1] < 0.5 * tail.max()


def test_parameter_gradient_by_forward_sensitivities_matches_central_differences():
    def loss(log_theta, duty):
        motor = mot.MotorParams(*jnp.exp(log_theta))
        speed, current = pm.spin_up_means(motor, duty, 11.1, n_samples=61, sample_period=1e-3)
        return jnp.sum(speed) * 1e-3 + jnp.sum(current)

    x = jnp.log(jnp.array([getattr(NOMINAL, n) for n in pm.PARAMETER_NAMES]))
    grad = jax.jit(jax.grad(loss, argnums=(0, 1)))
    g_theta, g_duty = grad(x, 0.7)
    f = jax.jit(loss)
    h = 1e-5
    for i in range(5):
        e = jnp.zeros(5).at[i].set(h)
        fd = (f(x + e, 0.7) - f(x - e, 0.7)) / (2 * h)
        assert float(g_theta[i]) == pytest.approx(float(fd), rel=1e-6, abs=1e-9)
    # Inputs take the plain JVP route through the custom rule.
    fd_duty = (f(x, 0.7 + h) - f(x, 0.7 - h)) / (2 * h)
    assert float(g_duty) == pytest.approx(float(fd_duty), rel=1e-6)


def frame(n=200, dt=1e-3, duty=0.5, volt=11.1, speed=100.0):
    return pd.DataFrame(
        {
            "time_s": np.arange(n) * dt,
            "duty": np.full(n, duty),
            "supply_voltage_v": np.full(n, volt),
            "speed_rad_s": np.full(n, speed),
            "current_a": np.zeros(n),
        }
    )


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda f: f.assign(time_s=f.time_s + 0.01), "must start at 0"),
        (lambda f: f.assign(time_s=f.time_s * (1 + (f.index == 150) * 0.01)), "row 151: time_s"),
        (lambda f: f.assign(duty=np.where(f.index > 9, 0.6, 0.5)), "row 11: duty changes"),
        (lambda f: f.assign(supply_voltage_v=np.linspace(11.1, 10.8, len(f))), "constant within"),
    ],
)
def test_design_refuses_a_test_the_model_cannot_represent_naming_file_and_row(change, message):
    with pytest.raises(InputError, match=f"bad.csv: .*{message}"):
        pm.spin_up_tests([change(frame())], ["bad.csv"])


def test_design_refuses_tests_on_different_sample_periods():
    with pytest.raises(InputError, match="two.csv: sample period 0.002 s differs from 0.001 s"):
        pm.spin_up_tests([frame(), frame(dt=2e-3)], ["one.csv", "two.csv"])


def test_design_holds_out_every_fifth_sample_and_the_first_two_electrical_revolutions():
    # 100 rad/s and 14 pole pairs: two electrical revolutions take 8.98 ms.
    tests, observed = pm.spin_up_tests([frame(150), frame(200)], ["short", "long"])
    fit = np.asarray(tests.speed_fit)
    assert fit.shape == (2, 200) and observed["speed_rad_s"].shape == (2, 200)
    assert not fit[0, 150:].any() and not np.asarray(tests.valid)[0, 150:].any()
    assert not fit[:, :8].any() and fit[1, 8]  # sample 9 is held out
    k = np.arange(200)
    assert not fit[1, k % 5 == 4].any() and fit[1, (k % 5 != 4) & (k >= 9)].all()
    held = np.asarray(tests.held_out)
    assert held[1, 9::5].all() and held[1].sum() == len(range(9, 200, 5))
    assert np.array_equal(np.asarray(tests.current_fit), fit)


@pytest.fixture(scope="module")
def short_tests():
    """Motor "a" at duties 0.5 and 0.9, cut to 150 ms: transient and some steady state."""
    frames = [datasets.load_motor(DATA / SET_A.file_name(d)).iloc[:151] for d in (0.5, 0.9)]
    return pm.spin_up_tests(frames, [SET_A.file_name(d) for d in (0.5, 0.9)])


def test_prior_predictive_1000_draws_are_finite_and_the_speeds_plausible(short_tests):
    tests, _ = short_tests
    draws = Predictive(pm.motor_model, num_samples=1000)(jax.random.key(0), tests)
    speed, current = np.asarray(draws["speed_rad_s"]), np.asarray(draws["current_a"])
    assert speed.shape == (1000, 2, 151) and np.isfinite(speed).all()
    assert np.isfinite(current).all()
    # No-load speed bound: the phase-voltage fundamental over the back-EMF constant.
    final = speed[:, :, -20:].mean(axis=-1)
    bound = np.asarray(tests.duty * tests.supply_voltage) / (2 * mot.K1 * 0.0265 * 0.9)
    assert (final > 0).all() and (final < bound).all()
    # The inrush peaks within the first milliseconds, then the current settles below 1 A.
    assert (current[:, :, 1:4].max(axis=-1) > 2.0).mean() > 0.99
    assert (np.abs(current[:, :, -20:].mean(axis=-1)) < 1.0).all()


def test_short_fit_on_reduced_shipped_data_covers_the_true_parameters(saved_posterior):
    posterior = saved_posterior.posterior
    for name in pm.PARAMETER_NAMES:
        low, high = np.quantile(np.asarray(posterior[name]), [0.05, 0.95])
        assert low <= getattr(SET_A.motor, name) <= high, (name, low, high)
    # The data, not the prior, set k_e and B: intervals far narrower than the prior's.
    for name, prior_sd in (("k_e", 0.02), ("B", 0.3)):
        assert np.std(np.log(np.asarray(posterior[name]))) < prior_sd / 5


def test_posterior_as_batched_motor_params_runs_the_physics_per_draw():
    import arviz as az

    rng = np.random.default_rng(0)
    post = {
        n: getattr(NOMINAL, n) * np.exp(0.01 * rng.standard_normal((2, 3)))
        for n in pm.PARAMETER_NAMES
    }
    motors = pm.motor_params_from_posterior(az.from_dict(posterior=post))
    assert motors.J.shape == (6,) and motors.pole_pairs == NOMINAL.pole_pairs
    speed, _ = jax.vmap(lambda m: pm.spin_up_means(m, 0.5, 11.1, n_samples=51, sample_period=1e-3))(
        motors
    )
    assert speed.shape == (6, 51)
    assert float(speed[2, -1]) == pytest.approx(
        float(pt.steady_speed(pt.PowertrainParams(motor=mot.MotorParams(
            *(post[n].reshape(-1)[2] for n in pm.PARAMETER_NAMES)
        )), 11.1, 0.5)), rel=1e-3,
    )  # fmt: skip


def test_motor_problem_holds_no_truth_and_stores_the_fitted_points_flat():
    from uavuq_bayes.inference import problems

    paths = [DATA / SET_A.file_name(d) for d in SET_A.duties]
    problem = problems.motor(paths)
    assert not any(k.startswith("true_") for k in problem.attrs)
    assert problem.observed["speed_rad_s"].shape == (4, 501)
    assert set(problem.var_names) >= {"B", "J", "R_s", "L_M", "k_e", "sigma_omega"}
    points = problem.labels.points["speed_rad_s"]
    tests = problem.data["tests"]
    assert np.array_equal(points.fitted, np.asarray(tests.speed_fit))
    assert np.array_equal(points.held_out, np.asarray(tests.held_out))
    assert points.coords["test"][2, 7] == paths[2].stem


@pytest.fixture(scope="module")
def saved_posterior(tmp_path_factory):
    """The suite's small motor fit (motor "a" cut to 150 ms, two tests), written and read back."""
    import arviz as az

    from tests.posteriors import TINY_MOTOR_FIT, tiny_motor_files
    from uavuq_bayes.inference.calibrate import calibrate

    folder = tmp_path_factory.mktemp("motor")
    out = folder / "motor.nc"
    calibrate("motor", tiny_motor_files(folder), out, seed=1, **TINY_MOTOR_FIT)
    return az.from_netcdf(out)


def test_saved_motor_posterior_has_pointwise_log_likelihood_without_masked_points(
    saved_posterior,
):
    import arviz as az

    idata = saved_posterior
    ll = idata.log_likelihood["speed_rad_s"]
    assert ll.dims == ("chain", "draw", "point") and np.isfinite(ll.values).all()
    assert (ll.values != 0).all()  # held-out and unsettled samples are dropped, not zeros
    assert set(idata.observed_data["speed_rad_s"].coords) == {"test", "time_s"}
    assert idata.posterior_predictive["speed_rad_s"].shape == ll.shape  # chain and draw kept
    assert idata.predictions["speed_rad_s"].sizes["point_held_out"] > 0
    assert list(idata.constant_data["duty"].values) == [0.5, 0.9]
    assert idata.posterior["k_e"].attrs["uncertainty"] == "model_parameter"
    loo = az.loo(idata, var_name="speed_rad_s", pointwise=True)
    assert loo.n_data_points > 1 and np.isfinite(loo.pareto_k.values).all()
    assert np.isfinite(az.loo_pit(idata, y="speed_rad_s")).all()


def test_arviz_plots_run_on_a_saved_motor_posterior(saved_posterior):
    import arviz as az
    import matplotlib

    matplotlib.use("Agg")
    az.plot_ppc(saved_posterior, var_names=["speed_rad_s"], num_pp_samples=10)
    az.plot_trace(saved_posterior, var_names=["B", "k_e"])


def test_regenerating_a_shipped_file_gives_the_same_bytes():
    path = DATA / SET_A.file_name(SET_A.duties[0])
    frame = datagen_motor.spin_up_test(SET_A, SET_A.duties[0], SET_A.seed)
    assert frame.to_csv(index=False, float_format="%.6f") == path.read_text()  # as datagen writes
    assert datasets.manifest_entry(path)["sha256"] == datagen.sha256(path)
