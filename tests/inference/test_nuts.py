"""The NUTS runner and the diagnostics gate, on a model whose posterior is known exactly."""

import arviz as az
import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist
import pytest

from uavuq_bayes.inference import diagnostics, nuts


def normal_mean(n, y=None):
    """y_i ~ N(mu, 0.5), mu ~ N(0, 2): the posterior of mu is Normal in closed form."""
    mu = numpyro.sample("mu", dist.Normal(0.0, 2.0))
    with numpyro.plate("obs", n):
        numpyro.sample("y", dist.Normal(mu, 0.5), obs=y)


Y = np.random.default_rng(1).normal(1.3, 0.5, 40)


PHASES = []


@pytest.fixture(scope="module")
def idata():
    return nuts.fit(
        normal_mean,
        {"n": Y.size},
        {"y": jnp.asarray(Y)},
        chains=2,
        warmup=300,
        draws=1000,
        seed=3,
        prior_draws=200,
        progress=lambda *call: PHASES.append(call),
    )


def test_fit_returns_every_group_the_reports_read(idata):
    for group in (
        "prior",
        "prior_predictive",
        "posterior",
        "sample_stats",
        "log_likelihood",
        "observed_data",
        "posterior_predictive",
    ):
        assert group in idata.groups(), group
    assert idata.posterior["mu"].shape == (2, 1000)
    # Every draw of every chain, as az.loo_pit needs them beside the log-likelihood.
    assert idata.posterior_predictive["y"].shape == (2, 1000, Y.size)
    assert idata.log_likelihood["y"].shape == (2, 1000, Y.size)
    assert idata.prior_predictive["y"].shape == (1, 200, Y.size)
    # What the energy plot, BFMI and the step counts of the report need.
    for stat in ("diverging", "energy", "lp", "n_steps", "tree_depth", "step_size"):
        assert idata.sample_stats[stat].shape == (2, 1000), stat
    assert np.all(np.isfinite(az.bfmi(idata)))


def test_laplace_start_is_the_closed_form_posterior_of_a_gaussian_model():
    """For a Gaussian posterior the Laplace approximation is exact: the mode is the posterior
    mean and the inverse Hessian its variance (to the finite differences' error)."""
    precision = 1 / 2.0**2 + Y.size / 0.5**2
    mean = (Y.sum() / 0.5**2) / precision
    cov, init = nuts.laplace(normal_mean, {"n": Y.size, "y": jnp.asarray(Y)}, jax.random.key(0), 3)
    assert cov.shape == (1, 1) and cov[0, 0] == pytest.approx(1 / precision, rel=1e-4)
    assert init["mu"].shape == (3,)
    # Starts are overdispersed draws from it: within 4 spreads of the mean, not all at the mode.
    spread = nuts.Laplace().spread * precision**-0.5
    assert np.all(np.abs(np.asarray(init["mu"]) - mean) < 4 * spread)
    assert np.ptp(np.asarray(init["mu"])) > 0.1 * precision**-0.5


def test_fit_from_the_laplace_start_recovers_the_closed_form():
    sampler = nuts.Sampler(regularize_mass_matrix=False, start=nuts.Laplace())
    idata = nuts.fit(normal_mean, {"n": Y.size}, {"y": jnp.asarray(Y)}, sampler, chains=2,
                     warmup=100, draws=300, seed=4, prior_draws=10)  # fmt: skip
    precision = 1 / 2.0**2 + Y.size / 0.5**2
    mean, sd = (Y.sum() / 0.5**2) / precision, precision**-0.5
    draws = idata.posterior["mu"].values.ravel()
    assert abs(draws.mean() - mean) < 4 * sd / np.sqrt(150)
    assert draws.std() == pytest.approx(sd, rel=0.15)


def test_posterior_matches_the_conjugate_closed_form(idata):
    precision = 1 / 2.0**2 + Y.size / 0.5**2
    mean, sd = (Y.sum() / 0.5**2) / precision, precision**-0.5
    draws = idata.posterior["mu"].values.ravel()
    assert abs(draws.mean() - mean) < 4 * sd / np.sqrt(300)  # ESS >= 300 of 2000 draws
    assert draws.std() == pytest.approx(sd, rel=0.15)


def test_gate_passes_a_good_fit_and_names_what_fails(idata):
    ok = diagnostics.gate(idata, ess_min=400)
    assert ok.passed, ok.failures
    strict = diagnostics.gate(idata, ess_min=1e6)
    assert not strict.passed
    assert {f["variable"] for f in strict.failures} == {"mu"}
    assert "bulk ESS" in strict.message()


def test_written_netcdf_round_trips(idata, tmp_path):
    import arviz as az

    path = nuts.write(idata, tmp_path / "post.nc")
    back = az.from_netcdf(path)
    np.testing.assert_array_equal(back.posterior["mu"].values, idata.posterior["mu"].values)
    assert back.attrs["chains"] == 2


def test_progress_reports_each_phase_in_order_between_chunks(idata):
    phases = [p for p, _, _ in PHASES]
    order = ["compiling", "warm-up", "sampling", "predictive checks"]
    assert [p for k, p in enumerate(phases) if k == 0 or phases[k - 1] != p] == order
    warmup = [(d, t) for p, d, t in PHASES if p == "warm-up"]
    assert warmup[0] == (nuts.CHUNK, 300) and warmup[-1] == (300, 300)
    assert [d for p, d, _ in PHASES if p == "sampling"][-1] == 1000


def test_draws_do_not_depend_on_the_chunk_length():
    kwargs = {"n": Y.size, "y": jnp.asarray(Y)}
    key = jax.random.key(5)
    begin = nuts.start(normal_mean, kwargs, key, 2)
    one, _ = nuts.sample(begin, nuts.Sampler(), warmup=40, draws=60, key=key, chunk=100)
    chunked, stats = nuts.sample(begin, nuts.Sampler(), warmup=40, draws=60, key=key, chunk=30)
    assert chunked["mu"].shape == (2, 60) and stats["energy"].shape == (2, 60)
    np.testing.assert_array_equal(one["mu"], chunked["mu"])


def squared_mean(n, y=None):
    """y_i ~ N(mu^2, 0.5): two modes, mu = +-sqrt(mean y), of equal mass, far apart."""
    mu = numpyro.sample("mu", dist.Normal(0.0, 3.0))
    with numpyro.plate("obs", n):
        numpyro.sample("y", dist.Normal(mu**2, 0.5), obs=y)


def test_chains_started_at_the_two_modes_of_a_bimodal_posterior_fail_r_hat():
    y = jnp.asarray(np.random.default_rng(2).normal(4.0, 0.5, 20))
    sampler = nuts.Sampler(start=nuts.Laplace(starts=8))
    begin = nuts.start(squared_mean, {"n": 20, "y": y}, jax.random.key(0), 2, sampler)
    assert len(begin.optima) == 2
    assert {np.sign(m.x[0]) for m in begin.optima} == {-1.0, 1.0}
    assert np.sign(begin.z0[0, 0]) != np.sign(begin.z0[1, 0])  # one chain per mode
    idata = nuts.fit(squared_mean, {"n": 20}, {"y": y}, sampler, chains=2, warmup=100,
                     draws=200, seed=0, prior_draws=10)  # fmt: skip
    result = diagnostics.gate(idata)
    assert any(f["variable"] == "mu" and "r_hat" in f["reason"] for f in result.failures)


def sampler_stats(energy, n_steps, max_tree_depth=10):
    rng = np.random.default_rng(0)
    stats = {"energy": energy, "n_steps": n_steps, "diverging": np.zeros(energy.shape, bool)}
    out = az.from_dict(posterior={"mu": rng.normal(size=energy.shape)}, sample_stats=stats)
    out.attrs["max_tree_depth"] = max_tree_depth
    return out


def test_gate_fails_a_chain_whose_energy_barely_moves_between_draws_e_bfmi():
    rng = np.random.default_rng(1)
    energy = rng.normal(size=(2, 1000))
    energy[1] = np.cumsum(0.05 * rng.normal(size=1000))  # a random walk: E-BFMI near 0
    result = diagnostics.gate(sampler_stats(energy, np.full((2, 1000), 7)), ess_min=0)
    assert result.bfmi[0] > 0.3 > result.bfmi[1]
    assert [f["reason"] for f in result.failures] == [
        f"E-BFMI < 0.3 (chain 1: {result.bfmi[1]:.2f})"
    ]


def test_gate_fails_when_more_than_1_percent_of_trees_hit_the_maximum_depth():
    energy = np.random.default_rng(2).normal(size=(2, 1000))
    steps = np.full((2, 1000), 15)
    steps[0, :15] = 2**10 - 1  # 0.75 % of the draws: passes
    assert diagnostics.gate(sampler_stats(energy, steps), ess_min=0).passed
    steps[1, :15] = 2**10 - 1  # 1.5 %
    result = diagnostics.gate(sampler_stats(energy, steps), ess_min=0)
    assert result.saturation == pytest.approx(0.015)
    assert "maximum tree depth 10" in result.message()
