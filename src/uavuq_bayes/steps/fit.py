"""Workflow step ``fit``: NUTS calibration of a component, ``<step id>_posterior.nc`` and its gate."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field, model_validator

from uavuq_bayes.settings import InputFile
from uavuq_bayes.workflow import StepContext, StepKind, StepSettings


class FitSettings(StepSettings):
    """``component`` calibrated to the ``data`` files; ``params``: a parameter file of the
    component whose values the fit holds fixed; ``ocv``: the battery's open-circuit voltage
    calibrated too (a new cell: a low-rate test among ``data`` is then required), as
    ``uavuq fit battery --ocv``."""

    component: Literal["battery", "motor"]
    data: list[InputFile] = Field(min_length=1)
    params: InputFile | None = None
    chains: int = Field(4, ge=1)
    warmup: int = Field(1000, ge=1)
    draws: int = Field(1000, ge=1)
    ocv: bool = False

    @model_validator(mode="after")
    def _ocv_of_a_battery(self) -> FitSettings:
        if self.ocv and self.component != "battery":
            raise ValueError("ocv applies to the battery only")
        return self


def run(ctx: StepContext, settings: FitSettings) -> dict:
    from uavuq_bayes.inference.calibrate import calibrate

    name = f"{ctx.step_id}_posterior.nc"
    ctx.log(f"NUTS: {settings.chains} chains x ({settings.warmup} + {settings.draws})")
    optional = {}
    if settings.params is not None:
        optional["params"] = Path(settings.params)
    if ctx.progress is not None:
        optional["progress"] = ctx.progress
    _, gate = calibrate(
        settings.component,
        settings.data,
        ctx.path(name),
        chains=settings.chains,
        warmup=settings.warmup,
        draws=settings.draws,
        seed=ctx.seed % 2**31,
        force=ctx.force,
        ocv=settings.ocv,
        **optional,
    )
    ctx.outputs.append(name)
    ctx.log(gate.message())
    return {"posterior": name, "gate": gate.as_dict()}


step = StepKind(
    name="fit", settings=FitSettings, run=run, inputs=("data", "params"), gives_posterior=True
)
