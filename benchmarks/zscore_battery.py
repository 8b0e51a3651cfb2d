"""z-scores of the battery's true parameters under the Laplace approximation of the posterior,
data from the true generator (Euler-Maruyama of Eq. (2), ``battery_truth.py``).

A cheap check of the likelihood before the SBC: ``--replications`` prior draws, each one 2 A
discharge (the current profile of ``--data``) simulated by the nonlinear stochastic cell and
fitted by the Laplace approximation (best of ``--starts`` BFGS runs, finite-difference Hessian) of the
battery model in its NUTS coordinates, with the extended Kalman filter (``ekf``, the model
of ``uavuq fit battery``) and with the filter linearised about the noise-free path
(``linear``). Prints mean and sd of ``z = (truth - mode) / sd`` (in log of each parameter)
and the share beyond +-1.645 (10 % for a calibrated posterior).

    python benchmarks/zscore_battery.py [--replications 16] [--charge-fraction 0.75] [--seed 0]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replications", type=int, default=16)
    parser.add_argument("--data", type=Path, default=ROOT / "data" / "battery_cc_2a.csv")
    parser.add_argument("--charge-fraction", type=float, default=None)
    parser.add_argument("--filters", nargs="+", default=["ekf", "linear"])
    parser.add_argument("--starts", type=int, default=4, help="BFGS runs per fit")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="JSON lines of the z-scores")
    args = parser.parse_args()

    import jax
    from battery_truth import simulator
    from jax.flatten_util import ravel_pytree
    from numpyro.infer import Predictive, init_to_median
    from numpyro.infer.util import initialize_model

    import uavuq_bayes  # noqa: F401  (float64)
    from uavuq_bayes import datasets
    from uavuq_bayes.inference import nuts, problems
    from uavuq_bayes.probabilistic import battery as pb
    from uavuq_bayes.uncertainty.taxonomy import get

    frame = datasets.load_battery(args.data)
    fixed = problems.battery_fixed(args.data.parent / "battery_params.yaml")
    kwargs = {} if args.charge_fraction is None else {"charge_fraction": args.charge_fraction}
    data, _ = pb.prepare([frame], fixed, **kwargs)
    simulate = simulator(frame, fixed, charge_fraction=args.charge_fraction)
    ekf_voltage = pb.block_voltage
    linear_voltage = jax.jit(lambda p, d: (lambda m, c: (m, c.linear()))(*ekf_voltage(p, d)))
    k_prior, k_sim, k_fit = jax.random.split(jax.random.PRNGKey(args.seed), 3)
    prior = Predictive(pb.battery_model, num_samples=args.replications)(k_prior, data, fixed)
    names = [n for n in pb.PARAMETER_NAMES if n in pb.LOG_SCALES]
    centre = {n: pb._centre(get(n).prior()) for n in names}
    results = {f: [] for f in args.filters}
    fits = {}
    for f in args.filters:
        voltage = ekf_voltage if f == "ekf" else linear_voltage

        def model(data, fixed, voltage_v=None, voltage=voltage):
            pb.block_voltage = voltage  # battery_model reads it at call time
            return pb.battery_model(data, fixed, voltage_v)

        y0 = np.asarray(pb.prepare([frame], fixed, **kwargs)[1])
        info = initialize_model(k_fit, model,
                                model_kwargs={"data": data, "fixed": fixed, "voltage_v": y0},
                                init_strategy=init_to_median(num_samples=15),
                                validate_grad=False, dynamic_args=True)  # fmt: skip
        median, unravel = ravel_pytree(info.param_info.z)
        fits[f] = (model, median, jax.jit(jax.value_and_grad(
            lambda x, y, info=info, unravel=unravel: info.potential_fn(data, fixed, y)(unravel(x))
        )))  # fmt: skip
    keys = list(unravel(median))
    start = time.perf_counter()
    for r in range(args.replications):
        draw = {n: prior[n][r] for n in pb.PARAMETER_NAMES}
        y = simulate(jax.random.fold_in(k_sim, r), draw)["voltage_v"]
        kw = {"data": data, "fixed": fixed, "voltage_v": y}
        for f, (model, median, vg) in fits.items():
            points = np.concatenate([np.asarray(median)[None], nuts.prior_draws_flat(
                model, kw, jax.random.fold_in(k_fit, r), args.starts - 1)])  # fmt: skip
            found = nuts.laplace_from(lambda x, y=y, vg=vg: vg(x, y), points, k_fit, 1)
            if found is None:
                print(f, r, "no Laplace approximation", flush=True)
                continue
            cov, _, x, _ = found
            sd = np.sqrt(np.diag(cov))
            z = {}
            for n in names:
                i = keys.index(f"{n}_z")
                log_mode = math.log(centre[n]) + pb.LOG_SCALES[n] * x[i]
                z[n] = (math.log(float(draw[n])) - log_mode) / (pb.LOG_SCALES[n] * sd[i])
            results[f].append(z)
            if args.out:
                with args.out.open("a") as fh:
                    fh.write(json.dumps({"filter": f, "replication": r, **z,
                                         **{f"true_{n}": float(draw[n]) for n in names}}) + "\n")  # fmt: skip
            print(f, r, {n: round(v, 2) for n, v in z.items()},
                  f"{time.perf_counter() - start:.0f} s", flush=True)  # fmt: skip
    pb.block_voltage = ekf_voltage
    print("\n| filter | parameter | mean z | sd z | se of mean | beyond +-1.645 |")
    print("|---|---|---|---|---|---|")
    for f, rows in results.items():
        for n in names:
            z = np.array([row[n] for row in rows])
            print(f"| {f} | {n} | {z.mean():+.2f} | {z.std(ddof=1):.2f} | "
                  f"{z.std(ddof=1) / math.sqrt(z.size):.2f} | {np.mean(np.abs(z) > 1.645):.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
