"""Workflow step ``sensitivity``: Sobol' indices of the EOD time and of the steady motor speed,
and the variance of two forecasts split by uncertainty category; ``sensitivity.json`` and
``figures/sobol_*.png``, ``figures/variance_by_category_*.png``. The models are
:mod:`uavuq_bayes.sensitivity_study`'s."""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import Field

from uavuq_bayes import sensitivity_study as study
from uavuq_bayes.case_study import figure_saver
from uavuq_bayes.settings import Settings
from uavuq_bayes.steps.paper_figures import Count, Eq2Case, Positive
from uavuq_bayes.uncertainty import sensitivity, taxonomy
from uavuq_bayes.workflow import StepContext, StepKind, StepSettings

EodInput = Literal[study.EOD_INPUTS]
SpeedInput = Literal[study.SPEED_INPUTS]


class EodSobol(Settings):
    """Sobol' indices of the EOD time (s) at constant ``power_w`` (W), ``n_base`` Saltelli
    base samples, solver tolerance ``rtol``."""

    n_base: Count = 256
    power_w: Positive = 8.0
    inputs: list[EodInput] = Field(["q_mobile", "R_o", "soc_0", "load_multiplier"], min_length=1)
    rtol: Positive = 1e-6


class SpeedSobol(Settings):
    """Sobol' indices of the steady rotor speed: spin-up from rest at ``supply_voltage_v`` (V)
    and ``duty`` for ``t_end`` (s), the mean over the last ``average_s`` (s)."""

    n_base: Count = 128
    supply_voltage_v: Positive = 12.0
    duty: Positive = 0.8
    t_end: Positive = 1.0
    average_s: Positive = 0.2
    inputs: list[SpeedInput] = Field(list(study.SPEED_INPUTS), min_length=1)
    chunk_size: Count = 256


class ByCategory(Settings):
    """The EOD time's variance split by the uncertainty categories of ``eod_inputs``."""

    n_base: Count = 256
    eod_inputs: list[EodInput] = Field(list(study.EOD_INPUTS), min_length=1)


class VoltageByCategory(Eq2Case):
    """Figure 4's V(t_end): initial condition against the Eq. (2) noise."""

    n_base: Count = 256
    chunk_size: Count = 10_000


class SensitivitySettings(StepSettings):
    eod: EodSobol = Field(default_factory=EodSobol)
    speed: SpeedSobol = Field(default_factory=SpeedSobol)
    by_category: ByCategory = Field(default_factory=ByCategory)
    voltage_by_category: VoltageByCategory = Field(default_factory=VoltageByCategory)


def run(ctx: StepContext, settings: SensitivitySettings) -> dict:
    s_eod, s_speed, s_cat = settings.eod, settings.speed, settings.by_category
    s_volt = settings.voltage_by_category
    seeds = [int(seed) for seed in np.random.SeedSequence(ctx.seed).generate_state(4)]
    priors = {name: taxonomy.get(name).prior() for name in taxonomy.REGISTRY}
    save = figure_saver(ctx.write)
    result = {}

    ctx.log("Sobol' indices of the EOD time ...")
    eod = study.eod_model(s_eod.power_w, s_eod.rtol)
    inputs_ = {name: priors[name] for name in s_eod.inputs}
    ds = sensitivity.sobol_indices(eod, inputs_, n_base=s_eod.n_base, seed=seeds[0])
    result["eod_time"] = study.indices_json(ds)
    save("sobol_eod_time", study.bar_png(ds, f"EOD time at {s_eod.power_w:g} W"))

    ctx.log("Sobol' indices of the steady motor speed ...")
    speed, drift = study.speed_model(s_speed.model_dump())
    inputs_ = {name: priors[name] for name in s_speed.inputs}
    ds = sensitivity.sobol_indices(speed, inputs_, n_base=s_speed.n_base, seed=seeds[1])
    result["steady_speed"] = study.indices_json(ds) | {
        "max_relative_change_last_windows": drift[-1]
    }
    title = f"Steady motor speed at {s_speed.supply_voltage_v:g} V, duty {s_speed.duty:g}"
    save("sobol_steady_speed", study.bar_png(ds, title))

    ctx.log("variance by uncertainty category ...")
    inputs_ = {name: priors[name] for name in s_cat.eod_inputs}
    ds = sensitivity.variance_by_category(eod, inputs_, n_base=s_cat.n_base, seed=seeds[2])
    result["eod_time_by_category"] = study.indices_json(ds)
    save("variance_by_category_eod_time", study.bar_png(ds, "EOD time: variance by category"))
    voltage, inputs_ = study.voltage_model(s_volt.model_dump())
    ds = sensitivity.variance_by_category(
        voltage, inputs_, categories={"noise_path": taxonomy.Category.MODEL_ABSTRACTION},
        n_base=s_volt.n_base, seed=seeds[3],
    )  # fmt: skip
    result["voltage_by_category"] = study.indices_json(ds) | {
        "t_s": s_volt.t_end,
        "power_w": s_volt.power_w,
    }
    title = f"Figure 4's voltage at t = {s_volt.t_end:g} s: variance by category"
    save("variance_by_category_voltage", study.bar_png(ds, title))
    ctx.write_json("sensitivity.json", result)
    return result


step = StepKind(name="sensitivity", settings=SensitivitySettings, run=run)
