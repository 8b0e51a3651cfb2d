"""The battery calibration model: its noise-free path, its Kalman likelihood, its predictive."""

import dataclasses
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import pytest
from numpyro.infer import Predictive

from uavuq_bayes import datasets, inputs, solve
from uavuq_bayes.inference import problems
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import battery as pb
from uavuq_bayes.probabilistic import battery_blocks as blocks

DATA = Path(__file__).resolve().parents[2] / "data"
# What the shipped bench tests hold fixed: the params file a user writes (never the manifest).
FIXED = problems.battery_fixed(DATA / "battery_params.yaml")
CELL = bat.BatteryParams(t_diffusion=7.42e6, q_mobile=7420.0, R_o=0.123)
PROFILE = inputs.piecewise([0.0, 300.0, 700.0, 760.0], [2.0, 4.0, 0.0, 3.0])


@pytest.fixture(scope="module")
def noiseless():
    """diffrax at rtol 1e-10, 1 Hz, 1200 s of a stepped current: the reference path."""
    ref = solve.battery_trajectory(
        CELL, PROFILE, 1200.0, dt=1.0, until_eod=False, rtol=1e-10, atol=1e-10
    )
    t = np.asarray(ref["time_s"])
    # Row k holds the current over (t[k-1], t[k]] (the datasets convention).
    current = np.asarray(jax.vmap(lambda s: PROFILE.current(s, 4.0))(jnp.asarray(t) - 0.5))
    return pd.DataFrame(
        {"time_s": t, "current_a": current, "voltage_v": np.asarray(ref["voltage_v"])}
    )


def test_block_mean_voltage_matches_diffrax_averaged_within_0p2_mv(noiseless):
    data, observed = pb.prepare([noiseless], CELL, charge_fraction=1.0)
    mean, _ = jax.jit(pb.block_voltage)(CELL, data)
    error = np.asarray(mean[0, : observed.size] - observed)
    assert np.abs(error).max() < 2e-4, np.abs(error).max()


def dense_block_covariance(frame, cell, sigma_sp, sigma_bp, block):
    """Covariance of the block means of dq_s_p by brute force over every 1 s sample."""
    a = pb.charge_matrix(cell)
    f, (q_sp, q_bp) = blocks._discretise(a, 1.0)
    q = sigma_sp**2 * q_sp + sigma_bp**2 * q_bp
    n = len(frame) - 1
    cov = np.zeros((n, 2, 2))
    c = np.zeros((2, 2))
    for k in range(n):
        c = f @ c @ f.T + q
        cov[k] = c
    powers = [np.eye(2)]
    for _ in range(n):
        powers.append(f @ powers[-1])
    full = np.zeros((n, n))
    for j in range(n):
        for k in range(j, n):
            full[j, k] = full[k, j] = (powers[k - j] @ cov[j])[0, 0]
    m = n // block
    avg = np.zeros((m, n))
    for b in range(m):
        avg[b, b * block : (b + 1) * block] = 1.0 / block
    return avg @ full @ avg.T


def dense_current_error_covariance(frame, cell, sigma_i, block):
    """Covariance of the block means of the Ohmic lag of the current error, by brute force:
    ``u_k = sum_j phi^(k-j) (1 - phi) e_j`` over every 1 s sample, ``e_j ~ N(0, sigma_i^2)``."""
    n = len(frame) - 1
    phi = np.exp(-1.0 / float(cell.t_o))
    k, j = np.arange(n)[:, None], np.arange(n)[None, :]
    lag = np.where(k >= j, phi ** np.clip(k - j, 0, None), 0.0) * (1.0 - phi)
    m = n // block
    avg = np.kron(np.eye(m), np.full((1, block), 1.0 / block))
    return sigma_i**2 * avg @ lag @ lag.T @ avg.T


def _dense_case(noiseless, blocks=20, sigma_i=0.0):
    frame = noiseless.iloc[: blocks * pb.BLOCK + 1]
    data, observed = pb.prepare([frame], CELL, charge_fraction=1.0, sigma_i=sigma_i)
    mean, cell = jax.jit(pb.block_voltage)(CELL, data)
    sigma_v, sigma_sp, sigma_bp = 0.004, 0.5, 1.0
    rng = np.random.default_rng(0)
    y = np.asarray(observed) + 0.003 * rng.standard_normal(observed.size)
    s = dense_block_covariance(frame, CELL, sigma_sp, sigma_bp, pb.BLOCK)
    linear = cell.linear()
    hh = np.asarray(linear.slope[0])
    cov = hh[:, None] * s * hh[None, :] + np.eye(hh.size) * sigma_v**2 / pb.BLOCK
    cov += float(CELL.R_o) ** 2 * dense_current_error_covariance(frame, CELL, sigma_i, pb.BLOCK)
    kalman = pb.BlockKalman(mean, linear, sigma_v, sigma_sp, sigma_bp, data)
    return kalman, y, y - np.asarray(mean[0]), cov


def _gaussian(r, cov):
    return -0.5 * (r @ np.linalg.solve(cov, r) + np.linalg.slogdet(2 * np.pi * cov)[1])


def test_filter_of_a_linear_voltage_equals_the_dense_gaussian_of_the_block_means(noiseless):
    """The extended filter with a voltage linear in the deviation is the exact Kalman filter."""
    kalman, y, r, cov = _dense_case(noiseless)
    joint = float(kalman.log_prob(jnp.asarray(y)).sum())
    dense = _gaussian(r, cov)
    assert abs(joint - dense) < 1e-6 * abs(dense), (joint, dense)


def test_filter_with_current_noise_equals_the_dense_gaussian_of_the_block_means(noiseless):
    """The current sensor's noise through the Ohmic lag, as a filter state, is exact: against
    the block means' dense covariance built sample by sample. 50 mA, where the term is of the
    size of the voltage noise of a block, so that leaving it out fails."""
    kalman, y, r, cov = _dense_case(noiseless, sigma_i=0.05)
    joint = float(kalman.log_prob(jnp.asarray(y)).sum())
    dense = _gaussian(r, cov)
    assert abs(joint - dense) < 1e-6 * abs(dense), (joint, dense)
    without = _gaussian(r, cov - float(CELL.R_o) ** 2 * dense_current_error_covariance(
        noiseless.iloc[: 20 * pb.BLOCK + 1], CELL, 0.05, pb.BLOCK))  # fmt: skip
    assert abs(without - dense) > 1e3 * abs(joint - dense), (without, dense, joint)
    terms = np.asarray(kalman.log_prob(jnp.asarray(y)))
    for k in (1, 2, 7):
        assert abs(terms[:k].sum() - _gaussian(r[:k], cov[:k, :k])) < 1e-6 * abs(dense), k
    # Its draws have that covariance (4000 draws: a variance within 10 % about 3.5 se).
    draws = np.asarray(kalman.sample(jax.random.PRNGKey(1), (4000,))) - (y - r)
    ratio = np.diag(np.cov(draws.T)) / np.diag(cov)
    assert np.abs(ratio - 1.0).max() < 0.1, ratio


# ``log_prob`` on the three shipped discharges at the shipped truths (sigma_v 4 mV,
# sigma_q_sp 0.5, sigma_q_bp 1), made by the filter before it had the current-error state
# (commit c694c08), extended and linear filter.
BEFORE_CURRENT_NOISE = {"extended": 3246.060041512884, "linear": 3245.9663403976765}


def test_zero_current_noise_gives_the_likelihood_without_it_exactly():
    paths = [DATA / f"{n}.csv" for n in ("battery_cc_2a", "battery_cc_4a", "battery_step")]
    frames = [datasets.load_battery(p) for p in paths]
    data, observed = pb.prepare(frames, FIXED, sigma_i=0.0)
    assert float(jnp.abs(data.K_i).max()) == 0.0
    params = dataclasses.replace(FIXED, q_mobile=7420.0, R_o=0.123)
    mean, cell = pb.block_voltage(params, data)
    for name, voltage in (("extended", cell), ("linear", cell.linear())):
        ll = pb.BlockKalman(mean, voltage, 0.004, 0.5, 1.0, data).log_prob(observed)
        assert float(ll.sum()) == BEFORE_CURRENT_NOISE[name], (name, float(ll.sum()))
    default, _ = pb.prepare(frames, FIXED)
    assert float(default.K_i.max()) > 0.0  # the shipped sensor's 10 mA by default
    ll = pb.BlockKalman(mean, cell, 0.004, 0.5, 1.0, default).log_prob(observed)
    assert float(ll.sum()) != BEFORE_CURRENT_NOISE["extended"]


def test_pointwise_terms_are_the_conditional_densities_of_each_block(noiseless):
    """One term per block, ``log p(y_b | y_<b)``: the first k sum to the marginal of y_1..k."""
    kalman, y, r, cov = _dense_case(noiseless, sigma_i=0.05)
    terms = np.asarray(kalman.log_prob(jnp.asarray(y)))
    assert kalman.batch_shape == (y.size,) and kalman.event_shape == () and terms.shape == y.shape
    for k in (1, 2, 7, y.size):
        dense = _gaussian(r[:k], cov[:k, :k])
        assert abs(terms[:k].sum() - dense) < 1e-6 * abs(dense), (k, terms[:k].sum(), dense)
    draws = kalman.sample(jax.random.PRNGKey(0), (3,))
    assert draws.shape == (3, y.size)


def _positive_potential(cell, q):
    """``V_U_p`` (V) by the physics module, at surface charge ``q`` (C)."""
    x = jnp.zeros((8,) + q.shape)
    x = x.at[bat.Q_S_P].set(q).at[bat.Q_S_N].set(0.5 * cell.params.q_s_max)
    return bat.equilibrium_potentials(cell.params, x.at[bat.T_B].set(cell.temperature))[0]


def test_cell_voltage_follows_the_equilibrium_potential_off_the_noise_free_path():
    """The filter's voltage change with the deviation of q_s_p: zero and the path's slope at
    zero deviation; within 20 uV of (A.6) over +-10 C (the Eq. (2) deviation of q_s_p is about
    6 C at the shipped noise) on the blocks the fit uses, where the linearisation is off by more."""
    path = DATA / "battery_cc_2a.csv"
    fixed = FIXED
    data, _ = pb.prepare([datasets.load_battery(path)], fixed)
    _, cell = pb.block_voltage(fixed, data)
    blocks = cell.blocks()
    slope = jax.vmap(jax.vmap(jax.grad(lambda q, t: _positive_potential(
        eqx.tree_at(lambda c: c.temperature, cell, t), q))))(cell.q_s_p, cell.temperature)  # fmt: skip
    assert np.allclose(blocks[0], slope, rtol=1e-9, atol=1e-12)
    dv0, slope0 = cell.change(blocks, jnp.zeros_like(cell.q_s_p))
    assert float(jnp.abs(dv0).max()) == 0.0 and np.allclose(slope0, cell.linear().slope)
    nominal = _positive_potential(cell, cell.q_s_p)
    for dq in (-10.0, -3.0, 3.0, 10.0):
        dv, _ = cell.change(blocks, jnp.full_like(cell.q_s_p, dq))
        exact = _positive_potential(cell, cell.q_s_p + dq) - nominal
        error = float(jnp.abs(jnp.where(data.mask, dv - exact, 0.0)).max())
        assert error < 2e-5, (dq, error)
        linear = float(jnp.abs(jnp.where(data.mask, dq * slope0 - exact, 0.0)).max())
        assert linear > 5 * error, (dq, linear, error)


def test_prior_predictive_1000_draws_are_finite_and_cell_like():
    path = DATA / "battery_cc_2a.csv"
    frames = [datasets.load_battery(path)]
    fixed = FIXED
    data, observed = pb.prepare(frames, fixed)
    draws = Predictive(pb.battery_model, num_samples=1000)(jax.random.PRNGKey(0), data, fixed)
    v = np.asarray(draws["voltage_v"])
    assert v.shape == (1000, observed.size) and np.isfinite(v).all()
    lo, hi = np.quantile(v, [0.05, 0.95], axis=0)
    assert lo.min() > 2.5 and hi.max() < 4.25  # inside a Li-ion cell's range under load
    # The data lie inside the prior envelope almost everywhere.
    inside = np.mean(
        (np.asarray(observed) >= np.quantile(v, 0.005, axis=0))
        & (np.asarray(observed) <= np.quantile(v, 0.995, axis=0))
    )
    assert inside > 0.95, inside


def test_fixed_parameters_come_from_the_params_file_and_posterior_params_batch():
    fixed = FIXED
    assert float(fixed.t_diffusion) == 7.42e6 and float(fixed.q_mobile) == 7600.0
    import arviz as az

    idata = az.from_dict(
        posterior={"q_mobile": np.full((2, 3), 7400.0), "R_o": np.full((2, 3), 0.12)}
    )
    idata.attrs["fixed_parameters"] = problems.params_json(fixed)
    params = pb.battery_params_from_posterior(idata)
    eod = jax.vmap(
        lambda p: bat.voltage(p, bat.initial_state(p)), in_axes=(pb.batch_axes(params),)
    )(params)
    assert eod.shape == (6,) and float(params.t_diffusion) == 7.42e6
    assert dataclasses.replace(params, q_mobile=1.0).R_o.shape == (6,)


def reference_model(data, fixed, voltage_v=None):
    """The statistical model in its own parameters (registry priors, the same likelihood)."""
    from numpyro import sample as numpyro_sample

    from uavuq_bayes.probabilistic.sites import sample

    theta = {name: sample(name) for name in pb.PARAMETER_NAMES}
    params = dataclasses.replace(fixed, q_mobile=theta["q_mobile"], R_o=theta["R_o"])
    mean, cell = pb.block_voltage(params, data)
    noise = (theta["sigma_v"], theta["sigma_q_sp"], theta["sigma_q_bp"])
    numpyro_sample("voltage_v", pb.BlockKalman(mean, cell, *noise, data), obs=voltage_v)


def test_nuts_coordinates_leave_the_posterior_of_the_parameters_unchanged():
    """log p(z) = log p(theta(z)) + log |d theta / d z|: the same posterior in theta."""
    from numpyro import handlers
    from numpyro.infer.util import log_density

    path = DATA / "battery_cc_2a.csv"
    fixed = FIXED
    data, observed = pb.prepare([datasets.load_battery(path)], fixed)
    kwargs = {"data": data, "fixed": fixed, "voltage_v": observed}
    rng = np.random.default_rng(1)
    for _ in range(5):
        z = {f"{n}_z": jnp.asarray(rng.normal(0.0, 2.0)) for n in pb.PARAMETER_NAMES}
        z["sigma_q_bp_z"] = jnp.asarray(rng.normal(0.0, 4.0))  # both sides of the softplus knee
        trace = handlers.trace(handlers.substitute(pb.battery_model, z)).get_trace(**kwargs)
        theta = {n: trace[n]["value"] for n in pb.PARAMETER_NAMES}
        assert all(trace[n]["type"] == "deterministic" for n in pb.PARAMETER_NAMES)
        log_jac = sum(jnp.log(theta[n]) + np.log(pb.LOG_SCALES[n]) for n in pb.LOG_SCALES) + sum(
            np.log(b) + jax.nn.log_sigmoid(z[f"{n}_z"]) for n, b in pb.SOFTPLUS_SCALES.items()
        )
        new, _ = log_density(pb.battery_model, (), kwargs, z)
        ref, _ = log_density(reference_model, (), kwargs, theta)
        assert abs(float(new) - float(ref + log_jac)) < 1e-8 * abs(float(ref)), (new, ref)


def test_prior_draws_of_the_parameters_follow_the_registry_priors():
    from scipy import stats

    from uavuq_bayes.uncertainty.taxonomy import get

    path = DATA / "battery_cc_2a.csv"
    fixed = FIXED
    data, _ = pb.prepare([datasets.load_battery(path)], fixed)
    draws = Predictive(pb.battery_model, num_samples=4000)(jax.random.PRNGKey(3), data, fixed)
    for name in pb.PARAMETER_NAMES:
        prior = get(name).prior()
        test = stats.kstest(np.asarray(draws[name]), lambda v, p=prior: np.asarray(_cdf(p, v)))
        assert test.pvalue > 1e-3, (name, test)


def _cdf(prior, v):
    import numpyro.distributions as dist

    if isinstance(prior, dist.LogNormal):
        return jax.scipy.stats.norm.cdf(jnp.log(v), prior.base_dist.loc, prior.base_dist.scale)
    return 2.0 * jax.scipy.stats.norm.cdf(v, 0.0, prior.scale) - 1.0


def test_a_small_voltage_noise_is_no_longer_floored_by_the_current_sensors():
    """Data from the true generator (Euler-Maruyama of Eq. (2) at 0.125 s under the recorded
    current plus 10 mA of sensor noise, 0.5 mV of voltage noise, 1200 s of the 2 A file): the
    likelihood's maximum in sigma_v, the other parameters at their truths, lies near the true
    0.5 mV with the current noise modelled; left out (sigma_i = 0), the noise it adds through
    the Ohmic lag floors sigma_v near 0.9 mV."""
    from uavuq_bayes.uncertainty.distributions import stochastic_discharge

    cell = dataclasses.replace(FIXED, q_mobile=7420.0, R_o=0.123)
    n, sigma_v, sigma_sp, sigma_bp = 1200, 5e-4, 0.1, 1.0
    frame = datasets.load_battery(DATA / "battery_cc_2a.csv").iloc[: n + 1]
    t, recorded = frame["time_s"].to_numpy(float), frame["current_a"].to_numpy(float)

    @jax.jit
    def voltage(key):
        k_path, k_i, k_v = jax.random.split(key, 3)
        true_i = jnp.asarray(recorded[1:]) + 0.01 * jax.random.normal(k_i, (n,))
        load = inputs.Piecewise(jnp.asarray(t[:n]), true_i)
        _, xs = stochastic_discharge(cell, load, bat.initial_state(cell), k_path,
                                     sigma_q_sp=sigma_sp, sigma_q_bp=sigma_bp, dt=0.125,
                                     t_end=float(t[n]), save_every=8)  # fmt: skip
        v = jax.vmap(lambda x: bat.voltage(cell, x))(xs)
        return v + sigma_v * jax.random.normal(k_v, v.shape)

    grid = np.exp(np.linspace(np.log(2e-4), np.log(2e-3), 61))
    for seed in range(3):
        sim = frame.assign(voltage_v=np.asarray(voltage(jax.random.PRNGKey(seed))))
        best = {}
        for sigma_i in (0.01, 0.0):
            data, y = pb.prepare([sim], FIXED, sigma_i=sigma_i, charge_fraction=1.0)
            mean, cv = pb.block_voltage(cell, data)
            ll = jax.jit(jax.vmap(lambda s, d=data, m=mean, c=cv, y=y: pb.BlockKalman(
                m, c, s, sigma_sp, sigma_bp, d).log_prob(y).sum()))(jnp.asarray(grid))  # fmt: skip
            best[sigma_i] = grid[int(np.argmax(ll))]
        assert 3.5e-4 < best[0.01] < 7.5e-4 and best[0.0] > 8e-4, (seed, best)
