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

    from _common import report_sbc

    from uavuq_bayes.inference import sbc
    from uavuq_bayes.probabilistic import battery

    problem = battery.calibration_problem([args.data])
    result = sbc.run(problem.model, problem.data, "voltage_v", battery.PARAMETER_NAMES,
                     replications=args.replications, warmup=args.warmup, draws=args.draws,
                     seed=args.seed, nuts_options=problem.nuts_options, batch=args.batch,
                     log=print)  # fmt: skip
    report_sbc(result, args.out, args.data.name, args.warmup, args.draws)


if __name__ == "__main__":
    main()
