"""The functions a notebook user calls, re-exported by :mod:`uavuq_bayes`.

Each is the library call behind one CLI command, with the same checks and files: ``fit`` is
``uavuq fit``, ``forecast`` is ``uavuq forecast``, ``assess`` is ``uavuq assess faults``;
``load_posterior`` reads what ``fit`` wrote. (``run_workflow``, ``uavuq run``, comes from
:mod:`uavuq_bayes.workflow`.)
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uavuq_bayes.errors import InputError

if TYPE_CHECKING:
    import arviz as az
    import xarray as xr

    from uavuq_bayes.inference.diagnostics import GateResult


def fit(
    component: str,
    data: Sequence[str | Path],
    out: str | Path,
    *,
    chains: int = 4,
    warmup: int = 1000,
    draws: int = 1000,
    seed: int = 0,
    force: bool = False,
    **options: Any,
) -> tuple[az.InferenceData, GateResult]:
    """NUTS calibration of ``component`` ("battery" or "motor") to the ``data`` files; writes
    the posterior to ``out`` (NetCDF) and returns it with its diagnostics gate. ``options``:
    the further keywords of :func:`uavuq_bayes.inference.calibrate.calibrate`."""
    from uavuq_bayes.inference.calibrate import calibrate

    return calibrate(component, data, out, chains=chains, warmup=warmup, draws=draws, seed=seed,
                     force=force, **options)  # fmt: skip


def load_posterior(path: str | Path) -> az.InferenceData:
    """The InferenceData a fit wrote (posterior, sample stats, predictive checks)."""
    import arviz as az

    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: posterior file not found")
    try:
        return az.from_netcdf(path)
    except (OSError, ValueError) as err:
        raise InputError(f"{path}: not an InferenceData NetCDF ({err})") from None


def forecast(
    posterior: str | Path,
    profile: str | Path,
    *,
    samples: int = 2000,
    seed: int = 0,
    out: str | Path | None = None,
    force: bool = False,
) -> xr.Dataset:
    """Posterior-predictive end-of-discharge forecast of the mission ``profile`` (a file) from
    a battery posterior (a file): ``samples`` EOD times (s) and voltage paths. With ``out``,
    also written as NetCDF with its CSV summary beside it."""
    import jax

    from uavuq_bayes.health import posterior_forecast, prognosis
    from uavuq_bayes.load_models import read_mission

    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise InputError(f"samples must be a positive integer, got {samples!r}")
    mission = read_mission(profile)
    ds = posterior_forecast.forecast_from_posterior(
        posterior, mission, samples, jax.random.key(seed), profile=profile
    ).forecast
    ds.attrs["seed"] = seed
    if out is not None:
        prognosis.write_forecast(ds, out, force)
    return ds


def assess(
    posteriors: Sequence[str | Path],
    out_dir: str | Path,
    *,
    config: str | Path | None = None,
    seed: int = 0,
    force: bool = False,
) -> dict[str, Any]:
    """The fault-assessment campaign (``config``: a campaign file; default: the short one) on
    the healthy model of the ``posteriors``; writes its tables and figures into ``out_dir``
    and returns them (``summary``: false-alarm rate, detection, isolation)."""
    from uavuq_bayes.health.diagnosis import assess_faults

    return assess_faults(posteriors, out_dir, config=config, seed=seed, force=force)
