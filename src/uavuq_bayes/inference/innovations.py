"""Standardised one-step-ahead innovations of a new cell's fit: a posterior predictive check
that can fail.

The dynamic stage's likelihood (:mod:`uavuq_bayes.probabilistic.new_cell`) is a scalar Kalman
filter over each test's block means; where the model made the data, its innovations divided
by their predictive sd are independent ``N(0, 1)`` at the true parameters. Misfit the OU
discrepancy cannot take up (a wrong OCV, a discrepancy too small or too smooth) shows as a
mean off zero, a variance off one or correlation from block to block. :func:`innovations`
runs the filter again from a saved posterior (its ``constant_data``: the dynamic tests' 1 Hz
time and current; ``observed_data``: the block means; the fit's ``fixed_parameters``) at
posterior draws; :func:`check` compares them with white ``N(0, 1)`` noise.
"""

from __future__ import annotations

import dataclasses
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import xarray as xr
from scipy import stats

from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import new_cell as nc

STATISTICS = ("mean", "variance", "lag-1 autocorrelation", "Ljung-Box Q")


@dataclasses.dataclass(frozen=True)
class WhiteNoise:
    """Bounds of :func:`check`: under white ``N(0, 1)`` innovations of ``n`` blocks, each
    statistic of each test leaves its bound with probability ``alpha / (4 tests)``
    (Bonferroni: the family of all tests and statistics has false-alarm rate ``alpha`` or
    less). With ``z`` the two-sided normal quantile of that level: ``|mean| <= z / sqrt(n)``,
    ``|variance - 1| <= z sqrt(2 / n)``, ``|lag-1 autocorrelation| <= z / sqrt(n)``, and the
    Ljung-Box ``Q`` over ``lags`` lags at most the chi-square quantile with ``lags`` degrees
    of freedom."""

    alpha: float = 0.01
    lags: int = 10

    def bounds(self, n: int, tests: int) -> dict[str, float]:
        level = self.alpha / (len(STATISTICS) * tests)
        z = stats.norm.isf(level / 2.0)
        return {
            "mean": z / math.sqrt(n),
            "variance": z * math.sqrt(2.0 / n),
            "lag-1 autocorrelation": z / math.sqrt(n),
            "Ljung-Box Q": float(stats.chi2.isf(level, self.lags)),
        }


def _cell_data(idata):
    """The dynamic stage's data, observed block means and fixed cell of a saved posterior."""
    source = str(idata.attrs.get("data_files", "the posterior"))
    if idata.attrs.get("model") != "new cell":
        raise InputError(f"{source}: not a new cell's posterior (attrs model)")
    if "constant_data" not in idata.groups() or "current_a" not in idata.constant_data:
        raise InputError(f"{source}: no constant_data (time_s, current_a) of the dynamic tests")
    const = idata.constant_data
    names = [str(e) for e in const["experiment"].values]
    frames = []
    for e in range(len(names)):
        t = const["time_s"].values[e]
        keep = np.isfinite(t)
        frames.append(pd.DataFrame({"time_s": t[keep], "current_a": const["current_a"].values[e][keep],
                                    "voltage_v": np.nan}))  # fmt: skip
    fixed = bat.BatteryParams(**json.loads(idata.attrs["fixed_parameters"]))
    block = int(idata.attrs.get("block_samples", nc.BLOCK))
    data, _ = nc.prepare(frames, fixed, names, block=block)
    y = jnp.asarray(idata.observed_data["voltage_v"].values)
    if y.shape[0] != data.blocks.index.shape[1]:
        raise InputError(f"{source}: {y.shape[0]} observed blocks, but its constant_data make "
                         f"{data.blocks.index.shape[1]}")  # fmt: skip
    return data, y, fixed


@jax.jit
def _standardised(fixed: bat.BatteryParams, calibrated: dict, data: nc.CellData, y, soc_0,
                  noise):  # fmt: skip
    """The innovations of each draw (leading axes of ``calibrated``, ``soc_0``, ``noise``)."""

    def one(draw):
        values, soc, (sigma_v, sigma_d, ell_d) = draw
        mean = nc.block_voltage(dataclasses.replace(fixed, **values), data, soc)
        return nc.standardised_innovations(mean, sigma_v, sigma_d, ell_d, data.blocks, y)

    return jax.lax.map(one, (calibrated, soc_0, noise))


def innovations(idata, draws: int = 100) -> xr.DataArray:
    """Standardised one-step-ahead innovations ``(y_b - E[y_b | y_<b]) / sd[y_b | y_<b]``
    of every block of a new cell's saved posterior, at ``draws`` posterior draws spread
    evenly over the chains: dims ``(sample, block)``, the block's ``experiment`` and
    ``time_s`` as coordinates."""
    data, y, fixed = _cell_data(idata)
    post = idata.posterior
    total = post.sizes["chain"] * post.sizes["draw"]
    pick = np.unique(np.linspace(0, total - 1, min(draws, total)).round().astype(int))

    def flat(name):
        values = post[name].values
        return jnp.asarray(values.reshape(total, *values.shape[2:])[pick])

    calibrated = {n: flat(n) for n in (*nc.CALIBRATED, *nc.OCV)}
    noise = tuple(flat(n) for n in nc.NOISE)
    z = _standardised(fixed, calibrated, data, y, flat("soc_0"), noise)
    coords = {k: ("block", c.values) for k, c in idata.observed_data["voltage_v"].coords.items()
              if c.dims == ("block",)}  # fmt: skip
    return xr.DataArray(np.asarray(z), dims=("sample", "block"), coords=coords,
                        name="standardised_innovation",
                        attrs={"units": "1", "meaning": "(y - predicted mean) / predicted sd "
                               "of the block mean, one step ahead"})  # fmt: skip


def autocorrelation(z: np.ndarray, lags: int) -> np.ndarray:
    """Sample autocorrelations at lags ``1..lags`` of every row of ``z`` (``(S, n)``)."""
    centred = z - z.mean(axis=-1, keepdims=True)
    denominator = np.sum(centred**2, axis=-1)
    return np.stack([np.sum(centred[:, k:] * centred[:, :-k], axis=-1) / denominator
                     for k in range(1, lags + 1)], axis=-1)  # fmt: skip


def _statistics(z: np.ndarray, lags: int) -> dict[str, np.ndarray]:
    """Each statistic of every row of ``z`` (``(S, n)``), ``(S,)`` each."""
    n = z.shape[-1]
    r = autocorrelation(z, lags)
    q = n * (n + 2) * np.sum(r**2 / (n - np.arange(1, lags + 1)), axis=-1)
    return {"mean": z.mean(axis=-1), "variance": z.var(axis=-1),
            "lag-1 autocorrelation": r[:, 0], "Ljung-Box Q": q}  # fmt: skip


@dataclasses.dataclass(frozen=True)
class InnovationCheck:
    """Per test (rows): its blocks, each statistic's median over the draws with its 5-95 %
    range, its bound (of ``bounds``) and whether the median keeps it; ``passed``: every test
    keeps every bound."""

    table: pd.DataFrame
    passed: bool
    bounds: WhiteNoise


def check(z: xr.DataArray, bounds: WhiteNoise = WhiteNoise()) -> InnovationCheck:
    """Innovations of :func:`innovations` against white ``N(0, 1)`` noise, test by test: the
    statistics of each draw's innovations, their median across draws held to the bounds (the
    draws' spread is the posterior's uncertainty in them, reported beside)."""
    tests = list(dict.fromkeys(np.asarray(z["experiment"]).astype(str)))
    rows = []
    for test in tests:
        values = np.asarray(z.values[:, np.asarray(z["experiment"]).astype(str) == test])
        n = values.shape[-1]
        if n <= bounds.lags + 1:
            raise InputError(f"{test}: {n} blocks, too few for {bounds.lags} lags")
        limit = bounds.bounds(n, len(tests))
        row = {"experiment": test, "blocks": n}
        for name, per_draw in _statistics(values, bounds.lags).items():
            median = float(np.median(per_draw))
            low, high = np.quantile(per_draw, [0.05, 0.95])
            distance = median - 1.0 if name == "variance" else median
            row |= {name: median, f"{name} q05": float(low), f"{name} q95": float(high),
                    f"{name} bound": limit[name],
                    f"{name} ok": bool(abs(distance) <= limit[name])}  # fmt: skip
        rows.append(row)
    table = pd.DataFrame(rows).set_index("experiment")
    passed = bool(table[[f"{s} ok" for s in STATISTICS]].all(axis=None))
    return InnovationCheck(table, passed, bounds)
