"""Simulation-based calibration (Talts et al., 2018) of a numpyro model and its NUTS fit.

Each replication draws parameters from the prior and data from the model given them — the
prior predictive of the very model function that NUTS then fits — fits those data by NUTS and
records the rank of each true parameter among ``n_ranks`` posterior draws spread evenly over
the chain. When the model's density, its transforms and the sampler are right, each rank is
uniform on ``0..n_ranks``; a density that is wrong, a posterior too narrow or too wide, or a
chain that has not mixed shows as a histogram that is not flat (U-shaped: overconfident;
peaked: underconfident; sloped: biased). Uniformity is tested per parameter by a chi-square
test on equal bins and a Kolmogorov-Smirnov test on the jittered ranks ``(r + U) / (L + 1)``.

The draws are thinned to ``n_ranks`` because autocorrelated draws give ranks that are not
uniform even for an exact sampler; :attr:`SBCResult.ess` keeps each fit's bulk ESS so that a
report can show that the thinned draws are about independent.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence

import arviz as az
import jax
import numpy as np
import pandas as pd
import scipy.stats
from jax.flatten_util import ravel_pytree
from numpyro.infer import Predictive, init_to_median
from numpyro.infer.hmc import hmc
from numpyro.infer.util import initialize_model

from uavuq_bayes.errors import InputError
from uavuq_bayes.inference import nuts


@dataclasses.dataclass(frozen=True)
class SBCResult:
    ranks: pd.DataFrame  # replication x parameter, integers in 0..n_ranks
    n_ranks: int
    truth: pd.DataFrame  # the prior draws the data were made from
    ess: pd.DataFrame  # bulk ESS of each fit and parameter (over all draws)
    divergences: np.ndarray  # per replication
    wall_s: float

    def uniformity(self, bins: int = 10) -> pd.DataFrame:
        return uniformity(self.ranks, self.n_ranks, bins)

    def per_replication(self) -> pd.DataFrame:
        """One row per fit: ``<parameter>_rank``, the true ``<parameter>``,
        ``<parameter>_ess`` and ``divergences``."""
        frame = self.ranks.add_suffix("_rank").join(self.truth).join(self.ess.add_suffix("_ess"))
        frame["divergences"] = self.divergences
        return frame


def ranks(draws: np.ndarray, truth: float) -> int:
    """How many of ``draws`` lie below ``truth`` (ties: half of them, rounded down)."""
    draws = np.asarray(draws)
    return int(np.sum(draws < truth) + np.sum(draws == truth) // 2)


def uniformity(ranks_: pd.DataFrame, n_ranks: int, bins: int = 10, seed: int = 0) -> pd.DataFrame:
    """Per parameter: chi-square of the rank histogram on ``bins`` equal bins and KS of the
    jittered ranks against U(0, 1), with their p-values."""
    if (n_ranks + 1) % bins:
        raise InputError(f"{n_ranks + 1} rank values do not split into {bins} equal bins")
    rng = np.random.default_rng(seed)
    rows = []
    for name in ranks_.columns:
        r = ranks_[name].to_numpy()
        counts = np.bincount(r * bins // (n_ranks + 1), minlength=bins)
        chi2 = scipy.stats.chisquare(counts)
        ks = scipy.stats.kstest((r + rng.uniform(size=r.size)) / (n_ranks + 1), "uniform")
        rows.append({"parameter": name, "replications": r.size, "chi2": float(chi2.statistic),
                     "chi2_df": bins - 1, "chi2_p": float(chi2.pvalue), "ks": float(ks.statistic),
                     "ks_p": float(ks.pvalue), "histogram": " ".join(map(str, counts))})  # fmt: skip
    return pd.DataFrame(rows)


def run(
    model: Callable,
    data: Mapping,
    observed: str | Sequence[str],
    parameters: Sequence[str],
    *,
    replications: int = 100,
    warmup: int = 500,
    draws: int = 1000,
    n_ranks: int = 99,
    seed: int = 0,
    nuts_options: Mapping | None = None,
    fit_model: Callable | None = None,
    batch: int = 10,
    log: Callable[[str], None] = lambda message: None,
) -> SBCResult:
    """SBC of ``model(**data, **{observed: y})``: ``replications`` prior draws, one NUTS chain
    each (``warmup`` + ``draws``), ranks of ``parameters`` among ``n_ranks`` draws of it.
    ``observed`` names the observation keyword, or several (all drawn from the prior
    predictive together, e.g. speed and current of the motor model).

    ``nuts_options``: the problem's NUTS settings (``target_accept``, ``dense_mass``,
    ``forward_mode``, ``regularize_mass_matrix``, ``max_tree_depth``, ``laplace_start``,
    ``laplace_starts``), applied as :func:`~uavuq_bayes.inference.nuts.fit` applies them: with
    ``laplace_start`` each fit starts from its own Laplace approximation (the best of
    ``laplace_starts`` BFGS runs from the same prior start points). ``fit_model``: fit another
    model than the one that made the data (default ``model``) — a negative control: a fit
    model that differs from the generating one must fail the tests. ``batch`` fits run as one vectorised computation (numpyro's NUTS kernel under
    ``vmap``: every fit keeps its own step size, mass matrix and trees), which for small models
    costs little more than one fit.
    """
    options = dict(nuts_options or {})
    laplace_start = bool(options.pop("laplace_start", False))
    starts = int(options.pop("laplace_starts", nuts.LAPLACE_STARTS))
    unknown = set(options) - {"target_accept", "dense_mass", "forward_mode",
                              "regularize_mass_matrix", "max_tree_depth"}  # fmt: skip
    if unknown:
        raise InputError(f"sbc: unknown NUTS option(s) {', '.join(sorted(unknown))}")
    if n_ranks > draws:
        raise InputError(f"sbc: n_ranks ({n_ranks}) exceeds the draws per fit ({draws})")
    names = (observed,) if isinstance(observed, str) else tuple(observed)
    t_start = time.perf_counter()
    k_prior, k_init, k_fit = jax.random.split(jax.random.PRNGKey(seed), 3)
    prior = Predictive(model, num_samples=replications)(k_prior, **data)
    ys = {name: prior[name] for name in names}  # (replication, ...) each
    fit_model = fit_model or model
    forward = bool(options.get("forward_mode", False))
    dense = bool(options.get("dense_mass", False))
    kwargs0 = {**data, **{name: y[0] for name, y in ys.items()}}
    info = initialize_model(k_init, fit_model, model_kwargs=kwargs0,
                            init_strategy=init_to_median(num_samples=15), dynamic_args=True,
                            forward_mode_differentiation=forward)  # fmt: skip
    median, unravel = ravel_pytree(info.param_info.z)
    d = median.size
    if laplace_start:  # as nuts.fit: the best of `starts` BFGS runs, the same start points
        value_and_grad = jax.jit(jax.value_and_grad(
            lambda x, y: info.potential_fn(**data, **y)(unravel(x))
        ))  # fmt: skip
        points = np.asarray(median, dtype=float)[None]
        if starts > 1:
            extra = nuts.prior_draws_flat(fit_model, kwargs0, jax.random.fold_in(k_init, 1),
                                          starts - 1)  # fmt: skip
            points = np.concatenate([points, extra])
    keep = np.linspace(0, draws - 1, n_ranks).round().astype(int)

    def start_of(r: int):
        """Flat start and inverse mass matrix of fit ``r`` (numpyro's defaults without Laplace)."""
        identity = np.eye(d) if dense else np.ones(d)
        if not laplace_start:
            return np.asarray(median, dtype=float), identity
        y = {name: v[r] for name, v in ys.items()}
        found = nuts.laplace_from(lambda x: value_and_grad(x, y), points,
                                  jax.random.fold_in(k_init, 2 + r), 1)  # fmt: skip
        if found is None:
            return np.asarray(median, dtype=float), identity
        cov, draw, _, _ = found
        return draw[0], cov if dense else np.diag(cov)

    def one(key, y, z0, inverse_mass):
        kw = {**data, **y}
        state = init_kernel(
            unravel(z0), warmup, inverse_mass_matrix=inverse_mass, dense_mass=dense,
            target_accept_prob=float(options.get("target_accept", 0.8)),
            max_tree_depth=int(options.get("max_tree_depth", 10)),
            forward_mode_differentiation=forward,
            regularize_mass_matrix=bool(options.get("regularize_mass_matrix", True)),
            model_kwargs=kw, rng_key=key,
        )  # fmt: skip

        def step(s, _):
            s = sample_kernel(s, model_kwargs=kw)
            return s, (s.z, s.diverging)

        state, _ = jax.lax.scan(lambda s, _: (sample_kernel(s, model_kwargs=kw), None), state,
                                None, length=warmup)  # fmt: skip
        _, (z, diverging) = jax.lax.scan(step, state, None, length=draws)
        values = jax.vmap(info.postprocess_fn(**kw))(z)
        return {p: values[p] for p in parameters}, diverging.sum()

    init_kernel, sample_kernel = hmc(potential_fn_gen=info.potential_fn, algo="NUTS")
    fits = jax.jit(jax.vmap(one))
    rank_rows, ess_rows, divergent = [], [], []
    for start in range(0, replications, batch):
        index = np.minimum(np.arange(start, start + batch), replications - 1)
        keys = jax.vmap(lambda i: jax.random.fold_in(k_fit, i))(index)
        z0, inverse_mass = (
            np.stack(a) for a in zip(*(start_of(int(r)) for r in index), strict=True)
        )
        values, n_div = fits(keys, {name: v[index] for name, v in ys.items()}, z0, inverse_mass)
        for j, r in enumerate(range(start, min(start + batch, replications))):
            chain = {p: np.asarray(values[p][j]) for p in parameters}
            rank_rows.append({p: ranks(chain[p][keep], float(prior[p][r])) for p in parameters})
            ess_rows.append({p: float(az.ess(chain[p][None])) for p in parameters})
            divergent.append(int(n_div[j]))
        log(f"sbc: {len(rank_rows)}/{replications} fits, {time.perf_counter() - t_start:.0f} s")
    return SBCResult(
        ranks=pd.DataFrame(rank_rows),
        n_ranks=n_ranks,
        truth=pd.DataFrame({p: np.asarray(prior[p]) for p in parameters}),
        ess=pd.DataFrame(ess_rows),
        divergences=np.asarray(divergent),
        wall_s=time.perf_counter() - t_start,
    )
