"""Isolation: posterior probabilities of the fault hypotheses from the physics' signatures and
the healthy predictive covariance."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
import scipy.linalg
import scipy.special

from uavuq_bayes.health import faults
from uavuq_bayes.health.diagnosis.settings import CHANNELS, Campaign, FaultEntry

N_SIGNATURE_MAGNITUDES = 12
# Largest signature magnitude of a bounded fault, as a fraction of its bound: a 99 % capacity
# fade empties the cell within the horizon, where the solver then took a million steps (one
# such lane held its vmapped chunk for half an hour); 90 % leaves it most of its charge.
SIGNATURE_BOUND_FRACTION = 0.9
N_ISOLATION_WINDOWS = 6


@dataclasses.dataclass(frozen=True)
class Isolator:
    """Fault signatures of the nominal model and the healthy calibration residuals."""

    kinds: tuple[str, ...]
    magnitudes: np.ndarray  # (K, J) grid marginalised over
    response: Mapping[str, np.ndarray]  # channel -> (K, J, n_samples): faulted - healthy
    onset: float  # s, onset of the signature runs
    calibration: Mapping[str, np.ndarray]  # channel -> (N_cal, n_samples) referenced residuals


def magnitude_grid(spec: FaultEntry) -> np.ndarray:
    """Log-spaced magnitudes from a quarter of the smallest to twice the largest (in range:
    at most :data:`SIGNATURE_BOUND_FRACTION` of a bounded fault's bound)."""
    kind = faults.KINDS[spec.type]
    high = 2.0 * max(spec.magnitudes)
    if math.isfinite(kind.max_magnitude):
        high = min(high, max(max(spec.magnitudes), SIGNATURE_BOUND_FRACTION * kind.max_magnitude))
    return np.geomspace(min(spec.magnitudes) / 4.0, high, N_SIGNATURE_MAGNITUDES)


def signature_faults(campaign: Campaign) -> tuple[np.ndarray, list[faults.Fault]]:
    """The magnitude grids ``(K, J)`` and the runs that give the signatures: healthy first,
    then every hypothesis on its grid, onset at the end of the baseline window."""
    onset = campaign.baseline_s[1]
    grids = np.stack([magnitude_grid(s) for s in campaign.faults])
    runs = [faults.healthy()] + [
        spec.fault(m, onset)
        for spec, grid in zip(campaign.faults, grids, strict=True)
        for m in grid
    ]
    return grids, runs


def fit_isolator(campaign: Campaign, grids: np.ndarray, clean, calibration) -> Isolator:
    """The isolator from the nominal model's (posterior means, nominal inputs) clean channels
    of the :func:`signature_faults` runs and the calibration runs' referenced residuals."""
    K, J = grids.shape
    response = {c: (clean[c][1:] - clean[c][:1]).reshape(K, J, -1) for c in CHANNELS}
    kinds = tuple(s.type for s in campaign.faults)
    return Isolator(kinds, grids, response, campaign.baseline_s[1], calibration)


def _cumsum(x: np.ndarray) -> np.ndarray:
    """Cumulative sums along the last axis with a leading 0: window sums are differences."""
    return np.concatenate([np.zeros((*x.shape[:-1], 1)), np.cumsum(x, axis=-1)], axis=-1)


def isolate(campaign: Campaign, isolator: Isolator, residuals, alarm_s) -> np.ndarray:
    """Posterior probabilities ``(n, K)`` of the fault hypotheses of runs that alarmed at
    ``alarm_s``, from their referenced ``residuals`` up to ``isolation_window_s`` after it.

    The data are each channel's residual means over :data:`N_ISOLATION_WINDOWS` equal windows
    from the end of the baseline to the decision time. Hypothesis ``k`` with magnitude ``m``
    and onset ``tau`` (any battery sample time before the alarm) predicts the signature run's
    response shifted to ``tau``; the covariance is the calibration runs' over the same windows.
    Magnitude and onset are marginalised with uniform weights.
    """
    K, J = isolator.magnitudes.shape
    start = campaign.baseline_s[1]
    period = 1.0 / campaign.sensors.battery_hz
    response = {c: _cumsum(isolator.response[c]) for c in CHANNELS}
    calibration = {c: _cumsum(isolator.calibration[c]) for c in CHANNELS}
    probs = np.zeros((len(alarm_s), K))
    for i, alarm in enumerate(alarm_s):
        decision = min(alarm + campaign.detector.isolation_window_s, campaign.horizon_s)
        edges = np.linspace(start, decision, N_ISOLATION_WINDOWS + 1)
        onsets = np.arange(start, alarm + 1e-9, period)
        data, cal, mean = [], [], []
        for c in CHANNELS:
            times = campaign.times(c)
            lo = np.searchsorted(times, edges[:-1] + 1e-9)
            hi = np.searchsorted(times, edges[1:] + 1e-9)
            count = np.maximum(hi - lo, 1)
            run = _cumsum(residuals[c][i])
            data.append((run[hi] - run[lo]) / count)
            cal.append((calibration[c][:, hi] - calibration[c][:, lo]) / count)
            # Sample shift of each hypothesised onset against the signature runs' onset.
            shift = np.round((onsets - isolator.onset) / (times[1] - times[0])).astype(int)
            hi_s = np.maximum(hi[None, :] - shift[:, None], 0)
            lo_s = np.maximum(lo[None, :] - shift[:, None], 0)
            r = response[c]  # (K, J, n + 1)
            mean.append((r[:, :, hi_s] - r[:, :, lo_s]) / count)  # (K, J, onsets, windows)
        data = np.concatenate(data)
        cal = np.concatenate(cal, axis=1)
        mean = np.concatenate(mean, axis=-1).reshape(-1, len(data))
        cov = np.cov(cal, rowvar=False)
        ridge = 1e-9 * np.trace(cov) / len(cov) + 1e-300  # windows without samples
        chol = np.linalg.cholesky(cov + ridge * np.eye(len(cov)))
        white = scipy.linalg.solve_triangular(chol, (data[None, :] - mean).T, lower=True)
        log_lik = -0.5 * np.sum(white**2, axis=0).reshape(K, -1)
        log_post = scipy.special.logsumexp(log_lik, axis=1)
        probs[i] = np.exp(log_post - scipy.special.logsumexp(log_post))
    return probs
