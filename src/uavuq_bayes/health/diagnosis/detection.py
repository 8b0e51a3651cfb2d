"""Detection: baseline-referenced residuals standardised by the healthy spread, two-sided
CUSUMs per channel, and a threshold for a stated false-alarm rate per run."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import jax
import jax.numpy as jnp
import numpy as np
import scipy.stats

from uavuq_bayes.errors import InputError
from uavuq_bayes.health.diagnosis.settings import CHANNELS, Campaign

INDICATOR_BLOCK = 64  # runs per compiled CUSUM call


@dataclasses.dataclass(frozen=True)
class Detector:
    """Residual references, spreads and the calibrated CUSUM threshold (see module docstring)."""

    mean: Mapping[str, np.ndarray]  # healthy predictive mean per channel, (n_samples,)
    sd: Mapping[str, np.ndarray]  # spread of the baseline-referenced residual, (n_samples,)
    baseline: Mapping[str, np.ndarray]  # bool masks of the baseline samples
    monitored: Mapping[str, np.ndarray]  # bool masks of the monitored samples (after baseline)
    kappa: float
    scale: np.ndarray  # (C,)
    threshold: float


def _masks(campaign: Campaign):
    b0, b1 = campaign.baseline_s
    times = {c: campaign.times(c) for c in CHANNELS}
    baseline = {c: (t >= b0 - 1e-9) & (t <= b1 + 1e-9) for c, t in times.items()}
    monitored = {c: t > b1 + 1e-9 for c, t in times.items()}
    return baseline, monitored


def referenced(measured: Mapping[str, np.ndarray], mean, baseline) -> dict[str, np.ndarray]:
    """Residuals ``y - mean``, less their mean over the baseline window."""
    out = {}
    for c in CHANNELS:
        e = measured[c] - mean[c]
        out[c] = e - e[:, baseline[c]].mean(axis=1, keepdims=True)
    return out


def _on_fast_grid(campaign: Campaign, per_channel: Mapping[str, np.ndarray], fill=0.0):
    """Stack channels on the fast grid ``(n, n_fast, C)``, battery samples at their indices."""
    n = per_channel[CHANNELS[0]].shape[0]
    out = np.full((n, campaign.n_fast, len(CHANNELS)), fill, dtype=per_channel[CHANNELS[0]].dtype)
    out[:, :, 0] = per_channel[CHANNELS[0]]
    for j, c in enumerate(CHANNELS[1:], start=1):
        out[:, campaign.slow_index, j] = per_channel[c]
    return out


def cusum(z, mask, kappa, scale, threshold):
    """Two-sided CUSUMs of ``z`` ``(n_t, C)`` where ``mask``; returns per time the indicator
    ``G``, whether it alarmed (then all restart) and the leading excursion's start index."""

    def step(carry, inputs):
        S, start = carry
        k, zk, mk = inputs
        grown = jnp.maximum(0.0, S + jnp.stack([zk - kappa, -zk - kappa], axis=-1))
        new = jnp.where(mk[:, None], grown, S)
        start = jnp.where(mk[:, None] & (S == 0.0) & (new > 0.0), k, start)
        g = new / scale[:, None]
        lead = jnp.argmax(g)
        G = g.reshape(-1)[lead]
        alarm = G > threshold
        return (jnp.where(alarm, 0.0, new), start), (G, alarm, start.reshape(-1)[lead])

    n_t, C = z.shape
    init = (jnp.zeros((C, 2)), jnp.zeros((C, 2), dtype=jnp.int64))
    return jax.lax.scan(step, init, (jnp.arange(n_t), z, mask))[1]


_cusum_batch = jax.jit(jax.vmap(cusum, in_axes=(0, None, None, None, None)))


def indicator(
    campaign: Campaign, detector: Detector, measured, *, scale=None, threshold=np.inf
) -> dict[str, np.ndarray]:
    """``G(t)``, alarms and change-point estimates ``(n, n_fast)`` of measured runs."""
    r = referenced(measured, detector.mean, detector.baseline)
    z = {c: r[c] / detector.sd[c] for c in CHANNELS}
    mask = _on_fast_grid(campaign, {c: detector.monitored[c][None] for c in CHANNELS}, False)[0]
    Z = _on_fast_grid(campaign, z)
    scale = jnp.asarray(detector.scale if scale is None else scale)
    n = len(Z)
    # In blocks of INDICATOR_BLOCK runs (the last one padded): one compilation for any batch.
    Z = np.concatenate([Z, np.zeros((-n % INDICATOR_BLOCK, *Z.shape[1:]))])
    parts = [
        _cusum_batch(Z[i : i + INDICATOR_BLOCK], mask, detector.kappa, scale, threshold)
        for i in range(0, len(Z), INDICATOR_BLOCK)
    ]
    G, alarm, start = (np.concatenate([np.asarray(p[k]) for p in parts])[:n] for k in range(3))
    return {"G": G, "alarm": alarm, "start": start}


def pac_threshold(stats: np.ndarray, alpha: float, confidence: float) -> float:
    """The smallest order statistic of ``N`` healthy run statistics that keeps the false-alarm
    rate at most ``alpha`` with probability ``confidence``.

    For exchangeable runs the rate left above the ``k``-th smallest, ``1 - F(s_(k))``, is
    Beta(N + 1 - k, k) distributed whatever the statistic's distribution ``F``.
    """
    n = len(stats)
    k = np.arange(1, n + 1)
    ok = scipy.stats.beta.cdf(1.0 - alpha, k, n + 1 - k) <= 1.0 - confidence
    if not ok.any():
        raise InputError(
            f"{n} calibration runs cannot bound a false-alarm rate of {alpha:g} with "
            f"confidence {confidence:g}"
        )
    return float(np.sort(stats)[k[ok][0] - 1])


def _reference(campaign: Campaign, clean, measured, rows) -> Detector:
    """A detector (no scale, no threshold yet) referenced to the calibration runs ``rows``:
    the predictive mean of their clean channels, the spread of their referenced residuals."""
    baseline, monitored = _masks(campaign)
    mean = {c: clean[c][rows].mean(axis=0) for c in CHANNELS}
    r = referenced({c: measured[c][rows] for c in CHANNELS}, mean, baseline)
    sd = {c: np.maximum(r[c].std(axis=0, ddof=1), 1e-300) for c in CHANNELS}
    return Detector(mean, sd, baseline, monitored, campaign.detector.cusum_drift, np.ones(len(CHANNELS)),
                    np.inf)  # fmt: skip


def fit_detector(campaign: Campaign, clean, measured) -> Detector:
    """The detector of the calibration runs: references from all of them; channel scales and
    threshold (a false-alarm rate per run of ``false_alarm_rate``, :func:`pac_threshold`) from
    statistics cross-fitted over two folds, each fold's runs scored against the other fold's
    references. Scored against references that include it, a run would look too healthy (its
    own noise is in the spread) and the threshold would come out low."""
    n, C = campaign.healthy.calibration, len(CHANNELS)
    folds = [np.arange(n) % 2 == k for k in range(2)]
    cross = [_reference(campaign, clean, measured, ~fold) for fold in folds]

    def scored(scale):
        out = np.empty(n)
        for fold, detector in zip(folds, cross, strict=True):
            rows = {c: measured[c][fold] for c in CHANNELS}
            out[fold] = indicator(campaign, detector, rows, scale=scale)["G"].max(axis=1)
        return out

    alone = [scored(np.where(np.arange(C) == j, 1.0, np.inf)) for j in range(C)]
    scale = np.median(np.stack(alone, axis=1), axis=0)
    threshold = pac_threshold(
        scored(scale), campaign.detector.false_alarm_rate, campaign.detector.confidence
    )
    full = _reference(campaign, clean, measured, np.ones(n, dtype=bool))
    return dataclasses.replace(full, scale=scale, threshold=threshold)
