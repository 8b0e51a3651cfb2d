"""Forecasts from a battery posterior file: one path for the command line (``uavuq forecast
eod``), the workflow's forecast step and the Python API, so the same seed gives the same numbers
in all three. The forecast itself is :func:`uavuq_bayes.health.prognosis.forecast_eod`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import NamedTuple

import jax
import xarray as xr

from uavuq_bayes import physical, solve
from uavuq_bayes.errors import InputError
from uavuq_bayes.health.prognosis import (
    CELL_VARS,
    check_variables,
    forecast_eod,
    observe,
    posterior_draws,
)
from uavuq_bayes.health.state_estimation import Flight
from uavuq_bayes.load_models import MissionLoad
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic.battery import CALIBRATED, battery_params_from_posterior


def read_posterior(path: str | Path) -> tuple[xr.Dataset, bat.BatteryParams]:
    """The posterior of a battery fit (``uavuq fit battery``) and the cell it was fitted with.

    Returns the ``posterior`` group and the cell's parameters: the fit's fixed ones (recorded in
    the file) with the calibrated ones at their posterior means.
    """
    import arviz as az

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: posterior file not found")
    try:
        idata = az.from_netcdf(path)
        posterior = idata.posterior.load()
    except (OSError, ValueError, KeyError, AttributeError) as err:
        raise InputError(
            f"{path}: not an InferenceData NetCDF with a posterior group ({err})"
        ) from None
    check_variables(posterior, str(path))
    batched = battery_params_from_posterior(idata)
    means = {k: posterior[k].mean(("chain", "draw")).values for k in (*CALIBRATED, *CELL_VARS)
             if k in posterior}  # fmt: skip
    cell = dataclasses.replace(batched, **{k: v if v.ndim else float(v) for k, v in means.items()})
    return posterior, physical.check(cell, str(path))


class PosteriorForecast(NamedTuple):
    """A forecast from a posterior file: the samples, the fitted cell, the posterior draws that
    made them and the seed's three keys (draws, forecast, and one left for what follows from the
    same seed, such as :func:`variance_by_category`)."""

    forecast: xr.Dataset
    cell: bat.BatteryParams
    draws: dict
    keys: tuple[jax.Array, jax.Array, jax.Array]


def forecast_from_posterior(
    posterior: str | Path,
    mission: MissionLoad,
    samples: int,
    key: jax.Array,
    *,
    profile: str | Path = "profile",
    flight: Flight | None = None,
    flight_source: str | Path = "flight data",
    t_pred: float | None = None,
    progress=None,
) -> PosteriorForecast:
    """The EOD forecast of ``mission`` from the battery posterior file ``posterior``: ``samples``
    posterior draws, conditioned on ``flight`` up to ``t_pred`` (default: its end) when given.

    One path for the command line, the workflow's forecast step and the Python API, so the same
    seed gives the same numbers in all three.
    """
    report = progress or (lambda *_: None)
    report("reading the posterior", 0, 0)
    fitted, cell = read_posterior(posterior)
    solve.check_load(cell, mission.plan, str(profile))
    keys = k_draws, k_forecast, _ = tuple(jax.random.split(key, 3))
    draws = posterior_draws(fitted, samples, k_draws, source=str(posterior))
    observation = None
    if flight is not None:
        t = float(flight.time_s[-1]) if t_pred is None else t_pred
        report("filtering the flight", 0, 0)
        observation = observe(cell, mission, flight, t, draws, source=str(flight_source))
    report("sampling", 0, samples)
    ds = forecast_eod(cell, mission, draws, k_forecast, observation=observation, progress=progress)
    ds.attrs.update(
        posterior=str(posterior),
        profile=str(profile),
        observed=str(flight_source) if flight is not None else "",
    )
    return PosteriorForecast(ds, cell, draws, keys)
