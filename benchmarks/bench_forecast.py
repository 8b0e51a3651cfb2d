"""EOD forecast from a posterior: 2000 samples of posterior x Eq. (2) process noise x future load.

Work: the shipped survey mission (data/mission_survey.csv), 2000 samples; the posterior is the
NetCDF given as the first argument, or a synthetic one around the default cell (q_mobile 1 %,
R_o 3 %, sigma_q = 1 C/s^0.5). Timed after compilation, best of 3, the samples spread over
the cores (:mod:`uavuq_bayes.parallel`):

1. the forecast from the pad (t = 0, a full cell);
2. the forecast from t_pred = 1200 s of a synthetic flight (the filtered state given), and the
   filter itself (extended Kalman filter, 2000 posterior draws);
3. the alternative it replaces: Euler-Maruyama of the full Eq. (2) at dt = 1 s (the uncertainty
   package's ``stochastic_discharge``) on the same draws, EOD from the 1 s voltage path;
4. progpy's ``MonteCarlo`` predictor (Euler, dt = 1 s, its own additive process noise) on
   ``N_PROGPY`` samples, scaled linearly to 2000;
5. for the load on the machine at the time, bench_battery.py's 1000 deterministic discharges.

The Eq. (2) comparison (3) is also the accuracy check of the forecast's slow-mode reduction, at
the shipped data's noise (0.5, 1.0 C/s^0.5) and at the paper's sigma^2 = 10 C^2/s: mean, spread
and quantiles of the EOD, with the load and the parameters frozen so that only the process noise
differs.

    .venv/bin/python benchmarks/bench_forecast.py [POSTERIOR.nc]
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import warnings

from uavuq_bayes import parallel

parallel.use_host_devices()  # before JAX starts: the forecast's samples spread over the cores

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from _common import best_of, machine, table  # noqa: E402

import uavuq_bayes  # noqa: E402, F401  (float64)
from uavuq_bayes import inputs, solve  # noqa: E402
from uavuq_bayes.health import posterior_forecast  # noqa: E402
from uavuq_bayes.health import prognosis as pg  # noqa: E402
from uavuq_bayes.health.state_estimation import Flight, filter_states  # noqa: E402
from uavuq_bayes.load_models import read_mission  # noqa: E402
from uavuq_bayes.physics import battery as bat  # noqa: E402
from uavuq_bayes.solve import battery_trajectory  # noqa: E402
from uavuq_bayes.uncertainty import taxonomy  # noqa: E402
from uavuq_bayes.uncertainty.distributions import stochastic_discharge  # noqa: E402

N = 2000
N_PROGPY = 10
T_PRED = 1200.0
MISSION = "data/mission_survey.csv"
CELL = bat.BatteryParams()


def synthetic_draws(n: int, sigma_q: float = 1.0) -> dict:
    rng = np.random.default_rng(0)
    return {
        "q_mobile": jnp.asarray(CELL.q_mobile * np.exp(0.01 * rng.normal(size=n))),
        "R_o": jnp.asarray(CELL.R_o * np.exp(0.03 * rng.normal(size=n))),
        "sigma_v": jnp.full(n, 0.005),
        "sigma_q_sp": jnp.full(n, sigma_q),
        "sigma_q_bp": jnp.full(n, sigma_q),
    }


def flight(cell, mission) -> Flight:
    load = mission.realise(mission.sample_multipliers(jax.random.key(7), 1)[0])
    tr = battery_trajectory(cell, load, dt=1.0, x0=bat.initial_state(cell, 0.98))
    t = np.asarray(tr["time_s"])
    keep = t == np.round(t)
    rng = np.random.default_rng(1)
    return Flight(
        jnp.asarray(t[keep]),
        jnp.asarray(np.asarray(tr["current_a"])[keep] + rng.normal(0, 0.01, keep.sum())),
        jnp.asarray(np.asarray(tr["voltage_v"])[keep] + rng.normal(0, 0.005, keep.sum())),
    )


def timed_first(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def euler_maruyama_eod(cell, plan, sigma_q_sp, sigma_q_bp, keys):
    """EOD of the full Eq. (2) by Euler-Maruyama at dt = 1 s, crossing interpolated linearly."""

    def one(key):
        ts, xs = stochastic_discharge(
            cell, plan, bat.initial_state(cell), key, sigma_q_sp=sigma_q_sp,
            sigma_q_bp=sigma_q_bp, dt=1.0, t_end=2800.0,
        )  # fmt: skip
        v = jax.vmap(lambda x: bat.voltage(cell, x))(xs)
        k = jnp.argmax((v <= cell.V_EOD) | ~jnp.isfinite(v))
        v_after = jnp.where(jnp.isfinite(v[k]), v[k], 0.0)
        return ts[k - 1] + (v[k - 1] - cell.V_EOD) / (v[k - 1] - v_after)

    return jax.jit(jax.vmap(one))(keys)


def progpy_seconds(mission) -> float:
    from progpy.models import BatteryElectroChemEOD
    from progpy.predictors import MonteCarlo
    from progpy.uncertain_data import UnweightedSamples

    model = BatteryElectroChemEOD()
    times, values = np.asarray(mission.plan.times), np.asarray(mission.plan.values)

    def loading(t, x=None):
        k = max(np.searchsorted(times, t, side="right") - 1, 0)
        v = model.output(x)["v"] if x is not None else 4.1
        return model.InputContainer({"i": values[k] / v})

    x0 = model.initialize()
    start = time.perf_counter()
    MonteCarlo(model).predict(
        UnweightedSamples([x0] * N_PROGPY), loading, dt=1.0, events=["EOD"], save_freq=1e9,
        n_samples=N_PROGPY,
    )  # fmt: skip
    return (time.perf_counter() - start) * N / N_PROGPY


def main():
    warnings.filterwarnings("ignore")
    mission = read_mission(MISSION)
    if len(sys.argv) > 1:
        source = sys.argv[1]
        posterior, cell = posterior_forecast.read_posterior(source)
        draws = pg.posterior_draws(posterior, N, jax.random.key(0), source=source)
    else:
        source, cell = "synthetic posterior", CELL
        draws = synthetic_draws(N)
    key = jax.random.key(1)

    ds, t_first = timed_first(lambda: pg.forecast_eod(cell, mission, draws, key))
    t_pad = best_of(lambda: pg.forecast_eod(cell, mission, draws, key))

    log = flight(cell, mission)
    _, t_filter_first = timed_first(lambda: pg.observe(cell, mission, log, T_PRED, draws))
    t_filter = best_of(lambda: filter_states(cell, log, T_PRED, draws).mean.block_until_ready())
    obs = pg.observe(cell, mission, log, T_PRED, draws)
    pg.forecast_eod(cell, mission, draws, key, observation=obs)
    t_obs = best_of(lambda: pg.forecast_eod(cell, mission, draws, key, observation=obs))

    frozen = [c for c in pg.CATEGORIES if c is not taxonomy.Category.MODEL_ABSTRACTION]
    mean_cell = dataclasses.replace(
        cell, q_mobile=jnp.mean(draws["q_mobile"]), R_o=jnp.mean(draws["R_o"])
    )
    keys = jax.random.split(jax.random.key(2), N)
    comparisons = []
    for label, s_sp, s_bp in (
        ("shipped data's", 0.5, 1.0),
        ("paper's", math.sqrt(10), math.sqrt(10)),
    ):
        noisy = {**draws, "sigma_q_sp": jnp.full(N, s_sp), "sigma_q_bp": jnp.full(N, s_bp)}
        reduced = pg.forecast_eod(mean_cell, mission, noisy, key, frozen=frozen)["eod_s"].values
        em = np.asarray(euler_maruyama_eod(mean_cell, mission.plan, s_sp, s_bp, keys))
        comparisons.append((label, s_sp, s_bp, reduced, em))
    t_em = best_of(
        lambda: euler_maruyama_eod(mean_cell, mission.plan, 0.5, 1.0, keys).block_until_ready(), 1
    )
    t_progpy = progpy_seconds(mission)
    # The machine's load of the moment: the battery benchmark's batch, 0.333 s when recorded.
    x0 = jnp.broadcast_to(bat.initial_state(CELL), (1000, len(bat.STATE_NAMES)))
    reference = jax.jit(lambda x: solve.eod_times(CELL, inputs.ConstantCurrent(2.0), x0=x))
    reference(x0).block_until_ready()
    t_reference = best_of(lambda: reference(x0).block_until_ready())

    rows = [
        [f"{N}-sample forecast from the pad (t = 0)", f"{t_pad:.3f} s", f"{t_first:.1f} s"],
        [f"{N}-sample forecast from t_pred = {T_PRED:.0f} s (state given)", f"{t_obs:.3f} s", "-"],
        [
            f"EKF to t_pred = {T_PRED:.0f} s for {N} posterior draws",
            f"{t_filter:.3f} s",
            f"{t_filter_first:.1f} s",
        ],
        [f"{N} Euler-Maruyama paths of Eq. (2), dt = 1 s", f"{t_em:.3f} s", "-"],
        [f"progpy MonteCarlo, {N_PROGPY} samples scaled to {N}", f"{t_progpy:.1f} s", "-"],
        [
            "reference: bench_battery's 1000 discharges at 2 A (0.333 s recorded)",
            f"{t_reference:.3f} s",
            "-",
        ],
    ]
    print(
        f"machine: {machine()}; jax {jax.__version__}; posterior: {source}; "
        f"samples spread over {parallel.n_shards()} CPU device(s)"
    )
    print(table(["work", "time (after compilation)", "first call"], rows))
    print(f"\nforecast from the pad: {pg.summary(ds)}")

    def stats(x):
        q05, q50, q95 = np.quantile(x, [0.05, 0.5, 0.95])
        return [f"{np.mean(x):.1f}", f"{np.std(x):.1f}", f"{q05:.1f}", f"{q50:.1f}", f"{q95:.1f}"]

    for label, s_sp, s_bp, reduced, em in comparisons:
        print(f"\nEq. (2) at the {label} noise, sigma_q_sp = {s_sp:.3g}, sigma_q_bp = {s_bp:.3g} "
              "C/s^0.5; load and parameters frozen (EOD, s):")  # fmt: skip
        print(table(["method", "mean", "sd", "q05", "median", "q95"], [
            ["slow-mode forecast (diffrax, adaptive)", *stats(reduced)],
            ["Euler-Maruyama, full Eq. (2), dt = 1 s", *stats(em)],
        ]))  # fmt: skip
        print(f"mean difference {100 * (np.mean(reduced) / np.mean(em) - 1):+.2f} %, "
              f"sd ratio {np.std(reduced) / np.std(em):.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
