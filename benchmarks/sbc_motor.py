"""Simulation-based calibration of the motor model and its NUTS fit, on a reduced problem.

The reduced problem is the motor model of ``uavuq fit motor`` (its registry priors, the dq
spin-up likelihood over every test, its settle and hold-out masks and its NUTS settings,
Laplace start included) on the design of the shipped spin-up tests of motor "a" (four duty
levels at 11.1 V, 0.5 s at 1 kHz, speed and current), reduced to one chain per fit and fewer
draws: each replication draws B, J, R_s, L_M, k_e, sigma_omega, current_offset and
sigma_current from the prior, speeds and currents from the model, fits them by one NUTS chain
and ranks the truth among 99 of its draws. Prints the rank-uniformity tests (chi-square on
10 bins, KS) as a markdown table and writes the ranks to ``--out``.

    python benchmarks/sbc_motor.py [--replications 100] [--warmup 400] [--draws 800]
        [--data data/motor_spinup_a_*.csv] [--seed 0] [--out runs/sbc_motor.csv (replaced)]
"""

from __future__ import annotations

import argparse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replications", type=int, default=100)
    parser.add_argument("--warmup", type=int, default=400)
    parser.add_argument("--draws", type=int, default=800)
    parser.add_argument("--data", type=Path, nargs="+",
                        default=sorted((ROOT / "data").glob("motor_spinup_a_*.csv")))  # fmt: skip
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=10, help="fits vectorised together")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "sbc_motor.csv")
    args = parser.parse_args()

    from _common import report_sbc

    from uavuq_bayes.inference import sbc
    from uavuq_bayes.probabilistic import motor

    problem = motor.calibration_problem(args.data)
    observed = [name for name, value in problem.observed.items() if value is not None]
    result = sbc.run(problem.model, problem.data, observed, problem.var_names,
                     replications=args.replications, warmup=args.warmup, draws=args.draws,
                     seed=args.seed, nuts_options=problem.nuts_options, batch=args.batch,
                     log=print)  # fmt: skip
    report_sbc(result, args.out, ", ".join(p.name for p in args.data), args.warmup, args.draws)


if __name__ == "__main__":
    main()
