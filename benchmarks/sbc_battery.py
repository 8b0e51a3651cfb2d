"""Simulation-based calibration of the battery model and its NUTS fit, on a reduced problem.

The reduced problem is the battery model of ``uavuq fit battery`` (its priors, NUTS
coordinates, block-mean Kalman likelihood and NUTS settings) on the current profile of one
shipped discharge (``battery_cc_2a.csv`` by default): each replication draws q_mobile, R_o,
sigma_v, sigma_q_sp and sigma_q_bp from the prior, block voltages from the model, fits them
by one NUTS chain and ranks the truth among 99 of its draws. Prints the rank-uniformity tests
(chi-square on 10 bins, KS) as a markdown table and writes the ranks to ``--out``.

    python benchmarks/sbc_battery.py [--replications 200] [--warmup 500] [--draws 1000]
        [--data data/battery_cc_2a.csv] [--seed 0] [--out runs/sbc_battery.csv (replaced)]
"""

from __future__ import annotations

import argparse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replications", type=int, default=200)
    parser.add_argument("--warmup", type=int, default=500)
    parser.add_argument("--draws", type=int, default=1000)
    parser.add_argument("--data", type=Path, default=ROOT / "data" / "battery_cc_2a.csv")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=10, help="fits vectorised together")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "sbc_battery.csv")
    args = parser.parse_args()

    import numpy as np
    from _common import machine, table

    from uavuq_bayes import io
    from uavuq_bayes.inference import sbc
    from uavuq_bayes.probabilistic import battery

    problem = battery.calibration_problem([args.data])
    result = sbc.run(problem.model, problem.data, "voltage_v", battery.PARAMETER_NAMES,
                     replications=args.replications, warmup=args.warmup, draws=args.draws,
                     seed=args.seed, nuts_options=problem.nuts_options, batch=args.batch,
                     log=print)  # fmt: skip
    tests = result.uniformity()
    frame = result.ranks.add_suffix("_rank").join(result.truth).join(result.ess.add_suffix("_ess"))
    frame["divergences"] = result.divergences
    io.atomic_write(args.out, lambda tmp: frame.to_csv(tmp, index=False), force=True)
    print(f"\n{machine()}; {args.data.name}; {args.replications} replications x 1 chain x "
          f"({args.warmup} warm-up + {args.draws} draws), ranks among {result.n_ranks} draws; "
          f"{result.wall_s:.0f} s ({result.wall_s / args.replications:.2f} s per replication)")  # fmt: skip
    print(f"min bulk ESS of a fit: {result.ess.min().min():.0f}; fits with divergences: "
          f"{int(np.sum(result.divergences > 0))}\n")  # fmt: skip
    print(table(["parameter", "chi2 (df 9)", "p", "KS D", "p", "histogram (10 bins)"],
                [[r.parameter, f"{r.chi2:.1f}", f"{r.chi2_p:.3f}", f"{r.ks:.3f}", f"{r.ks_p:.3f}",
                  r.histogram] for r in tests.itertuples()]))  # fmt: skip


if __name__ == "__main__":
    main()
