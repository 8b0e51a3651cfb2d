"""Benchmark: wall time of the NUTS calibrations (compilation included) and bulk ESS per second.

Runs what ``uavuq fit battery|motor`` runs — 4 chains x (1000 warm-up + 1000 draws) by
default, chains in parallel on the host's cores — on the shipped data, and prints a markdown
table. Targets on the 2-core machine: battery <= 60 s, motor <= 180 s.

    python benchmarks/bench_fit.py [--chains 4] [--warmup 1000] [--draws 1000] [battery motor]
    python benchmarks/bench_fit.py motor-b     # the second shipped motor (recovery only)
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data"
FITS = {  # name: (what `uavuq fit` calibrates, its data files, its parameter file)
    "battery": ("battery", ["battery_cc_2a.csv", "battery_cc_4a.csv", "battery_step.csv"],
                DATA / "battery_params.yaml"),
    "motor": ("motor", "motor_spinup_a_*.csv", None),  # the timed fit: motor "a"
    "motor-b": ("motor", "motor_spinup_b_*.csv", None),  # the second shipped motor, for recovery
}  # fmt: skip


def manifest_truth(paths: list[Path]) -> dict[str, float]:
    """The generator's true values (data/MANIFEST.yaml) where every file's entry agrees: the
    benchmark compares with them, the fit never reads them."""
    from uavuq_bayes import datasets

    truths = []
    for path in paths:
        entry = datasets.manifest_entry(path) or {}
        truths.append({**entry.get("true_parameters", {}), **entry.get("process_noise", {}),
                       **entry.get("measurement_noise", {})})  # fmt: skip
    if not truths or any(t != truths[0] for t in truths):
        return {}
    return {k: float(v) for k, v in truths[0].items() if isinstance(v, (int, float))}


def data_files(component: str) -> list[Path]:
    names = FITS[component][1]
    if isinstance(names, str):
        return sorted(DATA.glob(names))
    return [DATA / n for n in names if (DATA / n).exists()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # No list default: argparse checks a nargs="*" default against the choices as one value.
    parser.add_argument("components", nargs="*", choices=list(FITS))
    parser.add_argument("--chains", type=int, default=4)
    parser.add_argument("--warmup", type=int, default=1000)
    parser.add_argument("--draws", type=int, default=1000)
    args = parser.parse_args()

    from uavuq_bayes import parallel

    parallel.use_host_devices(args.chains)  # before JAX's first computation

    import arviz as az
    import numpy as np

    from uavuq_bayes.inference.calibrate import calibrate
    from uavuq_bayes.report.calibration import parameter_names

    rows, recovery, held_out = [], [], []
    for component in args.components or ["battery", "motor"]:
        paths = data_files(component)
        if not paths:
            rows.append(f"| {component} | no data in data/ | | | | |")
            continue
        with tempfile.TemporaryDirectory() as tmp:
            start = time.perf_counter()
            idata, gate = calibrate(
                FITS[component][0], paths, Path(tmp) / "post.nc", params=FITS[component][2],
                chains=args.chains, warmup=args.warmup, draws=args.draws,
            )  # fmt: skip
            wall = time.perf_counter() - start
        names = parameter_names(idata)
        truth = manifest_truth(paths)
        for name in names:
            if name in truth:
                lo, hi = np.quantile(idata.posterior[name].values, [0.05, 0.95])
                inside = "yes" if lo <= truth[name] <= hi else "**no**"
                recovery.append(
                    f"| {component} | {name} | {truth[name]:.6g} | [{lo:.6g}, {hi:.6g}] | {inside} |"
                )
        if "predictions" in idata.groups():  # the motor design: every 5th settled sample
            for name, draws in idata.predictions.data_vars.items():
                lo, hi = np.quantile(draws.values, [0.05, 0.95], axis=(0, 1))
                y = idata.predictions_constant_data[name].values
                inside = (y >= lo) & (y <= hi)
                held_out.append(f"| {component} | {name} | {y.size} | {inside.mean():.1%} |")
        ess = az.ess(idata, var_names=names, method="bulk")
        ess_min = float(np.min([float(ess[n]) for n in names]))
        rows.append(
            f"| {component} | {args.chains} x ({args.warmup} + {args.draws}) | {wall:.1f} | "
            f"{ess_min:.0f} | {ess_min / wall:.1f} | {gate.message()} |"
        )
    print("| fit | chains x (warm-up + draws) | wall s (compile incl.) | min bulk ESS | "
          "min bulk ESS / s | gate |")  # fmt: skip
    print("| --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))
    print("\n| fit | parameter | true (data/MANIFEST.yaml) | 90 % credible interval | inside |")
    print("| --- | --- | --- | --- | --- |")
    print("\n".join(recovery))
    if held_out:
        print("\n| fit | observed | held-out points | inside the 90 % posterior-predictive band |")
        print("| --- | --- | --- | --- |")
        print("\n".join(held_out))


if __name__ == "__main__":
    main()
