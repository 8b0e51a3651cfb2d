"""The joint powertrain fit (``uavuq fit powertrain``): cost of its likelihood, wall and CPU
time of the fit with the load average, the gate, and recovery of the motor, propeller and
noise parameters (90 % intervals) against the generator's truth on the shipped stand data.

    .venv/bin/python benchmarks/bench_fit_powertrain.py likelihood      # cost of one gradient
    .venv/bin/python benchmarks/bench_fit_powertrain.py fit [--chains 4 --draws 1000] [--out F]

Nothing is written into the repository unless ``--out`` names a file. The truth comes from
``data/MANIFEST.yaml`` here only (the fit never reads it). Not done yet: the recovery on stand
data generated with parameters the fit has not seen (benchmarks/RESULTS.md says why).
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

DATA = Path(__file__).resolve().parents[1] / "data"
FILES = [DATA / "powertrain_stand_steps.csv", DATA / "powertrain_stand_discharge.csv"]
PARAMS = DATA / "battery_params.yaml"


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def likelihood() -> None:
    import jax
    from jax.flatten_util import ravel_pytree
    from numpyro.infer import init_to_median
    from numpyro.infer.util import initialize_model

    from uavuq_bayes.inference import problems

    spec = problems.powertrain(FILES, PARAMS)
    kwargs = {**spec.data, **spec.observed}
    t0 = time.perf_counter()
    info = initialize_model(jax.random.PRNGKey(0), spec.model, model_kwargs=kwargs,
                            init_strategy=init_to_median(num_samples=15), validate_grad=False)  # fmt: skip
    x, unravel = ravel_pytree(info.param_info.z)
    print(f"model initialisation {time.perf_counter() - t0:.1f} s, {x.size} coordinates")
    for mode, make in (("forward", jax.jacfwd), ("reverse", jax.grad)):
        g = jax.jit(make(lambda z: info.potential_fn(unravel(z))))
        t0 = time.perf_counter()
        g(x).block_until_ready()
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        for _ in range(5):
            g(x).block_until_ready()
        print(f"{mode}-mode gradient: {first:.1f} s compile and first call, "
              f"{(time.perf_counter() - t0) / 5:.3f} s per call")  # fmt: skip


def truth() -> dict:
    entry = yaml.safe_load((DATA / "MANIFEST.yaml").read_text())["files"][FILES[0].name]
    t = entry["true_parameters"]
    noise = entry["measurement_noise"]
    return {
        "q_mobile": t["battery"]["q_mobile"], "R_o": t["battery"]["R_o"],
        **{k: t["motor"][k] for k in ("B", "J_rotor", "R_s", "L_M", "k_e")},
        "c_t": t["propeller"]["c_t"], "c_q": t["propeller"]["c_q"],
        **{k: noise[k] for k in ("sigma_v", "sigma_i", "sigma_omega", "sigma_thrust")},
    }  # fmt: skip


def fit(chains: int, warmup: int, draws: int, seed: int, out: str | None) -> None:
    from uavuq_bayes import parallel

    parallel.use_host_devices(chains)
    from uavuq_bayes.inference.calibrate import calibrate

    load0 = os.getloadavg()
    cpu0, t0 = _cpu(), time.perf_counter()

    def progress(phase: str, done: int, total: int) -> None:
        print(f"  {time.perf_counter() - t0:7.1f} s  {phase} {done}/{total}  "
              f"(load {os.getloadavg()[0]:.1f})", flush=True)  # fmt: skip

    with tempfile.TemporaryDirectory() as tmp:
        target = out or str(Path(tmp) / "pt.nc")
        idata, gate = calibrate("powertrain", FILES, target, params=PARAMS, chains=chains,
                                warmup=warmup, draws=draws, seed=seed, force=out is None,
                                progress=progress)  # fmt: skip
    wall, cpu = time.perf_counter() - t0, _cpu() - cpu0
    stats = idata.sample_stats
    print(f"draws: {float(stats.n_steps.mean()):.1f} leapfrog steps per draw, tree depth "
          f"{float(stats.tree_depth.mean()):.2f} on average, "
          f"{int(stats.diverging.sum())} divergences")  # fmt: skip
    print(f"fit: {chains} chains x ({warmup} + {draws}): wall {wall:.1f} s, CPU {cpu:.1f} s, "
          f"load average {load0[0]:.1f} at the start, {os.getloadavg()[0]:.1f} at the end; "
          f"{gate.message()}")  # fmt: skip
    print("| parameter | true | 90 % interval | inside |\n|---|---|---|---|")
    for name, value in truth().items():
        lo, hi = np.quantile(idata.posterior[name].values.ravel(), [0.05, 0.95])
        print(f"| {name} | {value:.6g} | [{lo:.6g}, {hi:.6g}] | "
              f"{'yes' if lo <= value <= hi else '**no**'} |")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("likelihood", "fit"))
    parser.add_argument("--chains", type=int, default=4)
    parser.add_argument("--warmup", type=int, default=1000)
    parser.add_argument("--draws", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="keep the posterior here (NetCDF)")
    args = parser.parse_args()
    if args.what == "likelihood":
        likelihood()
    else:
        fit(args.chains, args.warmup, args.draws, args.seed, args.out)


if __name__ == "__main__":
    main()
