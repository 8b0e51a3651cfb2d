"""The conjugate OCV stage (:mod:`uavuq_bayes.probabilistic.ocv`)."""

import jax.numpy as jnp
import numpy as np

import uavuq_bayes  # noqa: F401  (float64)
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import ocv


def default_cell_points(eta_v: float, seed: int = 0) -> tuple[ocv.OcvPoints, np.ndarray]:
    """OCV of the default cell by the physics module, a low-rate discharge offset by ``eta_v``
    and eight relaxed points, with 4 mV noise; returns the points and the true OCV."""
    params, window, capacity = bat.BatteryParams(), ocv.Window(0.4, 0.97), 7000.0
    q = np.concatenate([np.linspace(0.0, capacity, 600), np.linspace(0.0, capacity, 8)])
    loaded = np.arange(q.size) < 600
    loaded[0] = False
    x_p = jnp.asarray(window.x_p(q, capacity))
    state = jnp.zeros((8, q.size)).at[bat.Q_S_P].set(x_p * params.q_s_max)
    state = state.at[bat.Q_S_N].set((1.0 - x_p) * params.q_s_max).at[bat.T_B].set(298.15)
    v_up, v_un = bat.equilibrium_potentials(params, state)
    truth = np.asarray(v_up - v_un)
    noise = np.random.default_rng(seed).normal(0.0, 0.004, q.size)
    points = ocv.OcvPoints(q, truth - eta_v * loaded + noise, np.full(q.size, 298.15), loaded,
                           capacity)  # fmt: skip
    return points, truth


def test_the_posterior_recovers_the_default_cells_ocv_and_its_low_rate_overpotential():
    points, truth = default_cell_points(eta_v=0.02)
    fit = ocv.posterior(points, ocv.Window(0.4, 0.97), terms=13)
    relaxed = ocv.OcvPoints(points.charge_c, truth, points.temperature_k,
                            np.zeros_like(points.loaded), points.capacity_c)  # fmt: skip
    error_mv = 1e3 * np.sqrt(np.mean((fit.predict(relaxed) - truth) ** 2))
    assert error_mv < 2.0
    eta_sd = np.sqrt(fit.cov[1, 1])
    assert abs(fit.mean[1] - 0.02) < 4 * eta_sd and eta_sd < 0.005
    assert 0.0035 < fit.sigma_v < 0.0045


def test_too_few_terms_show_in_the_held_out_error():
    points, _ = default_cell_points(eta_v=0.0, seed=1)
    window = ocv.Window(0.4, 0.97)
    assert ocv.heldout_rms_mv(points, window, 13) < 6.0 < ocv.heldout_rms_mv(points, window, 2)


def test_the_posterior_mean_as_cell_parameters_gives_the_fitted_curve():
    points, _ = default_cell_points(eta_v=0.0, seed=2)
    fit = ocv.posterior(points, ocv.Window(0.4, 0.97), terms=8)
    params = fit.params()
    assert params.q_mobile == points.capacity_c
    q = params.q_max * (params.x_p_max - params.x_p_min)  # charge across the window
    assert np.isclose(q, points.capacity_c)
    x_p = jnp.asarray(fit.window.x_p(points.charge_c, points.capacity_c))
    state = jnp.zeros((8, x_p.size)).at[bat.Q_S_P].set(x_p * params.q_s_max)
    state = state.at[bat.Q_S_N].set((1.0 - x_p) * params.q_s_max).at[bat.T_B].set(298.15)
    v_up, v_un = bat.equilibrium_potentials(params, state)
    relaxed = ocv.OcvPoints(points.charge_c, points.voltage_v, points.temperature_k,
                            np.zeros_like(points.loaded), points.capacity_c)  # fmt: skip
    assert np.allclose(np.asarray(v_up - v_un), fit.predict(relaxed), atol=1e-9)


def test_a_misfit_curve_widens_the_next_stages_prior_and_noise_does_not():
    points, _ = default_cell_points(eta_v=0.0, seed=3)
    window = ocv.Window(0.4, 0.97)
    good, poor = ocv.posterior(points, window, 13), ocv.posterior(points, window, 2)
    assert good.correlation_inflation < 1.5
    assert poor.correlation_inflation > 10.0
    assert np.allclose(poor.as_prior().cov, poor.correlation_inflation * poor.cov)
    assert np.allclose(poor.as_prior(correlated_residuals=False).cov, poor.cov)
