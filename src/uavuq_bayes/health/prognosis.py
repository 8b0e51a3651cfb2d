"""Posterior-predictive forecasts of the end of discharge (EOD) and the remaining flight time.

Each forecast sample combines one draw of every uncertainty source, each tagged with its
category of Figure 1 (:data:`SOURCES`):

* model parameters ``q_mobile``, ``R_o`` — a posterior draw (``model_parameter``);
* the Eq. (2) process noise on ``q_s_p``, ``q_b_p`` — a Brownian path scaled by a posterior draw
  of ``sigma_q_sp``, ``sigma_q_bp`` (``model_abstraction``);
* the future load — the mission plan times per-phase multipliers (:mod:`uavuq_bayes.load_models`,
  ``input_operational``);
* the state at the prediction time ``t_pred`` — a fully charged cell at ``t_pred = 0``, or,
  given the flight so far, a draw from the filtered state (``input_initial_condition``);
* for a new cell's fit (:mod:`uavuq_bayes.probabilistic.new_cell`): its OCV and time constants
  per draw, and its OU model discrepancy in the voltage, a path per sample (``model_abstraction``).

Process noise, integrated exactly in its slow mode. Eq. (2)'s independent shocks on the surface
and bulk charges split into two modes of the linear surface-bulk exchange (A.2, A.3): the total
positive charge ``q_p = q_s_p + q_b_p``, which the exchange does not touch and which therefore
performs a Brownian motion of variance ``(sigma_q_sp^2 + sigma_q_bp^2) t`` spread over surface and
bulk in proportion to their volumes; and the surface-bulk imbalance, an Ornstein-Uhlenbeck
process that the exchange pulls back in ``v_s v_b t_diffusion / v`` (12.6 s for the default
cell) and whose stationary spread is a few coulombs (a few millivolts). The forecast keeps the
slow mode: with ``x = y + beta(t) e``, ``e = (v_s, v_b, 0, ...) / v``, the state ``y`` obeys the
ordinary differential equation ``dy/dt = f(y + beta(t) e)`` (the exchange term is blind to
``beta e``), which diffrax integrates adaptively to the EOD event with the Brownian path
``beta`` sampled on a grid of ``noise_dt`` and interpolated by a C1 cubic. This costs about as
much as a deterministic discharge, where an Euler-Maruyama integration of both modes at 1 s
costs several times more. What is dropped is the fast mode's jitter, which can tip the voltage
over the threshold a little early, at a step of the load near the end. Against the full
Euler-Maruyama of Eq. (2) (``benchmarks/bench_forecast.py``, 2000 samples, recorded in
``benchmarks/RESULTS.md``): at the shipped data's noise (0.5 and 1.0 C/s^0.5) the EOD
quantiles agree within a second; at the paper's sigma^2 = 10 C^2/s the mean is 0.3 % later,
the spread 14 % smaller and the 5 % quantile 90 s later. For noise that large, integrate Eq. (2)
in full (:func:`uavuq_bayes.uncertainty.distributions.stochastic_discharge`).

Randomness comes from one ``jax.random`` key, split the same way whatever is frozen, so that
forecasts with some sources frozen (:func:`variance_by_category`) use common random numbers;
freezing a category is :func:`uavuq_bayes.probabilistic.sites.hold` on the sources' story.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Collection, Mapping
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist
import xarray as xr
from numpyro import handlers

from uavuq_bayes import io, parallel, solve
from uavuq_bayes.errors import InputError
from uavuq_bayes.health.state_estimation import Flight, StateBelief, filter_states
from uavuq_bayes.inputs import Piecewise
from uavuq_bayes.load_models import LOAD_SITE, MissionLoad, observed_multipliers
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import sites
from uavuq_bayes.probabilistic.battery import (
    CALIBRATED,
    PARAMETER_NAMES,
)
from uavuq_bayes.probabilistic.new_cell import ou_from_scores
from uavuq_bayes.uncertainty import taxonomy

# The battery fit's variables (uavuq_bayes.probabilistic.battery): calibrated and noise.
POSTERIOR_VARS = PARAMETER_NAMES
PARAMETER_VARS = CALIBRATED
NOISE_VARS = ("sigma_q_sp", "sigma_q_bp")
STATE_SITE = "soc_0"  # the registry's initial-condition entry (initial state of charge/charges)
# A new cell's fit (uavuq_bayes.probabilistic.new_cell) calibrates more of the cell, has an OU
# model discrepancy (sigma_d, ell_d) in place of Eq. (2) noise: drawn where the file has them.
CELL_VARS = ("t_diffusion", "t_sp", "t_sn", "U_0p", "A_p")
DISCREPANCY_VARS = ("sigma_d", "ell_d")
REQUIRED_VARS = ("q_mobile", "R_o")
NEW_CELL_UNITS = {"t_diffusion": "s", "t_sp": "s", "t_sn": "s", "U_0p": "V", "A_p": "J/mol",
                  "sigma_d": "V", "ell_d": "s"}  # fmt: skip

Category = taxonomy.Category

# Category of every random quantity a forecast draws, read from the registry.
SOURCES: Mapping[str, Category] = {
    name: taxonomy.get(name).category
    for name in (*PARAMETER_VARS, *NOISE_VARS, LOAD_SITE, STATE_SITE, *CELL_VARS[:3],
                 *DISCREPANCY_VARS)
} | {"U_0p": Category.MODEL_PARAMETER, "A_p": Category.MODEL_PARAMETER}  # fmt: skip
CATEGORIES: tuple[Category, ...] = tuple(dict.fromkeys(SOURCES.values()))

NOISE_DT = 60.0  # s, grid of the Brownian path of the slow process-noise mode
N_SAVE = 241  # points of the voltage fan
RTOL = 1e-6  # EOD numerical error below 1 ms at this tolerance (tests/test_solve.py)
MAX_STEPS = 16_384
T_LIMIT = solve.T_MAX  # s, the latest an EOD search reaches when a profile ends early
CHUNK = 4096  # samples integrated at once: bounds the solver's working memory
MEMORY_FRACTION = 0.25  # of the machine's memory, the most a forecast's samples may hold


def _drawn(posterior: xr.Dataset) -> tuple[str, ...]:
    """The variables a forecast draws from ``posterior``: those of a shipped-cell fit, or of a
    new cell's (no Eq. (2) noise; its cell variables and discrepancy)."""
    if "sigma_d" in posterior.data_vars:
        return (*REQUIRED_VARS, *(n for n in CELL_VARS + DISCREPANCY_VARS if n in posterior))
    return POSTERIOR_VARS


def check_variables(posterior: xr.Dataset, source: str) -> None:
    missing = [name for name in _drawn(posterior) if name not in posterior.data_vars]
    if missing:
        raise InputError(f"{source}: missing posterior variable(s) {', '.join(missing)}")


def posterior_draws(posterior: xr.Dataset, n: int, key: jax.Array, source: str = "posterior"):
    """``n`` joint draws of :data:`POSTERIOR_VARS` (or a new cell's variables) from a
    ``(chain, draw)`` posterior; a new cell's Eq. (2) noise scales are zero.

    Draws are picked at random, without replacement when ``n`` does not exceed the posterior's
    size, so the joint dependence between parameters is kept.
    """
    check_variables(posterior, source)
    flat = {}
    for name in _drawn(posterior):
        da = posterior[name]
        extra = [d for d in da.dims if d not in ("chain", "draw")]
        if extra and name != "A_p":
            raise InputError(f"{source}: {name} must be a scalar per draw, has dims {extra}")
        values = np.asarray(da.stack(s=[d for d in ("chain", "draw") if d in da.dims]), float)
        if not np.all(np.isfinite(values)):
            raise InputError(f"{source}: {name} has non-finite draws")
        positive = name in (*PARAMETER_VARS, *CELL_VARS[:3], "ell_d")
        if name not in ("U_0p", "A_p") and np.any(values <= 0 if positive else values < 0):
            raise InputError(f"{source}: {name} has draws that are not positive")
        flat[name] = values.T if extra else values.reshape(-1)
    total = flat["q_mobile"].size
    if n < 1:
        raise InputError(f"number of samples must be positive, got {n}")
    index = np.asarray(jax.random.choice(key, total, (n,), replace=n > total))
    out = {name: jnp.asarray(values[index]) for name, values in flat.items()}
    return {**{name: jnp.zeros(n) for name in NOISE_VARS if name not in out}, **out}


def _hermite(w: jax.Array, dt: float, s: jax.Array) -> jax.Array:
    """C1 cubic (Catmull-Rom) interpolation of grid values ``w[k] = W(k dt)`` at ``s`` >= 0."""
    n = w.shape[0]
    u = s / dt
    k = jnp.clip(jnp.floor(u).astype(jnp.int32), 0, n - 2)
    u = u - k
    w0, w1 = w[k], w[k + 1]
    m0 = 0.5 * (w1 - w[jnp.maximum(k - 1, 0)])
    m1 = 0.5 * (w[jnp.minimum(k + 2, n - 1)] - w0)
    u2, u3 = u * u, u * u * u
    return (
        (2 * u3 - 3 * u2 + 1) * w0
        + (u3 - 2 * u2 + u) * m0
        + (3 * u2 - 2 * u3) * w1
        + (u3 - u2) * m1
    )


def slow_mode(params: bat.BatteryParams) -> jax.Array:
    """Direction ``e`` (8,) of the slow Eq. (2) mode: charge shared by positive surface and bulk."""
    f = params.vol_s_fraction
    return jnp.zeros(len(bat.STATE_NAMES)).at[bat.Q_S_P].set(f).at[bat.Q_B_P].set(1.0 - f)


@eqx.filter_jit
def _simulate(
    params, plan, x0, draws, brownian, multipliers, t0, t_max, save_ts, k_end, noise_dt, rtol
):
    """EOD time ``(n,)``, voltage at ``save_ts`` ``(n, n_save)`` and state of charge at
    ``save_ts[k_end]`` (the mission's end; NaN once EOD has come) of each sample."""

    def one(x0_i, draw, w, m):
        fields = {k: draw[k] for k in (*PARAMETER_VARS, *CELL_VARS) if k in draw}
        cell = dataclasses.replace(params, **fields)
        load = Piecewise(plan.times, plan.values * m, plan.kind)
        beta_scale = jnp.sqrt(draw["sigma_q_sp"] ** 2 + draw["sigma_q_bp"] ** 2)
        e = slow_mode(cell)
        w, delta = w[0], w[1]  # the slow mode's unit Brownian path, the discrepancy's path (V)

        def state(t, y):
            return y + beta_scale * _hermite(w, noise_dt, jnp.maximum(t - t0, 0.0)) * e

        def volts(t, y):
            # The model discrepancy is in the measured voltage, not in the cell's state: the
            # load's current (power / voltage) sees the model's voltage.
            s = jnp.maximum(t - t0, 0.0)
            return bat.voltage(cell, state(t, y)) + _hermite(delta, noise_dt, s)

        def vector_field(t, y, args):
            x = state(t, y)
            return bat.derivatives(cell, x, load.current(t, bat.voltage(cell, x)))

        def eod(t, y, args):
            return volts(t, y) - cell.V_EOD

        sol = solve.solve(
            vector_field, x0_i, t_max, saveat=save_ts, event=eod, rtol=rtol, atol=rtol,
            jump_ts=plan.jump_times, max_steps=MAX_STEPS, t0=t0,
        )  # fmt: skip
        v = jax.vmap(volts)(save_ts, sol.ys[:-1])
        # After an event diffrax stores the event time in the first unreached slot: mask it too.
        reached = sol.ts[:-1] == save_ts
        soc_end = bat.state_of_charge(cell, state(save_ts[k_end], sol.ys[k_end]))
        return (
            sol.t_event,
            jnp.where(reached, v, jnp.nan),
            jnp.where(reached[k_end] & (k_end >= 0), soc_end, jnp.nan),
        )

    return jax.vmap(one)(x0, draws, brownian, multipliers)


def _grid_points(t_max: float, noise_dt: float) -> int:
    return int(math.ceil(t_max / noise_dt)) + 3


def sample_bytes(mission: MissionLoad, *, n_save: int = N_SAVE, noise_dt: float = NOISE_DT) -> int:
    """Bytes a forecast holds per sample at most: the voltage fan, the Brownian and discrepancy
    paths to :data:`T_LIMIT`, multipliers, states and draws, twice (the Dataset and its file)."""
    floats = n_save + 2 * _grid_points(T_LIMIT, noise_dt) + mission.n_phases + 2 * 8 + 32
    return 2 * 8 * floats


def max_samples(mission: MissionLoad, **kw) -> tuple[int, int]:
    """``(n, limit_bytes)``: the most samples a forecast of ``mission`` may draw, and the memory
    they may take (:data:`MEMORY_FRACTION` of this machine's)."""
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        memory = 8 * 2**30
    limit = int(MEMORY_FRACTION * memory)
    return limit // sample_bytes(mission, **kw), limit


def check_sample_count(mission: MissionLoad, n: int, **kw) -> None:
    """Refuse, before any work, ``n`` samples that would not fit in memory."""
    if n < 1:
        raise InputError(f"--samples must be positive, got {n}")
    most, limit = max_samples(mission, **kw)
    if n > most:
        need = n * sample_bytes(mission, **kw)
        raise InputError(
            f"--samples {n} would take about {need / 2**30:.3g} GiB; at most {most} samples fit "
            f"in {limit / 2**30:.3g} GiB ({MEMORY_FRACTION:.0%} of this machine's memory)"
        )


def _run(params, plan, src, t_pred, t_max, save_ts, k_end, noise_dt, rtol, progress):
    """:func:`_simulate` over the samples in chunks of :data:`CHUNK` (one compilation)."""
    rows = (src["x0"], src["draws"], src["brownian"], src["multipliers"])
    n = int(src["x0"].shape[0])
    size = min(n, CHUNK)
    parts = []
    for start in range(0, n, size):
        part = jax.tree.map(lambda a, k=start: a[k : k + size], rows)
        m = int(part[0].shape[0])
        if m < size:  # pad the last chunk to the compiled shape
            part = jax.tree.map(
                lambda a, pad=size - m: jnp.concatenate([a, jnp.repeat(a[-1:], pad, 0)]), part
            )
        batch, _ = parallel.shard_rows(part)
        # k_end as an array: a Python int would be static under filter_jit, one compilation
        # per prediction time (the mission's end falls on another point of each fan's grid).
        out = _simulate(
            params, plan, *batch, jnp.asarray(t_pred), jnp.asarray(t_max), save_ts,
            jnp.asarray(k_end), noise_dt, rtol,
        )  # fmt: skip
        parts.append([np.asarray(a)[:m] for a in out])
        if progress is not None:
            progress("sampling", start + m, n)
    return [np.concatenate(column) for column in zip(*parts, strict=True)]


def _frozen_set(frozen: Collection) -> frozenset[Category]:
    out = set()
    for c in frozen:
        try:
            out.add(c if isinstance(c, Category) else Category(c))
        except ValueError:
            known = ", ".join(c.value for c in CATEGORIES)
            raise InputError(
                f"unknown uncertainty category {c!r} (forecast sources: {known})"
            ) from None
    return frozenset(out)


class Observation(eqx.Module):
    """What the flight up to ``t_pred`` (s) says about the forecast's sources.

    ``belief``: the filtered state for each posterior draw; ``belief_at_mean``: the same for the
    posterior-mean parameters (one row, used when the parameters are frozen); ``known``: the
    multipliers of the phases flown so far (NaN for the rest).
    """

    t_pred: float
    belief: StateBelief
    belief_at_mean: StateBelief
    known: jax.Array


def observe(
    params: bat.BatteryParams,
    mission: MissionLoad,
    flight: Flight,
    t_pred: float,
    draws: Mapping[str, jax.Array],
    *,
    source: str = "flight data",
) -> Observation:
    """Condition a forecast on the flight so far: filter the state, measure the phases flown."""
    belief = filter_states(params, flight, t_pred, draws, source=source)
    at_mean = filter_states(
        params,
        flight,
        t_pred,
        {k: jnp.mean(v, keepdims=True) for k, v in draws.items()},
        source=source,
    )
    known = observed_multipliers(mission, flight.time_s, flight.current_a, flight.voltage_v, t_pred)
    return Observation(float(t_pred), belief, at_mean, jnp.asarray(known))


PATH_SITE = "process_noise_increments"  # the Brownian path's increments, tagged like sigma_q_sp
DISCREPANCY_SITE = "discrepancy_scores"  # the OU discrepancy path's scores, tagged like sigma_d


def _story(draws: Mapping[str, jax.Array], n: int, n_grid: int, n_phases: int, noise_dt, keys):
    """A forecast's random inputs as one generative story, a tagged sample site each: the
    posterior draws of the parameters and noise scales, the increments of the Brownian path, the
    standard-normal scores of the phase multipliers and of the state at ``t_pred``. Every site
    draws from its own key, so holding some of them leaves the others' numbers unchanged."""
    k_noise, k_load, k_state = keys
    for name, value in draws.items():
        tag = {"uncertainty": SOURCES[name].value}
        numpyro.sample(name, dist.Delta(value, event_dim=value.ndim - 1), infer=tag)
    numpyro.sample(
        PATH_SITE,
        dist.Normal(0.0, math.sqrt(noise_dt)),
        rng_key=k_noise,
        sample_shape=(n, n_grid - 1),
        infer={"uncertainty": SOURCES["sigma_q_sp"].value},
    )
    if "sigma_d" in draws:  # a new cell's OU discrepancy: its standard-normal scores
        numpyro.sample(
            DISCREPANCY_SITE,
            dist.Normal(),
            rng_key=jax.random.fold_in(k_noise, 1),
            sample_shape=(n, n_grid),
            infer={"uncertainty": SOURCES["sigma_d"].value},
        )
    sites.sample(LOAD_SITE, dist.Normal(), rng_key=k_load, sample_shape=(n, n_phases))
    sites.sample(STATE_SITE, dist.Normal(), rng_key=k_state, sample_shape=(n, len(bat.STATE_NAMES)))


def draw_sources(
    params: bat.BatteryParams,
    mission: MissionLoad,
    draws: Mapping[str, jax.Array],
    key: jax.Array,
    *,
    observation: Observation | None = None,
    frozen: Collection = (),
    t_max: float,
    noise_dt: float = NOISE_DT,
) -> dict:
    """Every random input of a forecast, one row per sample, with ``frozen`` categories held
    (:func:`sites.hold` on :func:`_story`).

    Held sources take their mean or typical value: parameters their posterior mean (and the
    state filtered with it), process noise a zero path, the load its plan (continued from the
    phases flown), the state its filtered mean (at ``t = 0``: the full cell). The key is split the
    same way whatever is held (common random numbers).
    """
    frozen = _frozen_set(frozen)
    n = draws["q_mobile"].shape[0]
    t0 = 0.0 if observation is None else observation.t_pred
    # The grid spans [0, t_max] whatever t0 (one shape, one compilation for every t_pred);
    # Catmull-Rom reads one point beyond the last interval used.
    n_grid = int(math.ceil(t_max / noise_dt)) + 3
    names = (*PARAMETER_VARS, *NOISE_VARS, *CELL_VARS, *DISCREPANCY_VARS)
    draws = {name: jnp.asarray(draws[name]) for name in names if name in draws}
    means = {
        name: jnp.broadcast_to(jnp.mean(draws[name], axis=0), draws[name].shape)
        for name in (*PARAMETER_VARS, *CELL_VARS)
        if name in draws
    }
    story = sites.hold(_story, frozen, values=means)
    trace = handlers.trace(story).get_trace(
        draws, n, n_grid, mission.n_phases, noise_dt, jax.random.split(key, 3)
    )
    drawn = {name: trace[name]["value"] for name in draws}
    increments = trace[PATH_SITE]["value"]
    brownian = jnp.concatenate([jnp.zeros((n, 1)), jnp.cumsum(increments, axis=1)], axis=1)
    delta = jnp.zeros_like(brownian)
    if DISCREPANCY_SITE in trace:
        steps = jnp.full(brownian.shape, noise_dt)
        delta = jax.vmap(ou_from_scores)(
            trace[DISCREPANCY_SITE]["value"], steps, drawn["sigma_d"], drawn["ell_d"]
        )
    brownian = jnp.stack([brownian, delta], axis=1)
    known = None if observation is None else observation.known
    multipliers = mission.multipliers(trace[LOAD_SITE]["value"], known)
    if observation is None:
        x0 = jax.vmap(lambda q: bat.initial_state(dataclasses.replace(params, q_mobile=q)))(
            drawn["q_mobile"]
        )
    else:
        params_held = SOURCES["q_mobile"] in frozen
        belief = observation.belief_at_mean if params_held else observation.belief
        mean = jnp.broadcast_to(belief.mean, (n, belief.mean.shape[-1]))
        cov = jnp.broadcast_to(belief.cov, (n, *belief.cov.shape[-2:]))
        chol = jnp.linalg.cholesky(cov)
        x0 = mean + jnp.einsum("nij,nj->ni", chol, trace[STATE_SITE]["value"])
    return {"draws": drawn, "brownian": brownian, "multipliers": multipliers, "x0": x0, "t0": t0}


def forecast_eod(
    params: bat.BatteryParams,
    mission: MissionLoad,
    draws: Mapping[str, jax.Array],
    key: jax.Array,
    *,
    observation: Observation | None = None,
    frozen: Collection = (),
    t_max: float | None = None,
    noise_dt: float = NOISE_DT,
    n_save: int = N_SAVE,
    rtol: float = RTOL,
    progress=None,
) -> xr.Dataset:
    """Samples of the EOD time and remaining flight time under ``mission`` (one per draw).

    ``draws`` maps :data:`PARAMETER_VARS` and :data:`NOISE_VARS` to ``(n,)`` arrays (posterior
    draws, :func:`posterior_draws`); ``observation`` is what the flight so far says
    (:func:`observe`; ``None``: a full cell at ``t = 0``). ``frozen`` lists categories to hold at their
    mean or plan. A sample still flying at the mission's end keeps drawing its last row's load
    until EOD. The EOD search runs to ``t_max`` (s); by default to twice the mission's end,
    doubled until every sample has reached EOD or :data:`T_LIMIT` is reached; samples without
    an EOD by then have ``eod_s = inf`` (counted in the ``n_without_eod`` attribute).
    ``progress(phase, done, total)`` hears of each chunk of samples done.

    Returns a Dataset: ``eod_s``, ``remaining_s``, ``time_left_at_end_s`` (EOD minus the mission's
    end: negative when the mission is not completed), ``soc_at_end`` and ``charge_left_c`` (state
    of charge and charge, C, at the mission's end; NaN for the samples whose EOD comes first) and
    the drawn sources on ``(sample,)``, ``load_multiplier`` on ``(sample, phase)``,
    ``voltage_v`` on ``(sample, time)`` (NaN after EOD, ``n_save`` times from ``t_pred`` to the
    search's end, the mission's end among them); attributes ``t_pred_s``, ``mission_end_s``,
    ``t_max_s``, ``p_complete`` (``P(EOD > mission end)``), ``n_without_eod``.
    """
    t_pred = 0.0 if observation is None else observation.t_pred
    end = mission.end_time
    extend = t_max is None
    t_max = float(2.0 * end if t_max is None else t_max)
    if not math.isfinite(t_max):
        raise InputError(f"t_max must be finite, got {t_max:g}")
    if extend:
        t_max = max(t_max, min(2.0 * t_pred, T_LIMIT))
    if not t_max > t_pred:
        raise InputError(f"t_max ({t_max:g} s) must lie after the prediction time ({t_pred:g} s)")
    n = int(draws["q_mobile"].shape[0])
    if observation is not None and observation.belief.mean.shape != (n, len(bat.STATE_NAMES)):
        raise ValueError(
            f"state belief has shape {observation.belief.mean.shape}, expected ({n}, 8)"
        )
    while True:
        src = draw_sources(
            params, mission, draws, key, observation=observation, frozen=frozen, t_max=t_max,
            noise_dt=noise_dt,
        )  # fmt: skip
        # The fan runs to the search's end, on a grid of fixed size with the mission's end on it.
        save_ts = np.linspace(t_pred, t_max, n_save)
        k_end = -1
        if t_pred < end <= t_max:
            k_end = int(np.argmin(np.abs(save_ts[1:] - end))) + 1
            save_ts[k_end] = end
        eod, voltage, soc_end = _run(
            params, mission.plan, src, t_pred, t_max, jnp.asarray(save_ts), k_end, noise_dt,
            rtol, progress,
        )  # fmt: skip
        if not extend or np.isfinite(eod).all() or t_max >= T_LIMIT:
            break
        t_max = min(2.0 * t_max, T_LIMIT)
        if progress is not None:
            progress(f"extending the EOD search to {t_max:.0f} s", 0, 0)
    return _dataset(mission, src, eod, voltage, soc_end, save_ts, t_pred, t_max, frozen)


def _dataset(mission, src, eod, voltage, soc_end, save_ts, t_pred, t_max, frozen) -> xr.Dataset:
    def tagged(values, dims, units, site, description):
        attrs = {"units": units, "uncertainty": SOURCES[site].value, "description": description}
        return xr.DataArray(np.asarray(values), dims=dims, attrs=attrs)

    def derived(values, units, description):
        return xr.DataArray(
            np.asarray(values), dims="sample", attrs={"units": units, "description": description}
        )

    draws = src["draws"]
    end = mission.end_time
    ds = xr.Dataset(
        {
            "eod_s": derived(eod, "s", "time of end of discharge (V = V_EOD)"),
            "remaining_s": derived(eod - t_pred, "s", "remaining flight time from t_pred"),
            "time_left_at_end_s": derived(eod - end, "s", "EOD minus the mission's end, the last row's load held (negative: mission not completed)"),
            "soc_at_end": derived(soc_end, "1", "state of charge at the mission's end (NaN: EOD came first)"),
            "charge_left_c": derived(soc_end * np.asarray(draws["q_mobile"]), "C", "charge left at the mission's end, q_mobile x soc_at_end (NaN: EOD came first)"),
            "voltage_v": xr.DataArray(voltage, dims=("sample", "time"), attrs={"units": "V", "description": "terminal voltage (NaN after EOD)"}),
            "q_mobile": tagged(draws["q_mobile"], "sample", "C", "q_mobile", "posterior draw"),
            "R_o": tagged(draws["R_o"], "sample", "ohm", "R_o", "posterior draw"),
            "sigma_q_sp": tagged(draws["sigma_q_sp"], "sample", "C/s^0.5", "sigma_q_sp", "posterior draw, Eq. (2)"),
            "sigma_q_bp": tagged(draws["sigma_q_bp"], "sample", "C/s^0.5", "sigma_q_bp", "posterior draw, Eq. (2)"),
            **{k: tagged(draws[k], ("sample", "rk_term")[: np.ndim(draws[k])], NEW_CELL_UNITS[k], k,
                         "posterior draw, new cell") for k in NEW_CELL_UNITS if k in draws},
            "load_multiplier": tagged(src["multipliers"], ("sample", "phase"), "-", LOAD_SITE, "future load / plan, per phase"),
            "x_pred": tagged(src["x0"], ("sample", "state"), "", STATE_SITE, "cell state at t_pred"),
        },
        coords={
            "sample": np.arange(eod.size),
            "time": xr.DataArray(save_ts, dims="time", attrs={"units": "s"}),
            "phase": list(mission.phases),
            "phase_start_s": ("phase", np.asarray(mission.plan.times)),
            "state": list(bat.STATE_NAMES),
        },
    )  # fmt: skip
    finite = np.isfinite(eod)
    ds.attrs.update(
        t_pred_s=t_pred,
        mission_end_s=end,
        t_max_s=t_max,
        p_complete=float(np.mean(eod > end)),
        n_without_eod=int(np.sum(~finite)),
        frozen=",".join(sorted(c.value for c in _frozen_set(frozen))),
        load_kind=mission.plan.kind,
    )
    return ds


SUMMARY_AFTER = ("time_left_at_end_s", "soc_at_end", "charge_left_c")


def _row(name: str, x: np.ndarray) -> dict:
    x = x[~np.isnan(x)]
    if not x.size:
        return {"quantity": name, "mean": np.nan, "median": np.nan, "q05": np.nan, "q95": np.nan}
    q05, median, q95 = np.quantile(x, [0.05, 0.5, 0.95])
    return {"quantity": name, "mean": float(np.mean(x)), "median": median, "q05": q05, "q95": q95}


def summary(ds: xr.Dataset) -> list[dict]:
    """Rows ``quantity, mean, median, q05, q95``: ``eod_s`` (and ``remaining_s`` when
    ``t_pred > 0``), ``p_complete`` (its value in ``mean``), then what is left at the mission's
    end: ``time_left_at_end_s`` (all samples), ``soc_at_end`` and ``charge_left_c`` (the samples
    that complete the mission; NaN when none does)."""
    names = ["eod_s"] + (["remaining_s"] if ds.attrs["t_pred_s"] > 0 else [])
    rows = [_row(name, np.asarray(ds[name])) for name in names]
    nan = {"median": np.nan, "q05": np.nan, "q95": np.nan}
    rows.append({"quantity": "p_complete", "mean": ds.attrs["p_complete"], **nan})
    rows += [_row(name, np.asarray(ds[name])) for name in SUMMARY_AFTER if name in ds]
    return rows


def variance_by_category(
    params: bat.BatteryParams,
    mission: MissionLoad,
    draws: Mapping[str, jax.Array],
    key: jax.Array,
    *,
    quantity: str = "remaining_s",
    **kw,
) -> xr.Dataset:
    """Each uncertainty category's share of a forecast's variance, by freezing sources.

    With the same random numbers throughout, ``alone`` is the variance with only that
    category random (all others at their mean or plan), ``without`` the variance with only it
    frozen. ``first_order = alone / total`` (its share on its own) and ``total_effect = 1 -
    without / total`` (its share including interactions) bracket the category's contribution,
    the way first- and total-order Sobol' indices do; with additive effects they coincide and
    sum to one. Keyword arguments go to :func:`forecast_eod`.
    """
    present = [
        c for c in CATEGORIES if c != SOURCES[STATE_SITE] or kw.get("observation") is not None
    ]

    def var(frozen):
        x = np.asarray(forecast_eod(params, mission, draws, key, frozen=frozen, **kw)[quantity])
        return float(np.var(x[np.isfinite(x)], ddof=1))

    total = var(())
    alone = [var([c for c in present if c != cat]) for cat in present]
    without = [var([cat]) for cat in present]
    labels = [c.value for c in present]
    ds = xr.Dataset(
        {
            "variance_alone": ("category", alone),
            "variance_without": ("category", without),
            "first_order": ("category", np.asarray(alone) / total),
            "total_effect": ("category", 1.0 - np.asarray(without) / total),
        },
        coords={"category": labels},
        attrs={"quantity": quantity, "variance_total": total, "units": "s^2"},
    )
    return ds


def summary_path(path: str | Path) -> Path:
    """Where :func:`write_forecast` puts the summary CSV of a forecast written to ``path``."""
    return Path(path).with_suffix(".csv")


def write_forecast(
    ds: xr.Dataset, path: str | Path, force: bool = False, *, outputs: io.Outputs | None = None
) -> tuple[Path, Path]:
    """Write the samples to ``path`` (NetCDF) and the :func:`summary` beside it (``.csv``).

    Both appear or neither; with ``outputs`` they join that command's outputs instead.
    """
    import pandas as pd

    if outputs is None:
        with io.Outputs(force) as outputs:
            return write_forecast(ds, path, outputs=outputs)
    path, csv = Path(path), summary_path(path)
    frame = pd.DataFrame(summary(ds))
    outputs.write(path, lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))
    outputs.write(csv, lambda tmp: frame.to_csv(tmp, index=False, float_format="%.9g"))
    return path, csv
