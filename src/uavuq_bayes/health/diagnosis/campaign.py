"""The campaign: which runs (:func:`design`), their :func:`simulation`, their :func:`scoring`
(detection, isolation, uncertainty budget), the :func:`tables` and the :func:`summary`;
:func:`run_campaign` strings the stages together."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import scipy.stats
import xarray as xr

from uavuq_bayes.health import faults
from uavuq_bayes.health.diagnosis.budget import (
    TIGHT_TOLERANCE,
    budget_replications,
    uncertainty_budget,
)
from uavuq_bayes.health.diagnosis.detection import Detector, fit_detector, indicator, referenced
from uavuq_bayes.health.diagnosis.healthy import (
    BATTERY_PARAMETERS,
    MOTOR_PARAMETERS,
    HealthyModel,
    check_coverage,
)
from uavuq_bayes.health.diagnosis.isolation import (
    Isolator,
    fit_isolator,
    isolate,
    signature_faults,
)
from uavuq_bayes.health.diagnosis.replications import (
    JITTER,
    Replications,
    measure,
    sample_replications,
    simulate,
)
from uavuq_bayes.health.diagnosis.settings import CHANNELS, NOISE, Campaign
from uavuq_bayes.uncertainty.taxonomy import Category, get

Channels = dict[str, np.ndarray]  # channel -> (n_runs, n_samples)


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact binomial confidence interval of a rate ``k / n``."""
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return float(ci.low), float(ci.high)


def _first(mask: np.ndarray) -> np.ndarray:
    """Index of the first True per row, -1 where none."""
    return np.where(mask.any(axis=1), mask.argmax(axis=1), -1)


def _detections(campaign: Campaign, ind, free, watch: np.ndarray) -> dict[str, np.ndarray]:
    """Per run, watching from ``watch`` (s; the onset, 0 for healthy runs): any alarm before,
    the first at or after it, its change point, and the indicator's maximum from ``watch`` on
    in the run without restarts (``free``, the ROC's statistic)."""
    ts = campaign.ts
    after = ts[None, :] >= watch[:, None]
    first = _first(ind["alarm"] & after)
    alarmed = first >= 0
    at = np.where(alarmed, first, 0)
    return {
        "alarm_before": (ind["alarm"] & ~after).any(axis=1),
        "alarmed": alarmed,
        "alarm_s": np.where(alarmed, ts[at], np.nan),
        "delay_s": np.where(alarmed, ts[at] - watch, np.nan),
        "change_s": np.where(alarmed, ts[ind["start"][np.arange(len(at)), at]], np.nan),
        "statistic": np.where(after, free["G"], -np.inf).max(axis=1),
    }


def _roc(labels, magnitudes, stat_after, healthy_stats, threshold) -> pd.DataFrame:
    grid = np.unique(np.concatenate([healthy_stats, [threshold]]))
    grid = np.concatenate([grid, [np.inf]])
    far = (healthy_stats[None, :] > grid[:, None]).mean(axis=1)
    frames = []
    for kind in dict.fromkeys(labels):
        for m in sorted(set(magnitudes[labels == kind])):
            sel = (labels == kind) & (magnitudes == m)
            pd_ = (stat_after[sel][None, :] > grid[:, None]).mean(axis=1)
            frames.append(pd.DataFrame({"fault": kind, "magnitude": m,
                                        "threshold_over_operating": grid / threshold,
                                        "false_alarm_rate": far, "detection_rate": pd_}))  # fmt: skip
    return pd.concat(frames, ignore_index=True)


@dataclasses.dataclass(frozen=True)
class Design:
    """Which runs the campaign simulates, each with its draws. The test runs: the healthy ones
    first, then per onset, fault type and magnitude ``replications`` faulted ones (grouped by
    onset: the segments of a chunk's lanes then match in length)."""

    calibration: Replications  # healthy runs that fit the detector
    test: Replications
    labels: np.ndarray  # per test run: its fault type, "none" when healthy
    magnitudes: np.ndarray  # per test run, 0 when healthy
    onsets: np.ndarray  # s per test run, inf when healthy
    grids: np.ndarray  # (K, J) the isolator's signature magnitudes
    signature: Replications  # the nominal model: healthy, then every hypothesis on its grid
    budget: list[Replications]  # one ensemble per random category, then the nominal run twice

    @property
    def healthy(self) -> np.ndarray:
        return self.labels == "none"


def design(campaign: Campaign, model: HealthyModel, key: jax.Array) -> Design:
    """Every run of the campaign, drawn from ``key``."""
    k_cal, k_test, k_sig, k_budget = jax.random.split(key, 4)
    labels, mags, onsets, fault_list = [], [], [], []
    for _ in range(campaign.healthy.test):
        labels.append("none"), mags.append(0.0), onsets.append(np.inf)
        fault_list.append(faults.healthy())
    for onset in campaign.onsets_s:
        for spec in campaign.faults:
            for m in spec.magnitudes:
                for _ in range(campaign.replications):
                    labels.append(spec.type), mags.append(m), onsets.append(onset)
                    fault_list.append(spec.fault(m, onset))
    grids, signature_runs = signature_faults(campaign)
    calibration = [faults.healthy()] * campaign.healthy.calibration
    return Design(
        calibration=sample_replications(model, campaign, k_cal, calibration),
        test=sample_replications(model, campaign, k_test, fault_list),
        labels=np.array(labels),
        magnitudes=np.array(mags),
        onsets=np.array(onsets),
        grids=grids,
        signature=sample_replications(model, campaign, k_sig, signature_runs, active=()),
        budget=budget_replications(model, campaign, k_budget),
    )


@dataclasses.dataclass(frozen=True)
class Simulated:
    """Noise-free channels of every group of a :class:`Design`."""

    calibration: Channels
    test: Channels
    signature: Channels
    budget: list[Channels]
    seconds: float  # wall time of the solves, compilation included
    runs: int


def simulation(
    campaign: Campaign, plan: Design, log: Callable[[str], None] = lambda message: None
) -> Simulated:
    """Solve every run: the calibration runs, then all others as one batch."""
    log(f"calibration: {campaign.healthy.calibration} healthy runs")
    t0 = time.perf_counter()
    calibration = simulate(campaign, plan.calibration)
    seconds = time.perf_counter() - t0
    groups = [plan.test, plan.signature, *plan.budget]
    sizes = [g.jitter_amplitude.shape[0] for g in groups]
    rtol = np.full(sum(sizes), campaign.solver.rtol)
    rtol[-1] = TIGHT_TOLERANCE  # the budget's nominal run against a tight solve
    log(
        f"test: {campaign.healthy.test} healthy and {len(plan.labels) - campaign.healthy.test} "
        f"faulted runs, {sizes[1]} signature and {sum(sizes[2:])} uncertainty-budget runs"
    )
    t0 = time.perf_counter()
    clean = simulate(campaign, jax.tree.map(lambda *x: jnp.concatenate(x), *groups), rtol)
    seconds += time.perf_counter() - t0
    edges = np.cumsum([0, *sizes])
    parts = [
        {c: clean[c][a:b] for c in CHANNELS} for a, b in zip(edges[:-1], edges[1:], strict=True)
    ]
    return Simulated(calibration, parts[0], parts[1], parts[2:], seconds,
                     campaign.healthy.calibration + len(rtol))  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Scores:
    """The fitted detector and isolator, what they make of every test run, and the budget."""

    detector: Detector
    isolator: Isolator
    residuals: Channels  # the test runs' baseline-referenced residuals
    free: np.ndarray  # the test runs' indicator G without restarts, (n, n_fast)
    detections: dict[str, np.ndarray]  # see _detections
    false_alarm: np.ndarray  # per test run: an alarm while healthy (before its onset)
    detected: np.ndarray  # per faulted test run: an alarm at or after its onset
    probabilities: np.ndarray  # (n, K) of the hypotheses, nan where no alarm
    isolated: np.ndarray  # the most probable hypothesis, "none" where no alarm
    budget: pd.DataFrame
    budget_summary: dict

    def false_alarms(self, plan: Design) -> int:
        """False alarms among the healthy test runs."""
        return int(self.false_alarm[plan.healthy].sum())


def scoring(
    campaign: Campaign,
    plan: Design,
    sim: Simulated,
    log: Callable[[str], None] = lambda message: None,
) -> Scores:
    """Add the sensors' noise, fit the detector and isolator to the calibration and signature
    runs, score the test runs and the budget ensembles."""
    cal_measured = measure(sim.calibration, plan.calibration)
    detector = fit_detector(campaign, sim.calibration, cal_measured)
    measured = measure(sim.test, plan.test)
    ind = indicator(campaign, detector, measured, threshold=detector.threshold)
    free = indicator(campaign, detector, measured)  # no restarts: the statistics for the ROC
    healthy = plan.healthy
    det = _detections(campaign, ind, free, np.where(healthy, 0.0, plan.onsets))

    log("isolation")
    cal_r = referenced(cal_measured, detector.mean, detector.baseline)
    isolator = fit_isolator(campaign, plan.grids, sim.signature, cal_r)
    r = referenced(measured, detector.mean, detector.baseline)
    # Healthy runs' false alarms are isolated too: the confusion matrix shows what they mimic.
    alarmed = det["alarmed"]
    probs = np.full((len(plan.labels), len(isolator.kinds)), np.nan)
    probs[alarmed] = isolate(
        campaign, isolator, {c: r[c][alarmed] for c in CHANNELS}, det["alarm_s"][alarmed]
    )
    isolated = np.where(
        alarmed, np.array(isolator.kinds)[np.nan_to_num(probs).argmax(axis=1)], "none"
    )
    budget, budget_summary = uncertainty_budget(campaign, detector, plan.budget, sim.budget)
    return Scores(
        detector=detector,
        isolator=isolator,
        residuals=r,
        free=free["G"],
        detections=det,
        false_alarm=np.where(healthy, det["alarmed"], det["alarm_before"]),
        detected=det["alarmed"] & ~healthy,
        probabilities=probs,
        isolated=isolated,
        budget=budget,
        budget_summary=budget_summary,
    )


def tables(campaign: Campaign, plan: Design, scores: Scores) -> dict[str, Any]:
    """The detection table, ROC, confusion matrix, budget, per-run dataset, the indicator
    bounds' data and the detection delays."""
    healthy, det = plan.healthy, scores.detections
    return {
        "detection": _detection_table(campaign, plan, scores),
        "roc": _roc(
            plan.labels[~healthy],
            plan.magnitudes[~healthy],
            det["statistic"][~healthy],
            det["statistic"][healthy],
            scores.detector.threshold,
        ),
        "confusion": _confusion(plan, scores),
        "budget": scores.budget,
        "runs": _runs_dataset(campaign, plan, scores),
        "bounds": _bounds(campaign, plan, scores),
        "delays": pd.DataFrame(
            {"fault": plan.labels, "magnitude": plan.magnitudes, "delay_s": det["delay_s"]}
        )[scores.detected],
    }


def _detection_table(campaign: Campaign, plan: Design, scores: Scores) -> pd.DataFrame:
    n_test = campaign.healthy.test
    rows = [{
        "fault": "none", "magnitude": 0.0, "replications": n_test,
        "false_alarm_rate": scores.false_alarms(plan) / n_test, "missed_detection_rate": np.nan,
        "detection_delay_mean_s": np.nan, "detection_delay_p95_s": np.nan,
        "isolation_accuracy": np.nan,
    }]  # fmt: skip
    labels, mags, detected = plan.labels, plan.magnitudes, scores.detected
    for spec in campaign.faults:
        for m in spec.magnitudes:
            sel = (labels == spec.type) & (mags == m)
            hit = sel & detected
            delays = scores.detections["delay_s"][hit]
            rows.append({
                "fault": spec.type, "magnitude": m, "replications": int(sel.sum()),
                "false_alarm_rate": float(scores.false_alarm[sel].mean()),
                "missed_detection_rate": float(1.0 - detected[sel].mean()),
                "detection_delay_mean_s": float(delays.mean()) if hit.any() else np.nan,
                "detection_delay_p95_s": float(np.quantile(delays, 0.95)) if hit.any() else np.nan,
                "isolation_accuracy": float((scores.isolated[hit] == spec.type).mean()) if hit.any() else np.nan,
            })  # fmt: skip
    return pd.DataFrame(rows)


def _confusion(plan: Design, scores: Scores) -> pd.DataFrame:
    """True fault against the isolated one (``"none"``: no alarm after the onset)."""
    names = ["none", *scores.isolator.kinds]
    healthy = plan.healthy
    truth = np.where(healthy, "none", plan.labels)
    predicted = np.where(scores.detected | healthy, scores.isolated, "none")
    return pd.crosstab(
        pd.Categorical(truth, categories=names), pd.Categorical(predicted, categories=names),
        rownames=["true"], colnames=["isolated"], dropna=False,
    )  # fmt: skip


def _runs_dataset(campaign: Campaign, plan: Design, scores: Scores) -> xr.Dataset:
    det, detector = scores.detections, scores.detector
    return xr.Dataset(
        {
            "fault": ("run", plan.labels),
            "magnitude": ("run", plan.magnitudes),
            "onset_s": ("run", plan.onsets),
            "false_alarm": ("run", scores.false_alarm),
            "detected": ("run", scores.detected),
            "alarm_s": ("run", det["alarm_s"]),
            "delay_s": ("run", np.where(scores.detected, det["delay_s"], np.nan)),
            "change_s": ("run", det["change_s"]),
            "max_indicator_after_onset": ("run", det["statistic"]),
            "isolated": ("run", scores.isolated),
            "hypothesis_probability": (("run", "hypothesis"), scores.probabilities),
            **{f"healthy_mean_{c}": (f"time_{c}", detector.mean[c]) for c in CHANNELS},
            **{f"healthy_sd_{c}": (f"time_{c}", detector.sd[c]) for c in CHANNELS},
        },
        coords={
            "hypothesis": list(scores.isolator.kinds),
            **{f"time_{c}": campaign.times(c) for c in CHANNELS},
        },
        attrs={
            "threshold": detector.threshold,
            "false_alarm_rate_target": campaign.detector.false_alarm_rate,
        },
    )


def _bounds(campaign: Campaign, plan: Design, scores: Scores) -> dict[str, Any]:
    """Indicator bounds: the healthy test runs' G and residual quantiles, and one faulted run
    of each kind at its largest magnitude."""
    labels, mags, healthy = plan.labels, plan.magnitudes, plan.healthy
    free, r = scores.free, scores.residuals
    examples = {
        kind: int(np.nonzero((labels == kind) & (mags == max(mags[labels == kind])))[0][0])
        for kind in scores.isolator.kinds
    }
    return {
        "ts": campaign.ts,
        "G_healthy_q": np.quantile(free[healthy], [0.5, 0.95, 0.99], axis=0),
        "G_examples": {k: free[i] for k, i in examples.items()},
        "residual_q": {
            c: np.quantile(r[c][healthy], [0.005, 0.025, 0.975, 0.995], axis=0) for c in CHANNELS
        },
        "residual_examples": {k: {c: r[c][i] for c in CHANNELS} for k, i in examples.items()},
        "times": {c: campaign.times(c) for c in CHANNELS},
        "onsets": {k: plan.onsets[i] for k, i in examples.items()},
        "threshold": scores.detector.threshold,
    }


def summary(
    campaign: Campaign,
    model: HealthyModel,
    plan: Design,
    sim: Simulated,
    scores: Scores,
    detection: pd.DataFrame,
    wall_s: float,
) -> dict[str, Any]:
    """The campaign's headline: the false-alarm rate measured against its target, the
    threshold, the largest faults' detection, the uncertainty budget and where each
    uncertainty source came from."""
    n_test, n_fa = campaign.healthy.test, scores.false_alarms(plan)
    far_ci = clopper_pearson(n_fa, n_test)
    detector = scores.detector
    return {
        "false_alarm_rate": {
            "target_per_run": campaign.detector.false_alarm_rate,
            "measured_on_test": n_fa / n_test,
            "ci95": far_ci,
            "test_runs": n_test,
            "calibration_runs": campaign.healthy.calibration,
            "within_target": bool(far_ci[0] <= campaign.detector.false_alarm_rate),
        },
        "threshold": detector.threshold,
        "channel_scale": dict(zip(CHANNELS, detector.scale.tolist(), strict=True)),
        "largest_magnitude_detected_95": _largest_detected(detection),
        "uncertainty_budget": scores.budget_summary,
        "sources": _sources(model),
        "isolation": "posterior probabilities of the fault hypotheses given the window after "
        "the alarm (physics signatures, healthy predictive covariance, magnitudes marginalised)",
        "not_observable": {
            "pwm_frequency_drop": "f acts only in open-loop commutation; the ESC is self-commutated",
            "switch_open row 3": "changes v_ca only, which the motor model does not use",
        },
        "wall_s": wall_s,
        "simulation_s": sim.seconds,
        "replications_simulated": sim.runs,
        "replications_per_s": sim.runs / sim.seconds,
    }


def run_campaign(
    campaign: Campaign,
    model: HealthyModel,
    seed: int = 0,
    log: Callable[[str], None] = lambda message: None,
) -> dict[str, Any]:
    """Run the campaign; return its tables, per-run dataset, figures' data and summary."""
    check_coverage(campaign, model)
    t_start = time.perf_counter()
    plan = design(campaign, model, jax.random.PRNGKey(seed))
    sim = simulation(campaign, plan, log)
    scores = scoring(campaign, plan, sim, log)
    result = tables(campaign, plan, scores)
    wall = time.perf_counter() - t_start
    result["summary"] = summary(campaign, model, plan, sim, scores, result["detection"], wall)
    return result


def _largest_detected(detection: pd.DataFrame) -> dict:
    out = {}
    for kind, rows in detection[detection["fault"] != "none"].groupby("fault", sort=False):
        top = rows.loc[rows["magnitude"].idxmax()]
        out[kind] = {
            "magnitude": float(top["magnitude"]),
            "detection_rate": float(1.0 - top["missed_detection_rate"]),
            "at_least_95_percent": bool(top["missed_detection_rate"] <= 0.05),
            "delay_mean_s": float(top["detection_delay_mean_s"]),
            "delay_p95_s": float(top["detection_delay_p95_s"]),
        }
    return out


def _sources(model: HealthyModel) -> dict:
    names = (*BATTERY_PARAMETERS, *MOTOR_PARAMETERS, *NOISE.values(), "C_q_multiplier", "soc_0")
    out = {n: {"category": get(n).category.value, "from": model.source(n)} for n in names}
    out[JITTER] = {
        "category": Category.INPUT_OPERATIONAL.value,
        "from": "campaign inputs.duty_jitter",
    }
    out["solver_tolerance"] = {"category": Category.METHOD_NUMERICAL.value,
                               "from": f"deviation from a solve at rtol {TIGHT_TOLERANCE:g}"}  # fmt: skip
    return out
