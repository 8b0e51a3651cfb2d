"""Prognosis study (issue [E], "Must show"): accuracy on shipped data with known truth, interval
coverage over synthetic replications (fit, forecast, compare), variance shares by category.

``shipped``: the posterior of ``uavuq fit battery`` on the three shipped progpy discharges (given
as ``--posterior``), and progpy flights of the same true cell (data/MANIFEST.yaml's parameters
and Eq. (2) noise, its sensor noise) through the shipped survey mission: one flying the plan
exactly, ``--flights`` more with their load drawn from the mission's load model. Forecasts from
t = 0 and from 25, 50, 75 and 90 % of the true EOD (state filtered from the flight so far); per
prediction time the median, 90 % interval, relative accuracy and CRPS; per flight the α-λ,
prognostic-horizon, CRA and convergence metrics and the α-λ plot; for the plan flight the fan
chart at 50 % and the variance split by category at t = 0 and at 50 %.

``coverage``: ``--replications`` times: a true cell drawn from the registry priors of q_mobile
and R_o (Eq. (2) and sensor noise as shipped); one short synthetic discharge (4 A for 1000 s,
about half the charge; Euler-Maruyama of the full Eq. (2) at 1 s) fitted by NUTS with the shipped
battery model and its NUTS settings (multi-start Laplace start), reduced for time (2 chains x
``--draws`` after as many warm-up steps, trees at most ``--depth`` deep); a flight of that
cell through the mission (its own load draw, Euler-Maruyama of Eq. (2)); forecasts from t = 0 and
from 600, 1200 and 1800 s; does the 90 % interval hold the true EOD?

``coverage --load known --t-diffusion-sd 0.2``: the coverage study where the battery posterior
matters. The forecaster is given the flight's realised load (the mission's plan times the
drawn multipliers, no load uncertainty), so that the parameter and process-noise parts carry
the EOD's variance; the true cell is outside the fit's model: besides q_mobile and R_o from
their priors, its ``t_diffusion`` is log-normal about the default with that log-sd, while the
fit and the forecaster hold the default. Per prediction time (one interval per replication,
independent) the number of 90 % intervals holding the truth is checked two-sidedly against
the central 95 % range of Binomial(n, 0.9).

    .venv/bin/python benchmarks/study_prognosis.py shipped --posterior POST.nc --out runs/prognosis
    .venv/bin/python benchmarks/study_prognosis.py coverage --replications 20 --out runs/prognosis
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np


def progpy_flight(mission, multipliers, seed: int):
    """A progpy flight of the shipped true cell through ``mission`` (power = plan x multipliers):
    :func:`uavuq_bayes.datagen.battery.progpy_flight`."""
    from uavuq_bayes import datagen as dg

    starts = np.asarray(mission.plan.times)
    power = np.asarray(mission.plan.values) * np.asarray(multipliers)
    return dg.progpy_flight(
        lambda t: float(power[max(np.searchsorted(starts, t, side="right") - 1, 0)]), seed
    )


def _flight_of(frame):
    import jax.numpy as jnp

    from uavuq_bayes.health.state_estimation import Flight

    return Flight(*(jnp.asarray(frame[c].to_numpy()) for c in ("time_s", "current_a", "voltage_v")))


def shipped(args):
    import jax

    from uavuq_bayes import io
    from uavuq_bayes.health import forecast_assessment, posterior_forecast
    from uavuq_bayes.health import prognosis as pg
    from uavuq_bayes.load_models import read_mission
    from uavuq_bayes.report.figures_prognosis import plot_alpha_lambda, plot_forecast_fan

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mission = read_mission("data/mission_survey.csv")
    posterior, cell = posterior_forecast.read_posterior(args.posterior)
    key = jax.random.key(args.seed)
    k_draw, k_load, k_fc, k_var = jax.random.split(key, 4)
    draws = pg.posterior_draws(posterior, args.samples, k_draw)
    # The plan flown exactly, then flights whose load is drawn from the mission's load model.
    flights = {"plan": np.ones(mission.n_phases)}
    for f in range(args.flights):
        flights[f"draw{f}"] = np.asarray(
            mission.sample_multipliers(jax.random.fold_in(k_load, f), 1)[0]
        )
    result = {"mission_end_s": mission.end_time, "samples": args.samples, "flights": {}}
    for f, (name, multipliers) in enumerate(flights.items()):
        frame, eod_true = progpy_flight(mission, multipliers, seed=args.seed + 10 + f)
        io.atomic_write(
            out / f"flight_{name}.csv",
            lambda p, fr=frame: fr.to_csv(p, index=False, float_format="%.6f"),
            True,
        )
        flight = _flight_of(frame)
        t_preds = [0.0] + [round(x * eod_true) for x in (0.25, 0.5, 0.75, 0.9)]
        start = time.perf_counter()
        profile = forecast_assessment.forecasts_along(
            cell, mission, draws, flight, t_preds, jax.random.fold_in(k_fc, f)
        )
        summary = forecast_assessment.assess_forecasts(mission, profile, eod_true)
        rul = summary.pop("rul")
        summary["forecast_wall_s"] = time.perf_counter() - start
        summary["multipliers"] = multipliers.round(4).tolist()
        result["flights"][name] = summary
        plot_alpha_lambda(t_preds, rul, eod_true, out / f"alpha_lambda_{name}.png", alpha=0.1)
        if name == "plan":
            plot_forecast_fan(
                profile[2], out / "fan_plan_50pct.png", v_eod=cell.V_EOD, eod_true=eod_true
            )
            for label, t_split in (("t0", 0.0), ("50pct", t_preds[2])):
                obs = (
                    None
                    if t_split == 0
                    else pg.observe(cell, mission, flight, float(t_split), draws)
                )
                split = pg.variance_by_category(cell, mission, draws, k_var, observation=obs)
                result[f"variance_by_category_{label}"] = {
                    "t_pred_s": t_split,
                    "variance_total_s2": split.attrs["variance_total"],
                    "shares": split.to_dataframe()[["first_order", "total_effect"]].to_dict(
                        orient="index"
                    ),
                }
        print(name, json.dumps(summary["per_prediction"], default=float), flush=True)
    rows = [r for fl in result["flights"].values() for r in fl["per_prediction"]]
    result["all"] = {
        "forecasts": len(rows),
        "median_within_3pct": int(sum(abs(r["median_error_pct"]) <= 3 for r in rows)),
        "interval_holds": int(sum(r["interval_holds_truth"] for r in rows)),
    }
    (out / "shipped.json").write_text(json.dumps(result, indent=2, default=float))
    print(json.dumps(result["all"]), {k: v for k, v in result.items() if k.startswith("variance")})


def synthetic_discharge(cell, current_a: float, duration_s: float, key, noise: dict):
    """A constant-current discharge by Euler-Maruyama of Eq. (2) at 1 s for ``duration_s``."""
    import jax
    import pandas as pd

    from uavuq_bayes.inputs import ConstantCurrent
    from uavuq_bayes.physics import battery as bat
    from uavuq_bayes.uncertainty.distributions import stochastic_discharge

    k_path, k_sensor = jax.random.split(key)
    ts, xs = stochastic_discharge(
        cell, ConstantCurrent(current_a), bat.initial_state(cell), k_path,
        sigma_q_sp=noise["sigma_q_sp"], sigma_q_bp=noise["sigma_q_bp"], dt=1.0, t_end=duration_s,
    )  # fmt: skip
    v = np.asarray(jax.vmap(lambda x: bat.voltage(cell, x))(xs))
    rng = np.random.default_rng(np.asarray(jax.random.key_data(k_sensor))[-1])
    return pd.DataFrame(
        {
            "time_s": np.asarray(ts),
            "current_a": current_a + rng.normal(0, noise["sigma_i"], v.size),
            "voltage_v": v + rng.normal(0, noise["sigma_v"], v.size),
        }
    )


def synthetic_flight(cell, mission, multipliers, key, noise: dict):
    """A flight by Euler-Maruyama of Eq. (2) at 1 s through the realised mission load."""
    import jax
    import pandas as pd

    from uavuq_bayes.physics import battery as bat
    from uavuq_bayes.uncertainty.distributions import stochastic_discharge

    k_path, k_sensor = jax.random.split(key)
    load = mission.realise(multipliers)
    ts, xs = stochastic_discharge(
        cell, load, bat.initial_state(cell), k_path, sigma_q_sp=noise["sigma_q_sp"],
        sigma_q_bp=noise["sigma_q_bp"], dt=1.0, t_end=float(2 * mission.end_time),
    )  # fmt: skip
    ts = np.asarray(ts)
    v = np.asarray(jax.vmap(lambda x: bat.voltage(cell, x))(xs))
    k = int(np.argmax(~(v > cell.V_EOD)))
    v_after = v[k] if np.isfinite(v[k]) else 0.0
    eod = ts[k - 1] + (v[k - 1] - cell.V_EOD) / (v[k - 1] - v_after)
    # current_a[j] flowed over (t[j-1], t[j]] (uavuq_bayes.datasets' convention).
    i = np.asarray(jax.vmap(load.current)(ts[:k], v[:k]))
    i = np.concatenate([i[:1], i[:-1]])
    rng = np.random.default_rng(np.asarray(jax.random.key_data(k_sensor))[-1])
    frame = pd.DataFrame(
        {
            "time_s": ts[:k],
            "current_a": i + rng.normal(0, noise["sigma_i"], k),
            "voltage_v": v[:k] + rng.normal(0, noise["sigma_v"], k),
        }
    )
    return frame, float(eod)


def coverage(args):
    import arviz as az
    import jax

    from uavuq_bayes import datagen as dg
    from uavuq_bayes.health import forecast_assessment, metrics
    from uavuq_bayes.health import prognosis as pg
    from uavuq_bayes.inference import nuts
    from uavuq_bayes.inference.problems import BATTERY_SAMPLER
    from uavuq_bayes.load_models import MissionLoad, read_mission
    from uavuq_bayes.physics import battery as bat
    from uavuq_bayes.probabilistic.battery import battery_model, prepare
    from uavuq_bayes.uncertainty import taxonomy

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    mission = read_mission("data/mission_survey.csv")
    noise = {**dg.BATTERY_PROCESS_NOISE, **dg.BATTERY_SENSOR_NOISE}
    t_preds = (0.0, 600.0, 1200.0, 1800.0)
    records = []
    path = out / "coverage.jsonl"
    done = 0
    if path.exists():
        records = [json.loads(line) for line in path.read_text().splitlines()]
        done = len({r["replication"] for r in records})
    for rep in range(done, args.replications):
        start = time.perf_counter()
        key = jax.random.fold_in(jax.random.key(args.seed), rep)
        k_q, k_r, k_data, k_load, k_flight, k_fit, k_draw, k_fc = jax.random.split(key, 8)
        truth = dataclasses.replace(
            bat.BatteryParams(),
            q_mobile=float(taxonomy.get("q_mobile").prior().sample(k_q)),
            R_o=float(taxonomy.get("R_o").prior().sample(k_r)),
        )
        if args.t_diffusion_sd > 0:
            off = float(jax.random.normal(jax.random.fold_in(k_q, 7))) * args.t_diffusion_sd
            truth = dataclasses.replace(truth, t_diffusion=float(truth.t_diffusion * np.exp(off)))
        frames = [synthetic_discharge(truth, 4.0, 1000.0, k_data, noise)]
        fixed = bat.BatteryParams()
        data, voltage = prepare(frames, fixed)
        seed = int(np.asarray(jax.random.key_data(k_fit))[-1] % 2**31)
        idata = nuts.fit(
            battery_model, {"data": data, "fixed": fixed}, {"voltage_v": voltage},
            dataclasses.replace(BATTERY_SAMPLER, max_tree_depth=args.depth),
            chains=2, warmup=args.draws, draws=args.draws, seed=seed, prior_draws=10,
        )  # fmt: skip
        fit_s = time.perf_counter() - start
        rhat = {k: float(v) for k, v in az.rhat(idata.posterior).data_vars.items()}
        posterior_sd = {
            k: float(idata.posterior[k].std())
            for k in ("q_mobile", "R_o", "sigma_q_sp", "sigma_q_bp")
        }
        draws = pg.posterior_draws(idata.posterior, args.samples, k_draw)
        multipliers = mission.sample_multipliers(k_load, 1)[0]
        frame, eod_true = synthetic_flight(truth, mission, multipliers, k_flight, noise)
        flight = _flight_of(frame)
        usable = [t for t in t_preds if t < eod_true - 60.0]
        told = mission
        if args.load == "known":  # the realised load, no multiplier uncertainty
            told = MissionLoad(mission.realise(multipliers), 0.0, 0.0, mission.rho, mission.phases)
        profile = forecast_assessment.forecasts_along(fixed, told, draws, flight, usable, k_fc)
        for t, ds in zip(usable, profile, strict=True):
            e = ds["eod_s"].values
            lo, hi = metrics.central_interval(e, 0.9)
            records.append(
                {
                    "replication": rep,
                    "t_pred_s": t,
                    "eod_true_s": eod_true,
                    "q05": float(lo),
                    "median": float(np.median(e)),
                    "q95": float(hi),
                    "holds": bool(lo <= eod_true <= hi),
                    "pit": float(np.mean(e < eod_true)),
                    "q_mobile_true": float(truth.q_mobile),
                    "t_diffusion_true": float(truth.t_diffusion),
                    "R_o_true": float(truth.R_o),
                    "q_mobile_post_mean": float(np.mean(draws["q_mobile"])),
                    "rhat": rhat,
                    "posterior_sd": posterior_sd,
                    "sigma_q_post_mean": [
                        float(np.mean(draws[k])) for k in ("sigma_q_sp", "sigma_q_bp")
                    ],
                    "fit_s": fit_s,
                }
            )
        with path.open("w") as f:
            f.writelines(json.dumps(r) + "\n" for r in records)
        held = [r["holds"] for r in records]
        print(
            f"replication {rep + 1}/{args.replications}: EOD {eod_true:.0f} s, "
            f"{sum(r['holds'] for r in records if r['replication'] == rep)}/{len(usable)} held; "
            f"running coverage {np.mean(held):.3f} of {len(held)} ({time.perf_counter() - start:.0f} s)",
            flush=True,
        )
    import scipy.stats

    summary = {"load": args.load, "t_diffusion_sd": args.t_diffusion_sd}
    for t in t_preds:
        held = [r["holds"] for r in records if r["t_pred_s"] == t]
        lo, hi = scipy.stats.binom.interval(0.95, len(held), 0.9) if held else (None, None)
        summary[f"{t:.0f}"] = {
            "intervals": len(held),
            "held": int(sum(held)),
            "coverage": float(np.mean(held)) if held else None,
            "binomial_95pct_range_of_held": [lo, hi],
            "consistent_with_0.9": bool(held) and lo <= sum(held) <= hi,
        }
    held = [r["holds"] for r in records]
    summary["all"] = {
        "intervals": len(held),
        "coverage": float(np.mean(held)),
        "replications": args.replications,
    }
    (out / "coverage_summary.json").write_text(json.dumps(summary, indent=2))
    print(json.dumps(summary, indent=2))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="part", required=True)
    a = sub.add_parser("shipped")
    a.add_argument("--posterior", required=True)
    a.add_argument("--out", default="runs/prognosis")
    a.add_argument("--samples", type=int, default=2000)
    a.add_argument(
        "--flights", type=int, default=4, help="flights with a drawn load, besides the plan"
    )
    a.add_argument("--seed", type=int, default=0)
    b = sub.add_parser("coverage")
    b.add_argument("--replications", type=int, default=20)
    b.add_argument("--draws", type=int, default=300)
    b.add_argument("--depth", type=int, default=7, help="largest NUTS tree depth")
    b.add_argument("--samples", type=int, default=500)
    b.add_argument("--out", default="runs/prognosis")
    b.add_argument("--seed", type=int, default=0)
    b.add_argument(
        "--load",
        choices=("drawn", "known"),
        default="drawn",
        help="the forecaster's future load: the mission's load model, or the realised",
    )
    b.add_argument(
        "--t-diffusion-sd",
        type=float,
        default=0.0,
        help="log-sd of the true t_diffusion about the default the fit holds",
    )
    args = parser.parse_args()
    from uavuq_bayes import parallel

    parallel.use_host_devices()  # before JAX starts: fit chains and forecasts on every core
    import uavuq_bayes  # noqa: F401  (float64)

    {"shipped": shipped, "coverage": coverage}[args.part](args)


if __name__ == "__main__":
    main()
