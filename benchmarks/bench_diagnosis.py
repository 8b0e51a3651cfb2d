"""Fault-assessment campaign: wall time and replications per second.

Work: the default campaign of ``uavuq assess faults`` (no ``--config``; the defaults of
``diagnosis.Campaign``): 500 healthy calibration and 800 healthy test runs, 5 faults x 3
magnitudes x 2 onsets x 20 replications, 61 signature and 242 uncertainty-budget runs; each run
120 s of unmonitored hover and 30 s monitored, "dq" mode, Kvaerno5 at rtol = atol = 1e-6,
vmapped in chunks of 32.
Posteriors: synthetic ones around the physics defaults (a posterior's spread, not its centre,
sets the cost), so the script runs without the fits. Reported: the whole campaign (compilation
included), its simulation part, one compiled chunk of healthy runs, and one chunk that mixes
healthy and faulted runs lane by lane, as chunks did before ``simulate`` grouped them; then
the detection table.

    .venv/bin/python benchmarks/bench_diagnosis.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import arviz as az
import jax
import numpy as np
from _common import best_of, machine, table

import uavuq_bayes  # noqa: F401  (float64)
from uavuq_bayes.health import diagnosis as dg
from uavuq_bayes.health import faults
from uavuq_bayes.health.diagnosis import replications
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.uncertainty import propagation


def synthetic_posteriors(folder: Path) -> list[Path]:
    rng = np.random.default_rng(0)

    def draws(median, sigma):
        return median * np.exp(sigma * rng.standard_normal((4, 250)))

    cell, motor = bat.BatteryParams(), mot.MotorParams()
    battery = {"q_mobile": draws(cell.q_mobile, 0.01), "R_o": draws(cell.R_o, 0.02),
               "sigma_v": draws(0.01, 0.05)}  # fmt: skip
    motor_draws = {n: draws(getattr(motor, n), 0.01) for n in dg.MOTOR_PARAMETERS}
    motor_draws |= {"sigma_omega": draws(1.0, 0.05), "sigma_current": draws(0.05, 0.05)}
    paths = [folder / "battery.nc", folder / "motor.nc"]
    az.from_dict(posterior=battery).to_netcdf(paths[0])
    az.from_dict(posterior=motor_draws).to_netcdf(paths[1])
    return paths


def main() -> None:
    campaign = dg.load_campaign(None)
    with tempfile.TemporaryDirectory() as tmp:
        model = dg.read_posteriors(synthetic_posteriors(Path(tmp)))
    wall0, cpu0 = time.perf_counter(), time.process_time()
    result = dg.run_campaign(campaign, model, seed=0)
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    s = result["summary"]
    reps = dg.sample_replications(
        model, campaign, jax.random.PRNGKey(1), [faults.healthy()] * campaign.chunk_size
    )
    chunk = best_of(lambda: dg.simulate(campaign, reps), repeat=2)
    # The same chunk with every other run faulted, simulated as one vmapped batch (bypassing
    # simulate()'s grouping): what a mixed chunk costs.
    mixed_faults = [faults.healthy() if i % 2 else campaign.faults[0].fault(0.1, 8.0)
                    for i in range(campaign.chunk_size)]  # fmt: skip
    mixed = dg.sample_replications(model, campaign, jax.random.PRNGKey(1), mixed_faults)
    rows = jax.tree.map(np.asarray, (mixed, np.full(campaign.chunk_size, campaign.solver.rtol)))
    fn = replications._run_fn(replications._simulation_settings(campaign))
    propagation.propagate(fn, rows, chunk_size=campaign.chunk_size)
    mixed_chunk = best_of(lambda: propagation.propagate(fn, rows, chunk_size=campaign.chunk_size),
                          repeat=2)  # fmt: skip
    far = s["false_alarm_rate"]
    print(f"Diagnosis campaign ({machine()}, jax {jax.__version__})\n")
    print(table(
        ["what", "replications", "wall (s)", "CPU (s)", "replications / s (wall)"],
        [
            ["whole default campaign", s["replications_simulated"], f"{wall:.0f}", f"{cpu:.0f}",
             f"{s['replications_simulated'] / wall:.1f}"],
            ["its simulation (incl. compile)", s["replications_simulated"],
             f"{s['simulation_s']:.0f}", "", f"{s['replications_per_s']:.1f}"],
            ["one compiled chunk (healthy)", campaign.chunk_size, f"{chunk:.2f}", "",
             f"{campaign.chunk_size / chunk:.0f}"],
            ["one chunk mixing healthy and faulted lanes", campaign.chunk_size,
             f"{mixed_chunk:.2f}", "", f"{campaign.chunk_size / mixed_chunk:.0f}"],
        ],
    ))  # fmt: skip
    d = result["detection"]
    print("\n" + table(
        ["fault", "magnitude", "replications", "detected", "false alarm before onset",
         "delay mean (s)", "delay p95 (s)", "isolation accuracy"],
        [[r.fault, r.magnitude, r.replications,
          "" if r.fault == "none" else f"{1 - r.missed_detection_rate:.3f}",
          f"{r.false_alarm_rate:.4f}", f"{r.detection_delay_mean_s:.2f}",
          f"{r.detection_delay_p95_s:.2f}", f"{r.isolation_accuracy:.3f}"]
         for r in d.itertuples()],
    ).replace("| nan ", "| - "))  # fmt: skip
    print(f"\nhealthy false-alarm rate {far['measured_on_test']:.4f} "
          f"(95 % CI {far['ci95'][0]:.4f}-{far['ci95'][1]:.4f}, target {far['target_per_run']})")  # fmt: skip


if __name__ == "__main__":
    main()
