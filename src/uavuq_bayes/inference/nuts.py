"""NUTS calibration of a numpyro model into an ArviZ InferenceData.

One model function serves everything (numpyro's ``examples/ode.py`` style): called with its
observations it is the NUTS target; called without them (``None``) it is the prior predictive
and, under posterior draws, the posterior predictive. :func:`fit` runs the stages in turn —
:func:`start` (where chains begin), :func:`sample` (warm-up and draws, in compiled chunks),
the predictive draws, :func:`to_inference_data` — and returns the groups ``prior``,
``prior_predictive``, ``posterior``, ``sample_stats``, ``log_likelihood``, ``observed_data``,
``posterior_predictive`` and, where the problem has them, ``constant_data`` and
``predictions``.

How NUTS runs is one frozen :class:`Sampler` (blackjax's builder arguments, numpyro's NUTS
options), carried by the calibration problem. Chains run in parallel when JAX has as many
devices as chains — call :func:`uavuq_bayes.parallel.use_host_devices` before JAX starts
computing (the CLI does) — and one after the other otherwise.

**Laplace starts** (:class:`Laplace`). For a posterior hundreds of times narrower than its
prior, numpyro's identity mass matrix makes the first warm-up window run every tree to its
largest depth, so warm-up begins from the posterior's Laplace approximation: BFGS from the
prior median and from prior draws, the inverse of the finite-difference Hessian at the best
optimum as the first inverse mass matrix. A posterior can also hold a poor local mode that a
single start falls into and NUTS never leaves (simulation-based calibration, :mod:`.sbc`,
found one in the battery fit); so chains do not all start at the best optimum: they are dealt
round the distinct optima whose Laplace mass is not negligible, each from an overdispersed
draw of its optimum's Laplace approximation, and chains that cannot leave different modes
then disagree, which R-hat sees.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import arviz as az
import jax
import jax.numpy as jnp
import numpy as np
import numpyro
from numpyro.infer import Predictive, init_to_median, log_likelihood

from uavuq_bayes.probabilistic import sites

Progress = Callable[[str, int, int], None]

LAPLACE_STARTS = 8  # BFGS starts: the prior median and 7 prior draws
CHUNK = 50  # NUTS iterations per compiled call: between two calls Ctrl-C and progress get in


@dataclass(frozen=True)
class PriorMedian:
    """Chains start at the median of 15 prior draws (numpyro's ``init_to_median``), each from
    its own draws, with numpyro's identity starting mass matrix."""


@dataclass(frozen=True)
class Laplace:
    """Chains start from Laplace approximations of the posterior (see the module docstring).

    ``starts``: BFGS runs (the prior median, then prior draws). ``spread``: start draws come
    from ``N(x_k, spread^2 cov_k)`` at optimum ``k`` (above 1: overdispersed). ``max_log_mass_gap``:
    an optimum whose Laplace mass is below ``exp(-gap)`` times the best one's gets no chain.
    """

    starts: int = LAPLACE_STARTS
    spread: float = 1.5
    max_log_mass_gap: float = math.log(100.0)


@dataclass(frozen=True)
class Sampler:
    """How NUTS runs for one calibration problem (numpyro's ``NUTS`` arguments).

    ``target_accept``: the step-size adaptation's acceptance target. ``dense_mass``: a full
    inverse mass matrix. ``max_tree_depth``: the largest number of trajectory doublings.
    ``forward_mode``: differentiate the potential in forward mode (faster for a few
    parameters through a long ``lax.scan``). ``regularize_mass_matrix``: shrink each warm-up
    window's covariance towards ``1e-3 I`` (numpyro's default); off for a posterior far
    narrower than that, where the shrinkage, not the posterior, would set the step size.
    ``start``: where chains begin (:class:`PriorMedian` or :class:`Laplace`).
    ``adapt_mass_matrix``: re-estimate the mass matrix in warm-up's windows; off, the first
    one (a :class:`Laplace` start's covariance) is kept and only the step size adapts.
    """

    target_accept: float = 0.8
    dense_mass: bool = False
    max_tree_depth: int = 10
    forward_mode: bool = False
    regularize_mass_matrix: bool = True
    adapt_mass_matrix: bool = True
    start: PriorMedian | Laplace = PriorMedian()


@dataclass(frozen=True)
class Points:
    """An observed site stored as one flat dimension of points (ArviZ's pointwise layout).

    ``fitted`` (bool, the site's shape): the points in the likelihood, kept in
    ``observed_data``, ``log_likelihood`` and the predictive groups; ``held_out``: points
    outside the likelihood, predicted in the ``predictions`` group (their measured values in
    ``predictions_constant_data``). ``coords``: per element of the site's array, e.g. the
    test and the time of each sample, attached to the points as coordinates.
    """

    dim: str
    fitted: np.ndarray
    held_out: np.ndarray | None = None
    coords: Mapping[str, np.ndarray] = field(default_factory=dict)


@dataclass(frozen=True)
class Labels:
    """How a fit's arrays are named in its InferenceData: ArviZ ``dims`` and ``coords`` of
    whole sites, :class:`Points` of observed sites, the model's inputs as ``constant_data``
    (``{name: (dims, values)}``) with their own ``coords`` in ``coords``."""

    dims: Mapping[str, Sequence[str]] = field(default_factory=dict)
    coords: Mapping[str, object] = field(default_factory=dict)
    points: Mapping[str, Points] = field(default_factory=dict)
    constant_data: Mapping[str, tuple] = field(default_factory=dict)


def sample_series(frames: Sequence, columns: Sequence[str]) -> dict[str, tuple]:
    """Columns of ``frames`` as ``constant_data`` over ``(experiment, sample)``, each row
    NaN-padded to the longest file: the inputs a saved posterior's model is run on again."""
    out = {}
    for name in columns:
        series = [f[name].to_numpy(float) for f in frames]
        padded = np.full((len(series), max(c.size for c in series)), np.nan)
        for k, c in enumerate(series):
            padded[k, : c.size] = c
        out[name] = (("experiment", "sample"), padded)
    return out


# --- start ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Optimum:
    """One local minimum of the potential in flat unconstrained coordinates."""

    x: np.ndarray
    potential: float
    root: np.ndarray  # cov = root @ root.T, cov the inverse of the finite-difference Hessian

    @property
    def cov(self) -> np.ndarray:
        return self.root @ self.root.T

    @property
    def log_mass(self) -> float:
        """Log of the Laplace approximation's mass (up to a constant shared by all optima)."""
        return -self.potential + 0.5 * float(np.linalg.slogdet(self.cov)[1])


def _minimise(objective, x0: np.ndarray):
    import scipy.optimize

    return scipy.optimize.minimize(objective, x0, jac=True, method="BFGS",
                                   options={"maxiter": 5000, "gtol": 1e-6})  # fmt: skip


def optima(
    value_and_grad: Callable, starts: np.ndarray, progress: Progress | None = None
) -> list[Optimum]:
    """Distinct local minima of a potential from BFGS runs at every row of ``starts`` ``(S, d)``,
    best (largest Laplace mass) first; optima whose Hessian is not positive definite dropped.

    Two optima are one when they lie within one standard deviation of each other in the
    metric of the better one's Hessian. ``value_and_grad(x) -> (value, grad)``.
    """

    def objective(x):
        value, grad = value_and_grad(jax.numpy.asarray(x))
        value = float(value)
        return (value if np.isfinite(value) else np.inf), np.nan_to_num(
            np.asarray(grad, dtype=float)
        )

    found = []
    rows = np.atleast_2d(np.asarray(starts, dtype=float))
    for k, x0 in enumerate(rows):
        if np.isfinite(objective(x0)[0]):
            opt = _minimise(objective, x0)
            if np.isfinite(opt.fun):
                found.append(opt)
        if progress is not None:
            progress("starting point search", k + 1, len(rows))
    kept: list[Optimum] = []
    for opt in sorted(found, key=lambda o: o.fun):
        if any(_within_one_sd(opt.x, m) for m in kept):
            continue
        root = _inverse_hessian_root(objective, opt)
        if root is not None:
            kept.append(Optimum(np.asarray(opt.x, dtype=float), float(opt.fun), root))
    return sorted(kept, key=lambda m: -m.log_mass)


def _within_one_sd(x: np.ndarray, m: Optimum) -> bool:
    d = x - m.x
    return float(d @ np.linalg.solve(m.cov, d)) < 1.0


def _inverse_hessian_root(objective, opt) -> np.ndarray | None:
    """A square root of the inverse of the central finite-difference Hessian at ``opt.x``
    (steps of 1e-3 of BFGS's scale estimates), or ``None`` where it is not positive definite."""
    x = opt.x
    h = 1e-3 * np.sqrt(np.clip(np.diag(np.atleast_2d(opt.hess_inv)), 1e-16, 1.0))
    points = np.concatenate([x + np.diag(h), x - np.diag(h)])
    grads = np.stack([objective(p)[1] for p in points])  # the compiled gradient, 2 d times
    d = x.size
    hessian = ((grads[:d] - grads[d:]) / (2.0 * h[:, None])).T
    hessian = 0.5 * (hessian + hessian.T)
    eigval, eigvec = np.linalg.eigh(hessian)
    if not (np.all(np.isfinite(eigval)) and eigval.min() > 0.0):
        return None
    return eigvec / np.sqrt(eigval)


def start_points(
    found: Sequence[Optimum], key, chains: int, spread: float = 1.0, max_log_mass_gap=np.inf
) -> np.ndarray:
    """``(chains, d)`` starts: chain ``c`` from ``N(x_k, spread^2 cov_k)`` of optimum ``k = c mod
    K``, over the ``K`` optima (best first) within ``max_log_mass_gap`` of the best's log mass."""
    best = found[0].log_mass
    plausible = [m for m in found if best - m.log_mass <= max_log_mass_gap]
    z = np.asarray(jax.random.normal(key, (chains, found[0].x.size)))
    rows = []
    for c in range(chains):
        m = plausible[c % len(plausible)]
        rows.append(m.x + spread * z[c] @ m.root.T)
    return np.stack(rows)


def laplace_from(value_and_grad: Callable, starts: np.ndarray, key, chains: int):
    """The Laplace approximation at the best optimum of BFGS from every row of ``starts``.

    Returns ``(cov, draws, x, f)``, ``draws`` ``(chains, d)`` from ``N(x, cov)``, or ``None``
    when no optimum has a positive definite Hessian (see :func:`optima`).
    """
    found = optima(value_and_grad, starts)
    if not found:
        return None
    best = found[0]
    return best.cov, start_points(found[:1], key, chains), best.x, best.potential


def prior_draws_flat(model, model_kwargs: Mapping, key, n: int) -> np.ndarray:
    """``(n, d)`` flat unconstrained points drawn from the prior (numpyro's ``init_to_sample``,
    one call per key of ``split(key, n)``).

    One key at a time, not numpyro's batched call over the keys: that compiles a vmapped
    initialisation of the whole model, where single calls reuse what the first
    initialisation compiled. The draws are the same. Only the value is checked finite:
    numpyro's gradient check would compile the gradient.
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


@dataclass(frozen=True)
class Start:
    """Where the chains of a fit begin: flat unconstrained ``z0`` ``(chains, d)``, the first
    inverse mass matrix (``None``: identity), the optima found, and the model's potential."""

    z0: np.ndarray
    inverse_mass: np.ndarray | None
    optima: tuple
    unravel: Callable
    potential_fn: Callable
    postprocess_fn: Callable


def _initialise(model, model_kwargs: Mapping, key):
    from numpyro.infer.util import initialize_model

    # validate_grad=False: numpyro would compile the gradient only to check it is finite at
    # the start; BFGS and the sampler compile their own.
    return initialize_model(key, model, model_kwargs=dict(model_kwargs),
                            init_strategy=init_to_median(num_samples=15),
                            validate_grad=False)  # fmt: skip


def start(
    model,
    model_kwargs: Mapping,
    key,
    chains: int,
    sampler: Sampler = Sampler(),
    progress: Progress | None = None,
) -> Start:
    """The :class:`Start` of ``chains`` chains under ``sampler.start``; a :class:`Laplace` start
    whose optima all have an indefinite Hessian falls back to :class:`PriorMedian`."""
    from jax.flatten_util import ravel_pytree

    # As numpyro's MCMC: one key per chain, its second half for the chain's initialisation.
    init_keys = [jax.random.split(k)[1] for k in jax.random.split(key, chains)]
    _, k_start, k_points = jax.random.split(jax.random.fold_in(key, 1), 3)
    info = _initialise(model, model_kwargs, init_keys[0])
    median, unravel = ravel_pytree(info.param_info.z)
    found: list[Optimum] = []
    inverse_mass = None
    how = sampler.start
    if isinstance(how, Laplace):
        value_and_grad = jax.jit(jax.value_and_grad(lambda x: info.potential_fn(unravel(x))))
        points = np.asarray(median, dtype=float)[None]
        if how.starts > 1:
            points = np.concatenate(
                [points, prior_draws_flat(model, model_kwargs, k_points, how.starts - 1)]
            )
        found = optima(value_and_grad, points, progress)
        if found:
            z0 = start_points(found, k_start, chains, how.spread, how.max_log_mass_gap)
            cov = found[0].cov
            inverse_mass = cov if sampler.dense_mass else np.diag(cov)
    if inverse_mass is None:
        rest = [_initialise(model, model_kwargs, k).param_info.z for k in init_keys[1:]]
        z0 = np.stack([np.asarray(ravel_pytree(z)[0], dtype=float)
                       for z in [info.param_info.z, *rest]])  # fmt: skip
    return Start(z0, inverse_mass, tuple(found), unravel, info.potential_fn, info.postprocess_fn)


def laplace(model, model_kwargs: Mapping, key, chains: int, starts: int = LAPLACE_STARTS):
    """``(cov, init_params)`` of a dense :class:`Laplace` start, or ``None`` when no optimum
    has a positive definite Hessian; ``init_params`` in NUTS's unconstrained coordinates."""
    s = start(model, model_kwargs, key, chains, Sampler(dense_mass=True, start=Laplace(starts)))
    if s.inverse_mass is None:
        return None
    init = jax.vmap(s.unravel)(jnp.asarray(s.z0))
    if chains == 1:
        init = jax.tree_util.tree_map(lambda a: a[0], init)
    return s.inverse_mass, init


# --- sample --------------------------------------------------------------------------------

# Per-draw sampler statistics, in ArviZ's names (the energy plot and E-BFMI need energy).
STATS = ("diverging", "energy", "lp", "n_steps", "tree_depth", "acceptance_rate", "step_size")


def sample(
    begin: Start,
    sampler: Sampler,
    *,
    warmup: int,
    draws: int,
    key,
    chunk: int = CHUNK,
    progress: Progress | None = None,
) -> tuple[dict, dict]:
    """Warm-up and ``draws`` NUTS draws of every chain of ``begin``, in compiled calls of
    ``chunk`` iterations (the same compiled call each time); returns ``(samples, stats)``,
    arrays ``(chain, draw, ...)``: constrained values of every site, :data:`STATS`.

    ``key`` is split into one key per chain. The chain's own key and state carry over from
    one call to the next, so the draws do not depend on ``chunk``.
    """
    from numpyro.infer.hmc import hmc

    chains = begin.z0.shape[0]
    init_kernel, sample_kernel = hmc(potential_fn=begin.potential_fn, algo="NUTS")
    options = {
        "dense_mass": sampler.dense_mass,
        "target_accept_prob": sampler.target_accept,
        "max_tree_depth": sampler.max_tree_depth,
        "forward_mode_differentiation": sampler.forward_mode,
        "regularize_mass_matrix": sampler.regularize_mass_matrix,
        "adapt_mass_matrix": sampler.adapt_mass_matrix,
    }
    mass = None if begin.inverse_mass is None else jnp.asarray(begin.inverse_mass)

    def init_one(z, k):
        # numpyro's HMC.init: the first half of the chain's key drives the kernel.
        return init_kernel(begin.unravel(z), warmup, inverse_mass_matrix=mass,
                           rng_key=jax.random.split(k)[0], **options)  # fmt: skip

    shapes = jax.eval_shape(begin.postprocess_fn, begin.unravel(jnp.asarray(begin.z0[0])))

    def constrained(s):
        # Only draws are constrained (and their deterministic sites computed): under warm-up
        # the branch that returns zeros runs instead, as numpyro's MCMC skips them.
        return jax.lax.cond(s.i > warmup, begin.postprocess_fn,
                            lambda _: jax.tree.map(lambda a: jnp.zeros(a.shape, a.dtype), shapes),
                            s.z)  # fmt: skip

    def chunk_one(state):
        def step(s, _):
            s = sample_kernel(s)
            out = (constrained(s), s.diverging, s.energy, s.potential_energy,
                   s.num_steps, s.accept_prob, s.adapt_state.step_size)  # fmt: skip
            return s, out

        return jax.lax.scan(step, state, None, length=chunk)

    keys = jax.random.split(key, chains)
    z0 = jnp.asarray(begin.z0)
    # One chain a device when there are enough (pmap); a lone chain needs no pmap.
    parallel = chains > 1 and jax.local_device_count() >= chains
    if progress is not None:
        progress("compiling", 0, 1)
    if parallel:
        states = jax.pmap(init_one)(z0, keys)
        advance = jax.pmap(chunk_one).lower(states).compile()
    else:
        init = jax.jit(init_one)
        states = [init(z0[c], keys[c]) for c in range(chains)]
        advance = jax.jit(chunk_one).lower(states[0]).compile()
    if progress is not None:
        progress("compiling", 1, 1)
    total = warmup + draws
    pieces = []
    done = 0
    while done < total:
        if parallel:
            states, out = advance(states)
        else:
            results = [advance(s) for s in states]
            states = [r[0] for r in results]
            out = jax.tree.map(lambda *a: jnp.stack(a), *[r[1] for r in results])
        pieces.append(jax.tree.map(np.asarray, out))
        done += chunk
        if progress is not None:
            if done - chunk < warmup:
                progress("warm-up", min(done, warmup), warmup)
            if done > warmup:
                progress("sampling", min(done - warmup, draws), draws)
    values, diverging, energy, potential, steps, accept, step_size = jax.tree.map(
        lambda *a: np.concatenate(a, axis=1)[:, warmup:total], *pieces
    )
    stats = {
        "diverging": diverging,
        "energy": energy,
        "lp": -potential,
        "n_steps": steps,
        "tree_depth": np.log2(steps).astype(int) + 1,
        "acceptance_rate": accept,
        "step_size": step_size,
    }
    return values, stats


# --- predict and convert -------------------------------------------------------------------


def _flat(samples: Mapping, chains: int, draws: int) -> dict:
    return {
        k: np.asarray(v).reshape((chains * draws, *np.shape(v)[2:])) for k, v in samples.items()
    }


def _by_chain(flat: Mapping, chains: int) -> dict:
    return {k: np.asarray(v).reshape((chains, -1, *np.shape(v)[1:])) for k, v in flat.items()}


def fit(
    model: Callable,
    data: Mapping,
    observed: Mapping,
    sampler: Sampler = Sampler(),
    *,
    chains: int = 4,
    warmup: int = 1000,
    draws: int = 1000,
    seed: int = 0,
    prior_draws: int = 500,
    labels: Labels = Labels(),
    attrs: Mapping | None = None,
    progress: Progress | None = None,
) -> az.InferenceData:
    """Calibrate ``model(**data, **observed)`` by NUTS under ``sampler``; the full InferenceData.

    ``observed`` maps the observation keyword arguments of the model to their values (``None``
    gives the predictive). The posterior predictive and the pointwise log-likelihood are
    computed for every draw. ``progress(phase, done, total)`` is called between the stages
    and between compiled chunks of sampling.
    """
    key = jax.random.PRNGKey(seed)
    k_prior, k_mcmc, k_post = jax.random.split(key, 3)
    kwargs = {**data, **observed}
    begin = start(model, kwargs, k_mcmc, chains, sampler, progress)
    samples, stats = sample(begin, sampler, warmup=warmup, draws=draws, key=k_mcmc,
                            progress=progress)  # fmt: skip
    obs_names = [name for name in observed if observed[name] is not None]
    every_draw = _flat(samples, chains, draws)
    steps = 3

    def report(done):
        if progress is not None:
            progress("predictive checks", done, steps)

    report(0)
    # parallel: one vmapped call, which compiles the model's jitted pieces once for the batch
    # (numpyro's default, a lax.map over the draws, compiles the whole model again each time).
    prior = Predictive(model, num_samples=prior_draws, parallel=True)(k_prior, **data)
    report(1)
    post_pred = Predictive(model, posterior_samples=every_draw, parallel=True)(k_post, **data)
    report(2)
    pointwise = log_likelihood(model, every_draw, parallel=True, **kwargs)
    report(3)
    idata = to_inference_data(
        posterior=samples,
        sample_stats=stats,
        prior={k: np.asarray(v)[None] for k, v in prior.items()},
        log_likelihood=_by_chain({k: pointwise[k] for k in obs_names}, chains),
        posterior_predictive=_by_chain({k: post_pred[k] for k in obs_names}, chains),
        observed={k: np.asarray(observed[k]) for k in obs_names},
        labels=labels,
        categories=sites.categories(model, **data),
    )
    idata.attrs.update(
        {
            "sampler": "numpyro NUTS",
            "chains": chains,
            "warmup": warmup,
            "draws": draws,
            "seed": seed,
            "max_tree_depth": sampler.max_tree_depth,
            "target_accept": sampler.target_accept,
            "start": type(sampler.start).__name__,
            "start_optima": len(begin.optima),
        }
    )
    idata.attrs.update(dict(attrs or {}))
    return idata


def _dims_of(name: str, shape: tuple, labels: Labels, observed_shape=None) -> list[str]:
    """Dimension names of a site's trailing ``shape``: the labels' dims where they fit."""
    given = list(labels.dims.get(name, ()))
    if len(given) == len(shape):
        return given
    if observed_shape is not None and tuple(shape) == tuple(observed_shape) and given:
        return given
    return [f"{name}_dim_{k}" for k in range(len(shape))]


def _site_dataset(values: Mapping, labels: Labels, observed: Mapping, sample_dims: int):
    """An xarray Dataset of ``values`` (leading ``sample_dims`` axes chain, draw), observed
    sites reduced to their :class:`Points`."""
    import xarray as xr

    lead = ["chain", "draw"][:sample_dims]
    variables, coords = {}, {}
    for name, v in values.items():
        v = np.asarray(v)
        trailing = v.shape[sample_dims:]
        points = labels.points.get(name)
        obs_shape = np.shape(observed[name]) if name in observed else None
        if points is not None and obs_shape is not None and trailing == obs_shape:
            v = v[(slice(None),) * sample_dims + (np.asarray(points.fitted),)]
            variables[name] = xr.DataArray(v, dims=[*lead, points.dim])
            coords.update(_point_coords(points, points.fitted))
            continue
        dims = _dims_of(name, trailing, labels, obs_shape)
        variables[name] = xr.DataArray(v, dims=[*lead, *dims])
        coords.update({d: labels.coords[d] for d in dims if d in labels.coords})
    ds = xr.Dataset(variables)
    return ds.assign_coords({k: c for k, c in coords.items() if _fits(ds, k, c)})


def _fits(ds, name, coord) -> bool:
    if isinstance(coord, tuple):
        return coord[0] in ds.dims and len(coord[1]) == ds.sizes[coord[0]]
    return name in ds.dims and len(coord) == ds.sizes[name]


def _point_coords(points: Points, selection) -> dict:
    selection = np.asarray(selection)
    return {
        k: (points.dim, np.broadcast_to(np.asarray(c), selection.shape)[selection])
        for k, c in points.coords.items()
    }


def to_inference_data(
    *,
    posterior: Mapping,
    sample_stats: Mapping,
    prior: Mapping,
    log_likelihood: Mapping,
    posterior_predictive: Mapping,
    observed: Mapping,
    labels: Labels = Labels(),
    categories: Mapping[str, str] | None = None,
) -> az.InferenceData:
    """ArviZ InferenceData from arrays with leading ``(chain, draw)`` axes (``observed``:
    without), named by ``labels``; ``categories`` (site -> uncertainty category) go into the
    ``uncertainty`` attribute of every variable of that name in every group."""
    import xarray as xr

    obs_names = set(observed)
    groups = {
        "posterior": _site_dataset(posterior, labels, {}, 2),
        "sample_stats": xr.Dataset(
            {k: (["chain", "draw"], np.asarray(v)) for k, v in sample_stats.items()}
        ),  # fmt: skip
        "prior": _site_dataset(
            {k: v for k, v in prior.items() if k not in obs_names}, labels, {}, 2
        ),  # fmt: skip
        "prior_predictive": _site_dataset(
            {k: prior[k] for k in obs_names if k in prior}, labels, observed, 2
        ),  # fmt: skip
        "log_likelihood": _site_dataset(log_likelihood, labels, observed, 2),
        "posterior_predictive": _site_dataset(posterior_predictive, labels, observed, 2),
        "observed_data": _site_dataset(observed, labels, observed, 0),
    }
    held = {k: p for k, p in labels.points.items() if k in obs_names and p.held_out is not None}
    if held:
        predictions, measured, coords = {}, {}, {}
        for name, p in held.items():
            sel = np.asarray(p.held_out)
            dim = f"{p.dim}_held_out"
            predictions[name] = (
                ["chain", "draw", dim],
                np.asarray(posterior_predictive[name])[..., sel],
            )
            measured[name] = ([dim], np.asarray(observed[name])[sel])
            coords.update({k: (dim, c[1]) for k, c in _point_coords(p, sel).items()})
        groups["predictions"] = xr.Dataset(predictions).assign_coords(coords)
        groups["predictions_constant_data"] = xr.Dataset(measured).assign_coords(coords)
        groups["predictions_constant_data"].attrs["meaning"] = (
            "measured values at the held-out points, which the likelihood did not see"
        )
    if labels.constant_data:
        const = xr.Dataset(
            {k: (list(d), np.asarray(v)) for k, (d, v) in labels.constant_data.items()}
        )
        groups["constant_data"] = const.assign_coords(
            {k: c for k, c in labels.coords.items() if _fits(const, k, c)}
        )
    for ds in groups.values():
        for name, var in ds.data_vars.items():
            category = (categories or {}).get(name)
            if category is not None:
                var.attrs["uncertainty"] = category
    idata = az.InferenceData(**groups)
    for group in idata.groups():
        idata[group].attrs.update({"inference_library": "numpyro",
                                   "inference_library_version": numpyro.__version__})  # fmt: skip
    return idata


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
