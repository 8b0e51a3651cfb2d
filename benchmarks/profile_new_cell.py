"""Where a new-cell fit's time goes: wall and CPU time (this process, all threads) and the load
average at every phase change of ``uavuq fit battery`` on a shipped PyBaMM cell's bench tests
(starting-point search, compilation, warm-up, sampling, predictive checks), then the gate and
the sampler's statistics (leapfrog steps per draw, tree depths, final step sizes).

    PYTHONPATH=src .venv/bin/python benchmarks/profile_new_cell.py marquis2019 --warmup 1000 \
        --draws 1000 --out /tmp/marquis2019.nc
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data"


def cpu_s() -> float:
    t = os.times()
    return t.user + t.system


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("cell", choices=["marquis2019", "ecker2015"])
    ap.add_argument("--warmup", type=int, default=1000)
    ap.add_argument("--draws", type=int, default=1000)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()

    from uavuq_bayes import parallel

    parallel.use_host_devices(4)
    from uavuq_bayes.inference.calibrate import calibrate

    paths = [DATA / f"pybamm_{args.cell}_{k}.csv" for k in ("ocv", "cc_1c", "pulses")]
    wall0, cpu0 = time.perf_counter(), cpu_s()
    last = [None]

    def progress(phase: str, done: int, total: int) -> None:
        if phase != last[0] or done == total:
            print(f"{phase:>22} {done:5d}/{total:<5d} wall {time.perf_counter() - wall0:7.1f} s  "
                  f"cpu {cpu_s() - cpu0:7.1f} s  load {os.getloadavg()[0]:.1f}", flush=True)  # fmt: skip
            last[0] = phase

    idata, gate = calibrate("battery", paths, args.out, warmup=args.warmup, draws=args.draws,
                            force=True, progress=progress)  # fmt: skip
    print(f"total: wall {time.perf_counter() - wall0:.1f} s, cpu {cpu_s() - cpu0:.1f} s, "
          f"load average {os.getloadavg()}")  # fmt: skip
    print(gate.message())
    stats = idata.sample_stats
    print(f"leapfrog steps per draw {float(stats.n_steps.mean()):.2f}; tree depths "
          f"{np.bincount(stats.tree_depth.values.ravel()).tolist()}; final step sizes "
          f"{np.round(stats.step_size.values[:, -1], 3).tolist()}; divergences "
          f"{int(stats.diverging.sum())}")  # fmt: skip


if __name__ == "__main__":
    main()
