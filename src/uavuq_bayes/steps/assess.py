"""Workflow step ``assess``: the fault-assessment campaign on the run's posteriors.

The campaign (``config``: a campaign file; the default campaign without) runs into
``RUN_DIR/<out>/`` on the posteriors given as files (``posteriors``) or written by earlier fit
steps (``from_steps``); see :func:`uavuq_bayes.health.diagnosis.assess_faults`.
"""

from __future__ import annotations

from pydantic import Field, field_validator, model_validator

from uavuq_bayes.health.diagnosis import OUTPUT_FILES, assess_faults, load_campaign
from uavuq_bayes.settings import InputFile
from uavuq_bayes.workflow import ReadsPosteriors, StepContext, StepKind


class AssessSettings(ReadsPosteriors):
    """Posterior files and fit steps to assess, the campaign file, the output folder."""

    posteriors: list[InputFile] = []
    from_steps: list[str] = []
    config: InputFile | None = None
    out: str = Field("assessment", min_length=1)

    @field_validator("config")
    @classmethod
    def _campaign(cls, config: str | None) -> str | None:
        if config is not None:
            load_campaign(config)
        return config

    @model_validator(mode="after")
    def _something_to_assess(self):
        if not self.posteriors and not self.from_steps:
            raise ValueError("give posteriors (files) or from_steps (fit step ids)")
        return self


def run(ctx: StepContext, settings: AssessSettings) -> dict:
    paths = [*settings.posteriors, *(ctx.posterior(s) for s in settings.from_steps)]
    out = ctx.path(settings.out)
    result = assess_faults(paths, out, config=settings.config, seed=ctx.seed, force=ctx.force,
                           log=ctx.log)  # fmt: skip
    ctx.outputs += [f"{settings.out}/{name}" for name in OUTPUT_FILES]
    return {
        "detection": str(out / "detection.csv"),
        "false_alarm_rate": result["summary"]["false_alarm_rate"],
        "wall_s": result["summary"]["wall_s"],
    }


step = StepKind(
    name="assess",
    settings=AssessSettings,
    run=run,
    inputs=("posteriors", "config"),
    posterior_from=("from_steps",),
)
