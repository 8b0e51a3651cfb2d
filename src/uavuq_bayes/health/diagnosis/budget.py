"""The uncertainty budget: the healthy residuals' and the indicator's spread with one
uncertainty category active at a time, and the solver's share as the deviation from a tight
solve."""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import pandas as pd

from uavuq_bayes.health import faults
from uavuq_bayes.health.diagnosis.detection import indicator, referenced
from uavuq_bayes.health.diagnosis.replications import (
    RANDOM_CATEGORIES,
    Replications,
    measure,
    sample_replications,
)
from uavuq_bayes.health.diagnosis.settings import CHANNELS
from uavuq_bayes.uncertainty.taxonomy import Category

TIGHT_TOLERANCE = 1e-10  # the reference solve of the method_numerical check


def budget_replications(model, campaign, key) -> list[Replications]:
    """Healthy ensembles with one random category active each, then the nominal model twice
    (for the campaign's and a tight solver tolerance)."""
    healthy = [faults.healthy()] * campaign.budget_replications
    groups = [
        sample_replications(model, campaign, jax.random.fold_in(key, i), healthy, active=(c,))
        for i, c in enumerate(RANDOM_CATEGORIES)
    ]
    return groups + [sample_replications(model, campaign, key, [faults.healthy()] * 2, active=())]


def uncertainty_budget(campaign, detector, reps, clean) -> tuple[pd.DataFrame, dict]:
    """Spread of the healthy residuals and of the indicator with one uncertainty category at a
    time, each ensemble referenced to its own mean; the solver's as the deviation of the nominal
    run from a tight solve."""
    rows, indicator_rows = [], {}
    monitored = detector.monitored
    for category, r_, c_ in zip(RANDOM_CATEGORIES, reps, clean, strict=False):
        measured = measure(c_, r_)
        mean = {c: c_[c].mean(axis=0) for c in CHANNELS}
        r = referenced(measured, mean, detector.baseline)
        for c in CHANNELS:
            sd = r[c][:, monitored[c]].std(axis=0, ddof=1)
            rows.append((category, c, float(np.sqrt(np.mean(sd**2)))))
        stats = indicator(campaign, dataclasses.replace(detector, mean=mean), measured)["G"].max(
            axis=1
        )
        indicator_rows[category.value] = {
            "alarm_rate_alone": float(np.mean(stats > detector.threshold)),
            "max_G_q99_over_threshold": float(np.quantile(stats, 0.99) / detector.threshold),
        }
    nominal = clean[-1]
    loose = {c: nominal[c][:1] for c in CHANNELS}
    tight = {c: nominal[c][1:].mean(axis=0) for c in CHANNELS}
    deviation = referenced(loose, tight, detector.baseline)
    for c in CHANNELS:
        rms = float(np.sqrt(np.mean(deviation[c][0, monitored[c]] ** 2)))
        rows.append((Category.METHOD_NUMERICAL, c, rms))
    frame = pd.DataFrame(rows, columns=["category", "channel", "residual_sd"])
    frame["variance_share"] = frame["residual_sd"] ** 2 / frame.groupby("channel")[
        "residual_sd"
    ].transform(lambda x: np.sum(x**2))
    frame.insert(1, "macro", [c.macro for c in frame["category"]])
    frame["category"] = [c.value for c in frame["category"]]
    total = {c: float(np.sqrt(np.mean(detector.sd[c][monitored[c]] ** 2))) for c in CHANNELS}
    dominant = {
        c: frame.loc[frame[frame["channel"] == c]["residual_sd"].idxmax(), "category"]
        for c in CHANNELS
    }
    dominant_G = max(indicator_rows, key=lambda k: indicator_rows[k]["max_G_q99_over_threshold"])
    return frame, {
        "indicator": indicator_rows,
        "all_sources_residual_sd": total,
        "dominant_by_channel": dominant,
        "dominant_for_indicator": dominant_G,
    }
