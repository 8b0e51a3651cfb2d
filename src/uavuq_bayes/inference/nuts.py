"""NUTS calibration of a numpyro model into an ArviZ InferenceData.

One model function serves everything (numpyro's ``examples/ode.py`` style): called with its
observations it is the NUTS target; called without them (``None``) it is the prior predictive
and, under posterior draws, the posterior predictive. :func:`fit` runs all three and returns
the groups ``prior``, ``prior_predictive``, ``posterior``, ``sample_stats``, ``log_likelihood``,
``observed_data`` and ``posterior_predictive``.

Chains run in parallel when JAX has as many devices as chains — call
:func:`uavuq_bayes.parallel.use_host_devices` before JAX starts computing (the CLI does) — and
sequentially otherwise.

``laplace_start`` (:func:`laplace`) begins warm-up from the posterior's Laplace approximation
— the best mode of ``laplace_starts`` BFGS runs (from the prior median and from prior draws),
the inverse of the finite-difference Hessian there as the first inverse mass matrix, chains
started at draws from it — instead of numpyro's identity mass matrix and prior medians. For a
posterior hundreds of times narrower than its prior, the identity matrix makes the first
warm-up window run every tree to its largest depth; and a poor local mode near the prior
median can hold every chain started there (simulation-based calibration, :mod:`.sbc`, found
one in the battery fit).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import arviz as az
import jax
import numpy as np
import numpyro
from numpyro.infer import MCMC, NUTS, Predictive, init_to_median, log_likelihood

# Per-draw sampler statistics kept in sample_stats (ArviZ names: diverging, energy, lp,
# n_steps and tree_depth, acceptance_rate, step_size): the energy plot and BFMI need energy.
SAMPLE_STATS = (
    "diverging", "energy", "potential_energy", "num_steps", "accept_prob", "adapt_state.step_size",
)  # fmt: skip


LAPLACE_STARTS = 8  # BFGS starts: the prior median and 7 prior draws


def _minimise(objective, x0: np.ndarray):
    import scipy.optimize

    return scipy.optimize.minimize(objective, x0, jac=True, method="BFGS",
                                   options={"maxiter": 5000, "gtol": 1e-6})  # fmt: skip


def laplace_from(value_and_grad: Callable, starts: np.ndarray, key, chains: int):
    """The Laplace approximation of a potential (negative log density) in flat coordinates.

    BFGS from every row of ``starts`` ``(S, d)``; the lowest optimum wins. The inverse of the
    central finite-difference Hessian there is the covariance. Returns ``(cov, draws, x, f)``
    with ``draws`` ``(chains, d)`` from ``N(x, cov)``, or ``None`` when the Hessian is not
    positive definite. ``value_and_grad(x) -> (value, grad)`` on NumPy-compatible arrays.
    """

    def objective(x):
        value, grad = value_and_grad(jax.numpy.asarray(x))
        value = float(value)
        return (value if np.isfinite(value) else np.inf), np.nan_to_num(
            np.asarray(grad, dtype=float)
        )

    best = None
    for x0 in np.atleast_2d(np.asarray(starts, dtype=float)):
        if not np.isfinite(objective(x0)[0]):
            continue
        opt = _minimise(objective, x0)
        if np.isfinite(opt.fun) and (best is None or opt.fun < best.fun):
            best = opt
    if best is None:
        return None
    x = best.x
    # Central differences of the gradient, steps of 1e-3 of BFGS's scale estimates.
    h = 1e-3 * np.sqrt(np.clip(np.diag(np.atleast_2d(best.hess_inv)), 1e-16, 1.0))
    points = np.concatenate([x + np.diag(h), x - np.diag(h)])
    grads = np.stack([objective(p)[1] for p in points])  # the compiled gradient, 2 d times
    d = x.size
    hessian = ((grads[:d] - grads[d:]) / (2.0 * h[:, None])).T
    hessian = 0.5 * (hessian + hessian.T)
    eigval, eigvec = np.linalg.eigh(hessian)
    if not (np.all(np.isfinite(eigval)) and eigval.min() > 0.0):
        return None
    cov = (eigvec / eigval) @ eigvec.T
    draws = x + np.asarray(jax.random.normal(key, (chains, d))) @ (eigvec / np.sqrt(eigval)).T
    return cov, draws, x, float(best.fun)


def prior_draws_flat(model, model_kwargs: Mapping, key, n: int) -> np.ndarray:
    """``(n, d)`` flat unconstrained points drawn from the prior (numpyro's ``init_to_sample``,
    one call per key of ``split(key, n)``).

    One key at a time, not numpyro's batched call over the keys: that compiles a vmapped
    initialisation of the whole model (5.5 s of the battery fit), where single calls reuse
    what the first initialisation compiled (0.1 s each). The draws are the same. Only the
    value is checked finite: numpyro's gradient check compiled the gradient (4-5 s).
    """
    from jax.flatten_util import ravel_pytree
    from numpyro.infer import init_to_sample
    from numpyro.infer.util import initialize_model

    rows = []
    for k in jax.random.split(key, n):
        info = initialize_model(k, model, model_kwargs=dict(model_kwargs),
                                init_strategy=init_to_sample, validate_grad=False)  # fmt: skip
        rows.append(np.asarray(ravel_pytree(info.param_info.z)[0], dtype=float))
    return np.stack(rows)


def laplace(model, model_kwargs: Mapping, key, chains: int, starts: int = LAPLACE_STARTS):
    """``(inverse_mass_matrix, init_params)`` from the Laplace approximation of the posterior
    in NUTS's unconstrained space, or ``None`` when the Hessian at the optimum found is not
    positive definite (the sampler then starts as numpyro would).

    The mode is the best of ``starts`` BFGS runs, from the median of 15 prior draws and from
    ``starts - 1`` prior draws: a posterior can hold a poor local mode that a single start from
    the prior median falls into and NUTS then never leaves — simulation-based calibration of
    the battery fit found one (benchmarks/RESULTS.md, "SBC").
    """
    from jax.flatten_util import ravel_pytree
    from numpyro.infer.util import initialize_model

    k_init, k_start, k_points = jax.random.split(key, 3)
    # validate_grad=False: numpyro would compile the gradient only to check it is finite at
    # the median (7.7 s of the motor fit); BFGS below checks the value and compiles its own.
    info = initialize_model(k_init, model, model_kwargs=dict(model_kwargs),
                            init_strategy=init_to_median(num_samples=15),
                            validate_grad=False)  # fmt: skip
    median, unravel = ravel_pytree(info.param_info.z)
    value_and_grad = jax.jit(jax.value_and_grad(lambda x: info.potential_fn(unravel(x))))
    points = np.asarray(median, dtype=float)[None]
    if starts > 1:
        points = np.concatenate(
            [points, prior_draws_flat(model, model_kwargs, k_points, starts - 1)]
        )
    found = laplace_from(value_and_grad, points, k_start, chains)
    if found is None:
        return None
    cov, draws, _, _ = found
    init = jax.vmap(unravel)(jax.numpy.asarray(draws))
    if chains == 1:
        init = jax.tree_util.tree_map(lambda a: a[0], init)
    return cov, init


def _chain_method(chains: int) -> str:
    return "parallel" if jax.local_device_count() >= chains else "sequential"


def make_kernel(
    model: Callable,
    *,
    target_accept: float = 0.8,
    dense_mass: bool = False,
    max_tree_depth: int = 10,
    forward_mode: bool = False,
    regularize_mass_matrix: bool = True,
    inverse_mass_matrix=None,
) -> NUTS:
    """The NUTS kernel of :func:`fit` (and of :mod:`uavuq_bayes.inference.sbc`)."""
    return NUTS(
        model,
        target_accept_prob=target_accept,
        dense_mass=dense_mass,
        max_tree_depth=max_tree_depth,
        forward_mode_differentiation=forward_mode,
        regularize_mass_matrix=regularize_mass_matrix,
        inverse_mass_matrix=inverse_mass_matrix,
        init_strategy=init_to_median(num_samples=15),
    )


def fit(
    model: Callable,
    data: Mapping,
    observed: Mapping,
    *,
    chains: int = 4,
    warmup: int = 1000,
    draws: int = 1000,
    seed: int = 0,
    prior_draws: int = 500,
    predictive_draws: int | None = 500,
    target_accept: float = 0.8,
    dense_mass: bool = False,
    max_tree_depth: int = 10,
    forward_mode: bool = False,
    regularize_mass_matrix: bool = True,
    laplace_start: bool = False,
    laplace_starts: int = LAPLACE_STARTS,
    progress: bool = True,
    dims: Mapping | None = None,
    coords: Mapping | None = None,
    attrs: Mapping | None = None,
) -> az.InferenceData:
    """Calibrate ``model(**data, **observed)`` by NUTS; return the full InferenceData.

    ``observed`` maps the observation keyword arguments of the model to their values (``None``
    gives the predictive). ``predictive_draws`` thins the posterior for the posterior
    predictive (``None``: every draw). ``forward_mode`` differentiates the potential in
    forward mode (faster for a few parameters through a long ``lax.scan``).
    ``regularize_mass_matrix`` shrinks each warm-up window's covariance estimate towards
    ``1e-3 I`` (numpyro's default); turn it off for a posterior far narrower than that in the
    unconstrained space, where the shrinkage, not the posterior, would set the step size.
    ``laplace_start``: warm-up from the Laplace approximation (:func:`laplace`), its mode the
    best of ``laplace_starts`` BFGS runs.
    """
    key = jax.random.PRNGKey(seed)
    k_prior, k_mcmc, k_post = jax.random.split(key, 3)
    start = None
    if laplace_start:
        start = laplace(model, {**data, **observed}, jax.random.fold_in(k_mcmc, 1), chains,
                        starts=laplace_starts)  # fmt: skip
    inverse_mass = None
    if start is not None:
        inverse_mass = start[0] if dense_mass else np.diag(start[0])
    kernel = make_kernel(model, target_accept=target_accept, dense_mass=dense_mass,
                         max_tree_depth=max_tree_depth, forward_mode=forward_mode,
                         regularize_mass_matrix=regularize_mass_matrix,
                         inverse_mass_matrix=inverse_mass)  # fmt: skip
    mcmc = MCMC(
        kernel,
        num_warmup=warmup,
        num_samples=draws,
        num_chains=chains,
        chain_method=_chain_method(chains),
        progress_bar=progress,
    )
    mcmc.run(k_mcmc, **data, **observed, init_params=None if start is None else start[1],
             extra_fields=SAMPLE_STATS)  # fmt: skip
    # parallel: one vmapped call, which compiles the model's jitted pieces once for the batch
    # (numpyro's default, a lax.map over the draws, compiles the whole model again each time).
    prior = Predictive(model, num_samples=prior_draws, parallel=True)(k_prior, **data)
    every_draw = mcmc.get_samples()
    samples = every_draw
    n_total = chains * draws
    if predictive_draws is not None and predictive_draws < n_total:
        keep = np.linspace(0, n_total - 1, predictive_draws).astype(int)
        samples = {k: v[keep] for k, v in every_draw.items()}
    post_pred = Predictive(model, posterior_samples=samples, parallel=True)(k_post, **data)
    obs_names = [name for name in observed if observed[name] is not None]
    idata = az.from_numpyro(
        mcmc,
        prior={k: v for k, v in prior.items() if k not in obs_names},
        dims=dict(dims or {}),
        coords=dict(coords or {}),
        log_likelihood=False,
    )
    # ArviZ's own log_likelihood group, but from one vmapped call over every draw: ArviZ
    # asks numpyro for a lax.map over the draws, which compiles the whole model once more.
    pointwise = log_likelihood(model, every_draw, parallel=True, **data, **observed)
    idata.add_groups(
        log_likelihood=az.dict_to_dataset(
            {k: np.asarray(v).reshape((chains, draws, *v.shape[1:])) for k, v in pointwise.items()},
            library=numpyro,
            dims=dict(dims or {}),
            coords=dict(coords or {}),
            skip_event_dims=True,
        )
    )
    idata.add_groups(
        prior_predictive=_with_chain({k: prior[k] for k in obs_names if k in prior}),
        posterior_predictive=_with_chain({k: post_pred[k] for k in obs_names if k in post_pred}),
        dims=dict(dims or {}),
        coords=dict(coords or {}),
    )
    idata.attrs.update(
        {
            "sampler": "numpyro NUTS",
            "chains": chains,
            "warmup": warmup,
            "draws": draws,
            "seed": seed,
        }
    )
    idata.attrs.update(dict(attrs or {}))
    return idata


def _with_chain(samples: Mapping) -> dict:
    """Predictive draws as one chain, the shape ArviZ groups expect."""
    return {k: np.asarray(v)[None, ...] for k, v in samples.items()}


def write(idata: az.InferenceData, path, force: bool = False):
    """Write InferenceData as NetCDF (h5netcdf) atomically; attributes made NetCDF-safe."""
    from uavuq_bayes import io

    for group in idata.groups():
        ds = idata[group]
        ds.attrs = {k: _netcdf_attr(v) for k, v in ds.attrs.items()}
    idata.attrs = {k: _netcdf_attr(v) for k, v in idata.attrs.items()}

    def writer(tmp):
        idata.to_netcdf(str(tmp), engine="h5netcdf")

    return io.atomic_write(path, writer, force)


def _netcdf_attr(value):
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, (list, tuple)):
        return [str(v) for v in value] if any(isinstance(v, str) for v in value) else list(value)
    if isinstance(value, (int, float, str, np.ndarray, np.number)):
        return value
    return str(value)
