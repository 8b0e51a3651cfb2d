"""Shared helpers of the benchmark scripts: wall-clock timing and markdown tables."""

from __future__ import annotations

import platform
import time
from collections.abc import Callable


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
    """Write an SBC run's per-fit ranks to ``out`` (replaced) and print its uniformity table."""
    import numpy as np

    from uavuq_bayes import io

    frame = result.per_replication()
    io.atomic_write(out, lambda tmp: frame.to_csv(tmp, index=False), force=True)
    n = len(frame)
    print(f"\n{machine()}; {data}; {n} replications x 1 chain x ({warmup} warm-up + {draws} "
          f"draws), ranks among {result.n_ranks} draws; {result.wall_s:.0f} s "
          f"({result.wall_s / n:.2f} s per replication)")  # fmt: skip
    print(f"min bulk ESS of a fit: {result.ess.min().min():.0f}; fits with divergences: "
          f"{int(np.sum(result.divergences > 0))}\n")  # fmt: skip
    print(table(["parameter", "chi2 (df 9)", "p", "KS D", "p", "histogram (10 bins)"],
                [[r.parameter, f"{r.chi2:.1f}", f"{r.chi2_p:.3f}", f"{r.ks:.3f}", f"{r.ks_p:.3f}",
                  r.histogram] for r in result.uniformity().itertuples()]))  # fmt: skip
