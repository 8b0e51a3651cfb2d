"""Simulation-based calibration of the motor model and its NUTS fit, on a reduced problem.

The reduced problem is the motor model of ``uavuq fit motor`` (its registry priors, the dq
spin-up likelihood over every test, its settle and hold-out masks and its NUTS settings,
Laplace start included) on the design of the shipped spin-up tests of motor "a" (four duty
levels at 11.1 V, 0.5 s at 1 kHz, speed and current), reduced to one chain per fit and fewer
draws: each replication draws B, J, R_s, L_M, k_e, sigma_omega, current_offset and
sigma_current from the prior, speeds and currents from the model, fits them by one NUTS chain
and ranks the truth among 99 of its draws. ``--data-from truth`` makes the data by the true
generator of the shipped files, the switching-level powertrain
(``physics.powertrain.simulate_powertrain(mode="switching")`` as ``datagen/motor.py`` makes
them: square-wave ESC, trapezoidal back-EMF, means over each sample period) with the drawn
motor, its current offset and sensor noise; ``--data-from model`` (the default) by the fit's
own dq model. Prints the rank-uniformity tests (chi-square on 10 bins, KS, ECDF inside
ArviZ's simultaneous band, Bonferroni over the parameters) and their power at this size,
writes the ranks to ``--out`` and the ECDF-difference plots beside it.

    python benchmarks/sbc_motor.py [--replications 100] [--warmup 400] [--draws 800]
        [--data-from model|truth] [--data data/motor_spinup_a_*.csv] [--seed 0]
        [--out runs/sbc_motor.csv (replaced)]
"""

from __future__ import annotations

import argparse
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def switching_simulator(frames):
    """``simulate(key, draw)``: speeds and supply currents of the switching powertrain for
    a prior draw of the motor model, at the duties, supply and sampling of ``frames`` (the
    spin-up set of ``datagen.motor.SETS`` whose design they share)."""
    import dataclasses

    import jax
    import numpy as np

    from uavuq_bayes.datagen import motor as dm
    from uavuq_bayes.physics.motor import MotorParams

    duties = [float(f["duty"].iloc[0]) for f in frames]
    supply = float(frames[0]["supply_voltage_v"].iloc[0])
    period = float(frames[0]["time_s"].iloc[1] - frames[0]["time_s"].iloc[0])
    n = len(frames[0])
    spec = next(s for s in dm.SETS if abs(s.supply_voltage - supply) < 1e-9)
    spec = dataclasses.replace(spec, duration_s=(n - 1) * period, sample_period_s=period)

    def simulate(key, draw):
        motor = MotorParams(**{k: draw[k] for k in ("B", "J", "R_s", "L_M", "k_e")})
        cell = dataclasses.replace(spec, motor=motor)
        k_w, k_i = jax.random.split(key)
        rng_w = np.random.default_rng(np.asarray(jax.random.key_data(k_w))[-1])
        rng_i = np.random.default_rng(np.asarray(jax.random.key_data(k_i))[-1])
        speeds, currents = [], []
        for duty in duties:
            speed, current = dm.noise_free_means(cell, duty)
            speeds.append(speed + draw["sigma_omega"] * rng_w.standard_normal(speed.size))
            currents.append(current + draw.get("current_offset", 0.0)
                            + draw.get("sigma_current", 0.0) * rng_i.standard_normal(n))  # fmt: skip
        return {"speed_rad_s": np.stack(speeds), "current_a": np.stack(currents)}

    return simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replications", type=int, default=100)
    parser.add_argument("--warmup", type=int, default=400)
    parser.add_argument("--draws", type=int, default=800)
    parser.add_argument("--data", type=Path, nargs="+",
                        default=sorted((ROOT / "data").glob("motor_spinup_a_*.csv")))  # fmt: skip
    parser.add_argument("--data-from", choices=("truth", "model"), default="model")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--batch", type=int, default=10, help="fits vectorised together")
    parser.add_argument("--out", type=Path, default=ROOT / "runs" / "sbc_motor.csv")
    args = parser.parse_args()

    from _common import report_sbc

    from uavuq_bayes import datasets
    from uavuq_bayes.inference import problems, sbc

    problem = problems.motor(args.data)
    observed = [name for name, value in problem.observed.items() if value is not None]
    simulate = None
    if args.data_from == "truth":
        simulate = switching_simulator([datasets.load_motor(p) for p in args.data])
    result = sbc.run(problem.model, problem.data, observed, problem.var_names,
                     replications=args.replications, warmup=args.warmup, draws=args.draws,
                     seed=args.seed, sampler=problem.sampler, simulator=simulate,
                     batch=args.batch, log=print,
                     checkpoint=lambda partial: partial.per_replication().to_csv(
                         args.out.with_suffix(".partial.csv"), index=False))  # fmt: skip
    source = "the switching powertrain" if simulate else "the dq model"
    report_sbc(result, args.out, ", ".join(p.name for p in args.data) + f", data from {source}",
               args.warmup, args.draws)  # fmt: skip


if __name__ == "__main__":
    main()
