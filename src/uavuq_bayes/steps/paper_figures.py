"""Workflow step ``paper_figures``: the paper's case study, Figures 4-8 and ``summary.json``.

The settings are the paper's numbers (Section 4); the figures are drawn by
:mod:`uavuq_bayes.case_study`.
"""

from __future__ import annotations

from typing import Annotated

import jax
from pydantic import Field, ValidationInfo, field_validator

from uavuq_bayes import case_study
from uavuq_bayes.physics import esc
from uavuq_bayes.settings import Settings
from uavuq_bayes.uncertainty import distributions, taxonomy
from uavuq_bayes.workflow import StepContext, StepKind, StepSettings

Positive = Annotated[float, Field(gt=0)]
Count = Annotated[int, Field(ge=1)]


def whole_steps(horizon: str, step: str):
    """A validator of field ``horizon``: a whole number of the (earlier) field ``step``. The
    horizon's field validates its default too, so that a changed step alone is checked."""

    def check(value: float, info: ValidationInfo) -> float:
        if step in info.data:
            distributions.fixed_steps(value, info.data[step])
        return value

    return field_validator(horizon)(check)


class Eq2Case(Settings):
    """Figure 4's stochastic battery, Eq. (2) at constant power: step ``dt`` and horizon
    ``t_end`` (s), power (W), process-noise variances (C²/s), initial state of charge."""

    dt: Positive = 0.1
    t_end: Positive = Field(100.0, validate_default=True)
    power_w: Positive = 8.0
    sigma2_q_sp: Positive = 10.0
    sigma2_q_bp: Positive = 10.0
    soc_0_loc: Positive = 0.95
    soc_0_scale: Positive = 0.05

    _whole = whole_steps("t_end", "dt")


class Fig4(Eq2Case):
    """Section 4.1: Monte Carlo paths of Eq. (2) and the KDE of the voltage at ``t_end``
    (``kde_bandwidth``: scipy's bw_method, kernel sd over sample sd)."""

    n_samples: Count = 1000
    kde_bandwidth: Positive = 0.125
    paths_shown: Count = 50
    chunk_size: Count = 10_000


class Pwm(Settings):
    """PWM signals of Section 4.2: carrier ``f`` and switching ``f_st`` (Hz), one cell's
    ``voltage`` (V), modulation index ``duty``, ``t_end`` (s) on ``n_points``."""

    f: Positive = 1.0
    f_st: Positive = 20.0
    voltage: Positive = 4.0
    duty: Positive = 0.9
    t_end: Positive = 2.0
    n_points: Count = 20_001


class Fig5(Pwm):
    """Section 4.2: a degraded carrier f* = ``f_ratio`` f, and Eq. (3) paths whose mean
    reaches f* at ``degradation_horizon_s`` (steps of ``degradation_dt``, s)."""

    f_ratio: float = Field(0.95, gt=0, le=1)
    degradation_dt: Positive = 3600.0
    degradation_horizon_s: Positive = Field(360_000.0, validate_default=True)
    sigma_eta: Positive = taxonomy.SIGMA_ETA
    degradation_paths: Count = 20

    _whole = whole_steps("degradation_horizon_s", "degradation_dt")


class Fig6(Pwm):
    """Section 4.2: switch SM(row, col) of Eq. (1) failed (1-based ``failed_element``), and
    failure times of the six switches (exponential law, per-hour rate) over ``mission_h``."""

    failed_element: list[Annotated[int, Field(ge=1, le=3)]] = Field(
        [2, 3], min_length=2, max_length=2
    )
    failure_rate_per_h: Positive = 1e-5
    mission_h: Positive = 1000.0
    failure_samples: Count = 100_000

    @field_validator("failed_element")
    @classmethod
    def _a_switch(cls, element: list[int]) -> list[int]:
        row, col = element
        if esc.HEALTHY_SWITCH_MATRIX[row - 1][col - 1] == 0:
            raise ValueError(f"SM({row},{col}) is 0, no switch to fail")
        return element


class Fig7(Settings):
    """Section 4.3: Eq. (4) log-normal B and J (registry priors), log-correlation."""

    n_samples: Count = 10_000
    corr_lnB_lnJ: float = Field(0.0, gt=-1, lt=1)


class Fig8(Settings):
    """Spin-up to ``omega_n_rpm`` (back-EMF dynamics and load neglected), ``t_end`` (s)."""

    n_samples: Count = 30
    omega_n_rpm: Positive = 675.0
    t_end: Positive = 2.0
    n_points: Count = 401


class PaperFigures(StepSettings):
    """One group of settings per figure."""

    fig4: Fig4 = Field(default_factory=Fig4)
    fig5: Fig5 = Field(default_factory=Fig5)
    fig6: Fig6 = Field(default_factory=Fig6)
    fig7: Fig7 = Field(default_factory=Fig7)
    fig8: Fig8 = Field(default_factory=Fig8)


def run(ctx: StepContext, settings: PaperFigures) -> dict:
    figures = (
        ("fig4", case_study.figure4),
        ("fig5", case_study.figure5),
        ("fig6", case_study.figure6),
        ("fig7", case_study.figure7),
    )
    names = ("fig4", "fig5", "fig6", "fig7", "fig8")
    keys = dict(zip(names, jax.random.split(jax.random.key(ctx.seed), len(names)), strict=True))
    save = case_study.figure_saver(ctx.write)
    summary = {"seed": ctx.seed}
    for name, make in figures:
        ctx.log(f"{name} ...")
        summary[name] = make(getattr(settings, name).model_dump(), keys[name], save)
    ctx.log("fig8 ...")
    summary["fig8"] = case_study.figure8(
        settings.fig8.model_dump(), keys["fig8"], save, settings.fig7.corr_lnB_lnJ
    )
    ctx.write_json("summary.json", summary)
    return summary


step = StepKind(name="paper_figures", settings=PaperFigures, run=run)
