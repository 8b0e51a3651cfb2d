"""Workflow step ``report``: the notebooks executed on the run so far, ``report.html``.

It needs the ``report`` extra (papermill, nbconvert, nbformat, ipykernel); a workflow naming it
without them is refused before anything runs.
"""

from __future__ import annotations

from uavuq_bayes import extras
from uavuq_bayes.workflow import StepContext, StepKind, StepSettings


class ReportSettings(StepSettings):
    """No settings of its own: it reports whatever the run holds."""


def run(ctx: StepContext, settings: ReportSettings) -> dict:
    from uavuq_bayes.report.notebooks import applicable, build_report

    path = build_report(ctx.out_dir, log=ctx.log)
    ctx.outputs.append(path.name)
    ctx.outputs.extend(f"notebooks/{nb.name}.ipynb" for nb in applicable(ctx.out_dir))
    return {"report": path.name}


step = StepKind(name="report", settings=ReportSettings, run=run, requires=(extras.REPORT,))
