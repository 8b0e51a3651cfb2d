"""Workflow step ``forecast``: the posterior-predictive EOD forecast of a run's battery fit.

Reads the posterior written by an earlier ``fit`` step (``from_step``) or given as a file
(``posterior``), forecasts the mission profile with :func:`~uavuq_bayes.health.prognosis.
forecast_eod`, splits the forecast variance by uncertainty category, and writes
``forecast.nc``, ``forecast.csv``, ``forecast_variance.csv`` and ``figures/forecast_fan.png``.

With ``flight`` (an observed flight log through the same mission whose true EOD is known:
``eod_true_s``, or its ``data/MANIFEST.yaml`` entry's) it also assesses the forecaster: forecasts
from the pad and from ``t_pred_fractions`` of the true EOD, the state filtered from the flight so
far, scored by :func:`~uavuq_bayes.health.forecast_assessment.assess_forecasts` into ``prognostics.csv``
(per prediction time), ``prognostics.json`` (α-λ, prognostic horizon, CRA, convergence) and
``figures/alpha_lambda.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from pydantic import Field, ValidationInfo, field_validator, model_validator

from uavuq_bayes.settings import InputFile
from uavuq_bayes.workflow import ReadsPosteriors, StepContext, StepKind

Fraction = Annotated[float, Field(gt=0, lt=1)]


def true_eod(flight: str, given: float | None) -> float:
    """The flight's true EOD (s): ``given``, else its MANIFEST entry's ``eod_true_s``."""
    from uavuq_bayes import datasets

    if given is not None:
        return given
    entry = datasets.manifest_entry(flight) or {}
    if "eod_true_s" not in entry:
        raise ValueError(
            f"{flight}: no eod_true_s given and none in its MANIFEST entry; the prognostic "
            "assessment needs the true end of discharge"
        )
    value = entry["eod_true_s"]
    if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
        raise ValueError(f"{flight}: MANIFEST eod_true_s must be a positive number, got {value!r}")
    return float(value)


class ForecastSettings(ReadsPosteriors):
    """The posterior (``posterior`` file or ``from_step``), the mission ``profile``, the
    number of forecast ``samples``; ``flight`` (with ``eod_true_s`` or a MANIFEST entry) and
    ``t_pred_fractions`` for the prognostic assessment."""

    posterior: InputFile | None = None
    from_step: str | None = None
    profile: InputFile
    samples: int = Field(2000, ge=1)
    eod_true_s: float | None = Field(None, gt=0)
    flight: InputFile | None = None
    t_pred_fractions: list[Fraction] = Field([0.25, 0.5, 0.75, 0.9], min_length=1)

    @field_validator("flight")
    @classmethod
    def _truth_known(cls, flight: str | None, info: ValidationInfo) -> str | None:
        if flight is not None and "eod_true_s" in info.data:
            true_eod(flight, info.data["eod_true_s"])
        return flight

    @field_validator("t_pred_fractions")
    @classmethod
    def _increasing(cls, fractions: list[float]) -> list[float]:
        if sorted(fractions) != fractions:
            raise ValueError(f"must increase, got {fractions!r}")
        return fractions

    @model_validator(mode="after")
    def _one_posterior(self):
        if (self.posterior is None) == (self.from_step is None):
            raise ValueError("give posterior (a file) or from_step (a fit step's id), not both")
        return self


def run(ctx: StepContext, settings: ForecastSettings) -> dict:
    import jax
    import pandas as pd

    from uavuq_bayes.health import posterior_forecast, prognosis
    from uavuq_bayes.load_models import read_mission
    from uavuq_bayes.report.figures_prognosis import plot_forecast_fan

    posterior = (
        Path(settings.posterior) if settings.posterior else ctx.posterior(settings.from_step)
    )
    mission = read_mission(settings.profile)
    ctx.log(f"forecasting {settings.samples} samples on {Path(settings.profile).name}")
    ds, cell, draws, (_, k_forecast, k_variance) = posterior_forecast.forecast_from_posterior(
        posterior, mission, settings.samples, jax.random.key(ctx.seed % 2**31),
        profile=settings.profile, progress=ctx.progress,
    )  # fmt: skip
    ds.attrs["seed"] = ctx.seed
    prognosis.write_forecast(ds, ctx.path("forecast.nc"), ctx.force)
    ctx.outputs += ["forecast.nc", "forecast.csv"]
    ctx.log("variance by uncertainty category")
    split = prognosis.variance_by_category(cell, mission, draws, k_variance, quantity="eod_s")
    table = split.to_dataframe().reset_index()
    ctx.write(
        "forecast_variance.csv", lambda tmp: table.to_csv(tmp, index=False, float_format="%.4g")
    )
    ctx.write("figures/forecast_fan.png", lambda tmp: plot_forecast_fan(ds, tmp, v_eod=cell.V_EOD))
    rows = {row["quantity"]: row for row in pd.DataFrame(prognosis.summary(ds)).to_dict("records")}
    result = {
        "forecast": "forecast.nc",
        "eod_median_s": rows["eod_s"]["median"],
        "eod_q05_s": rows["eod_s"]["q05"],
        "eod_q95_s": rows["eod_s"]["q95"],
        "p_complete": ds.attrs["p_complete"],
    }
    if settings.flight:
        result.update(
            _assess(ctx, settings, cell, mission, draws, jax.random.fold_in(k_forecast, 1))
        )
    return result


def _assess(ctx: StepContext, settings: ForecastSettings, cell, mission, draws, key) -> dict:
    import pandas as pd

    from uavuq_bayes.errors import InputError
    from uavuq_bayes.health import forecast_assessment
    from uavuq_bayes.health.state_estimation import read_flight
    from uavuq_bayes.report.figures_prognosis import plot_alpha_lambda

    flight = read_flight(settings.flight)
    eod_true = true_eod(settings.flight, settings.eod_true_s)
    end = float(flight.time_s[-1])
    t_preds = [0.0] + [float(round(f * eod_true)) for f in settings.t_pred_fractions]
    if t_preds[-1] > end:
        raise InputError(
            f"step {ctx.step_id}.t_pred_fractions: {t_preds[-1]:g} s lies after the end of "
            f"{settings.flight} ({end:g} s)"
        )
    ctx.log(f"prognostic assessment on {Path(settings.flight).name}: forecasts from "
            + ", ".join(f"{t:g}" for t in t_preds) + " s")  # fmt: skip
    forecasts = forecast_assessment.forecasts_along(cell, mission, draws, flight, t_preds, key)
    scores = forecast_assessment.assess_forecasts(mission, forecasts, eod_true)
    rul = scores.pop("rul")
    table = pd.DataFrame(scores.pop("per_prediction"))
    ctx.write("prognostics.csv", lambda tmp: table.to_csv(tmp, index=False, float_format="%.6g"))
    scores["flight"] = str(settings.flight)
    ctx.write_json("prognostics.json", scores)
    alpha = scores["alpha_lambda"]["alpha"]
    ctx.write("figures/alpha_lambda.png",
              lambda tmp: plot_alpha_lambda(t_preds, rul, eod_true, tmp, alpha=alpha))  # fmt: skip
    return {
        "alpha_lambda_met": scores["alpha_lambda"]["met"],
        "median_within_3pct": int((table["median_error_pct"].abs() <= 3).sum()),
        "intervals_holding_truth": int(table["interval_holds_truth"].sum()),
        "prediction_times": len(table),
    }


step = StepKind(
    name="forecast",
    settings=ForecastSettings,
    run=run,
    inputs=("posterior", "profile", "flight"),
    posterior_from=("from_step",),
)
