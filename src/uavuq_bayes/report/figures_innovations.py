"""The innovation check of a new cell's fit (:mod:`uavuq_bayes.inference.innovations`), for
the calibration notebook: a table of its statistics against their bounds, and one row of
panels per test (the standardised innovations along the test, their autocorrelations, their
histogram against the standard normal).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import xarray as xr

from uavuq_bayes.inference.innovations import STATISTICS, InnovationCheck, autocorrelation
from uavuq_bayes.report import format as fmt

WIDTH = 10.0  # in, the report's width (as report.calibration)


def innovation_table(result: InnovationCheck) -> pd.DataFrame:
    """Per test: each statistic's median over the draws, its 5-95 % range and its bound;
    a failed bound marked."""
    out = pd.DataFrame(index=result.table.index)
    out["blocks"] = result.table["blocks"].map(str)
    for name in STATISTICS:
        t = result.table
        limit = "1 ± " if name == "variance" else ("≤ " if name == "Ljung-Box Q" else "|·| ≤ ")
        out[name] = [
            f"{fmt.number(m)} [{fmt.number(lo)}, {fmt.number(hi)}]" + ("" if ok else " FAILS")
            for m, lo, hi, ok in zip(t[name], t[f"{name} q05"], t[f"{name} q95"], t[f"{name} ok"],
                                     strict=True)
        ]  # fmt: skip
        out[f"{name} bound"] = [limit + fmt.number(b) for b in t[f"{name} bound"]]
    return out


def plot_innovations(z: xr.DataArray, result: InnovationCheck):
    """One row per test: the innovations along the test (the draws' median, their 5-95 %
    band, the +-2 lines of N(0, 1)); their autocorrelations at lags 1 to ``lags`` with the
    white-noise bound; their histogram (every draw) against the N(0, 1) density."""
    tests = list(result.table.index)
    labels = np.asarray(z["experiment"]).astype(str)
    lags = result.bounds.lags
    fig, axes = plt.subplots(len(tests), 3, figsize=(WIDTH, 2.6 * len(tests) + 0.6),
                             squeeze=False, width_ratios=(3, 1.4, 1.4),
                             layout="constrained")  # fmt: skip
    grid = np.linspace(-4.5, 4.5, 181)
    for row, test in zip(axes, tests, strict=True):
        values = np.asarray(z.values[:, labels == test])
        t = np.asarray(z["time_s"])[labels == test] if "time_s" in z.coords else None
        x = t if t is not None else np.arange(values.shape[1])
        lo, mid, hi = np.quantile(values, [0.05, 0.5, 0.95], axis=0)
        ax = row[0]
        ax.fill_between(x, lo, hi, color="C0", alpha=0.3, lw=0, label="5-95 % over draws")
        ax.plot(x, mid, ".", color="C0", ms=2, label="median over draws")
        for level in (-2.0, 2.0):
            ax.axhline(level, color="0.5", ls="--", lw=0.8)
        ax.axhline(0.0, color="0.3", lw=0.6)
        verdict = (
            "passes" if result.table.loc[test, [f"{s} ok" for s in STATISTICS]].all() else "FAILS"
        )
        ax.set_title(f"{test}: {verdict} the white-noise check", fontsize=9)
        ax.set_xlabel("time (s)" if t is not None else "block", fontsize=8)
        ax.set_ylabel("standardised innovation", fontsize=8)
        ax.tick_params(labelsize=7)

        ax = row[1]
        r = autocorrelation(values, lags)
        k = np.arange(1, lags + 1)
        r_lo, r_mid, r_hi = np.quantile(r, [0.05, 0.5, 0.95], axis=0)
        ax.vlines(k, r_lo, r_hi, color="C0", lw=2, alpha=0.5)
        ax.plot(k, r_mid, "o", color="C0", ms=3)
        bound = result.table.loc[test, "lag-1 autocorrelation bound"]
        ax.axhspan(-bound, bound, color="0.85", lw=0, label="white-noise bound")
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.set_xlabel("lag (blocks)", fontsize=8)
        ax.set_ylabel("autocorrelation", fontsize=8)
        ax.tick_params(labelsize=7)

        ax = row[2]
        ax.hist(np.clip(values.ravel(), grid[0], grid[-1]), bins=40, range=(grid[0], grid[-1]),
                density=True, color="C0", alpha=0.6, label="innovations")  # fmt: skip
        ax.plot(grid, np.exp(-0.5 * grid**2) / np.sqrt(2 * np.pi), color="k", lw=1,
                label="N(0, 1)")  # fmt: skip
        ax.set_xlabel("standardised innovation", fontsize=8)
        ax.set_yticks([])
        ax.tick_params(labelsize=7)
    handles, names = [], []
    for ax in axes[0]:
        h, n = ax.get_legend_handles_labels()
        handles += h
        names += n
    fig.legend(handles, names, loc="outside lower center", ncols=5, fontsize=8, frameon=False)
    fig.suptitle("standardised one-step-ahead innovations of the filter", fontsize=11)
    return fig
