"""Shared helpers of the benchmark scripts: wall-clock timing and markdown tables."""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from pathlib import Path


def best_of(fn: Callable[[], object], repeat: int = 3) -> float:
    """Best wall time (s) of ``repeat`` calls of ``fn``; call it once before to compile."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def machine() -> str:
    import os

    return f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}"


def table(header: list[str], rows: list[list[object]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def report_sbc(result, out, data: str, warmup: int, draws: int) -> None:
    """Write an SBC run's per-fit ranks to ``out`` (replaced) and its ECDF-difference plots to
    ``out`` with ``.png``; print its uniformity table and the tests' power at its size."""
    import numpy as np

    from uavuq_bayes import io
    from uavuq_bayes.inference import sbc

    frame = result.per_replication()
    io.atomic_write(out, lambda tmp: frame.to_csv(tmp, index=False), force=True)
    plot = Path(out).with_suffix(".png")
    sbc.plot_ecdf(result, plot, title=f"SBC ranks, {len(frame)} fits; {data}")
    n, p = len(frame), result.ranks.shape[1]
    print(f"\n{machine()}; {data}; {n} replications x 1 chain x ({warmup} warm-up + {draws} "
          f"draws), ranks among {result.n_ranks} draws; {result.wall_s:.0f} s "
          f"({result.wall_s / n:.2f} s per replication); ranks {out}, plots {plot}")  # fmt: skip
    print(f"min bulk ESS of a fit: {result.ess.min().min():.0f}; fits with divergences: "
          f"{int(np.sum(result.divergences > 0))}\n")  # fmt: skip
    level = sbc.ALPHA / p
    print(table(["parameter", "chi2 (df 9)", "p", "KS D", "p", f"ECDF in {1 - level:.3f} band",
                 "histogram (10 bins)"],
                [[r.parameter, f"{r.chi2:.1f}", f"{r.chi2_p:.3f}", f"{r.ks:.3f}", f"{r.ks_p:.3f}",
                  "yes" if r.ecdf_inside else "**no**", r.histogram]
                 for r in result.uniformity().itertuples()]))  # fmt: skip
    for ratio in (0.8, 0.9):
        power = sbc.power(n, result.n_ranks, p, sd_ratio=ratio, trials=1000)
        print(
            f"\npower at this size against a posterior sd x {ratio} (one parameter, each test "
            f"at {level:.3g}): " + ", ".join(f"{k} {v:.2f}" for k, v in power.items())
        )
