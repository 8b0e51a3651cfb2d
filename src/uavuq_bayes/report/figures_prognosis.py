"""Figures of end-of-discharge forecasts (:mod:`uavuq_bayes.health.prognosis`).

The voltage fan with the EOD distribution beneath it, and the α-λ plot of a profile of
predictions (Saxena et al. 2010). Each function writes one PNG to ``path`` (pass it through
:func:`uavuq_bayes.io.atomic_write`).
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _save(fig, path) -> None:
    fig.savefig(path, format="png", dpi=120)
    plt.close(fig)


def fan_bands(ds, v_eod: float, levels=(0.05, 0.25, 0.5, 0.75, 0.95)) -> np.ndarray:
    """Quantiles ``(len(levels), time)`` of the voltage over every sample, those past their
    EOD counted as at the cut-off ``v_eod`` (V)."""
    t = np.asarray(ds["time"], dtype=float)
    v = np.asarray(ds["voltage_v"], dtype=float)
    eod = np.asarray(ds["eod_s"], dtype=float)
    stopped = t[None, :] >= eod[:, None]
    return np.quantile(np.where(stopped | np.isnan(v), v_eod, v), levels, axis=0)


def plot_forecast_fan(ds, path, *, v_eod: float = 3.0, eod_true: float | None = None) -> None:
    """What happened to every sample, on one time axis: the voltage fan, the share still
    flying, and the EOD histogram.

    The fan's quantile bands (5-95 %, 25-75 %, median) count a sample past its EOD as at the
    cut-off ``v_eod`` (V): the bands then hold every sample at every time, and the lower band
    meets the cut-off once 5 % of the samples have stopped. The survival curve is the share of
    samples whose EOD is still ahead (P(mission completed) where it crosses the mission's end).
    The time axis runs to the last EOD; the mission's end and, where known, the true EOD are
    marked on every panel.
    """
    t = np.asarray(ds["time"], dtype=float)
    eod = np.asarray(ds["eod_s"], dtype=float)
    finite = eod[np.isfinite(eod)]
    n = eod.size
    t_pred = float(ds.attrs["t_pred_s"])
    t_end = float(ds.attrs["mission_end_s"])
    q = fan_bands(ds, v_eod)
    right = max(finite.max() if finite.size else t[-1], t_end)
    right = min(t[-1], right + 0.03 * (right - t_pred))
    fig, (ax_v, ax_s, ax_e) = plt.subplots(
        3, 1, figsize=(7.5, 7.5), sharex=True, height_ratios=(3, 1.3, 1.3), constrained_layout=True
    )
    ax_v.fill_between(t, q[0], q[4], color="C0", alpha=0.2, lw=0, label="5-95 %")
    ax_v.fill_between(t, q[1], q[3], color="C0", alpha=0.35, lw=0, label="25-75 %")
    ax_v.plot(t, q[2], color="C0", lw=1.5, label="median")
    ax_v.axhline(v_eod, color="C3", ls="--", lw=1, label=f"cut-off V_EOD = {v_eod:g} V")
    ax_v.set_ylabel("terminal voltage (V)")
    ax_v.set_title(
        f"EOD forecast from t = {t_pred:.0f} s, {n} samples (a sample past its EOD counts as at "
        f"cut-off)\nP(mission completed) = {ds.attrs['p_complete']:.2f}",
        fontsize=10,
    )
    grid = np.linspace(t_pred, right, 400)
    flying = 100.0 * (eod[None, :] > grid[:, None]).mean(axis=1)
    ax_s.plot(grid, flying, color="C2", lw=1.5)
    ax_s.set_ylabel("still flying (%)")
    ax_s.set_ylim(-3, 103)
    bins = np.linspace(t_pred, right, 61)
    ax_e.hist(finite, bins=bins, color="C0", alpha=0.7)
    ax_e.set_ylabel("EOD (samples)")
    ax_e.set_xlabel("time (s)")
    if finite.size < n:
        ax_e.text(
            0.99, 0.9, f"{n - finite.size} without EOD by {float(ds.attrs.get('t_max_s', t[-1])):.0f} s",
            transform=ax_e.transAxes, ha="right", va="top", fontsize=8,
        )  # fmt: skip
    for ax in (ax_v, ax_s, ax_e):
        ax.axvline(t_end, color="0.3", ls=":", lw=1, label="mission end")
        if eod_true is not None:
            ax.axvline(eod_true, color="k", lw=1.2, label="true EOD")
    ax_e.set_xlim(t_pred, right)
    # Above the panels, off the bands and the cut-off line.
    fig.legend(*ax_v.get_legend_handles_labels(), loc="outside upper center", ncol=4, fontsize=8)
    _save(fig, path)


def plot_alpha_lambda(
    t_pred, rul_samples, eol_true: float, path, *, alpha: float = 0.2, level: float = 0.9
) -> None:
    """α-λ plot: the true remaining life ``EoL - t``, the cone ``(1 ± α) r*``, and each
    prediction's median with its central ``level`` interval."""
    t_pred = np.asarray(t_pred, dtype=float)
    rul = np.asarray(rul_samples, dtype=float)
    tail = (1 - level) / 2
    lo, med, hi = np.quantile(rul, [tail, 0.5, 1 - tail], axis=-1)
    fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
    t = np.linspace(t_pred[0], eol_true, 100)
    r_true = eol_true - t
    ax.fill_between(
        t, (1 - alpha) * r_true, (1 + alpha) * r_true, color="0.85", label=f"α = {alpha:g} cone"
    )
    ax.plot(t, r_true, color="k", lw=1.2, label="true remaining time")
    ax.errorbar(
        t_pred, med, yerr=[med - lo, hi - med], fmt="o", color="C0", capsize=3,
        label=f"forecast median, {100 * level:.0f} % interval",
    )  # fmt: skip
    ax.set_xlabel("prediction time t (s)")
    ax.set_ylabel("remaining flight time (s)")
    ax.set_title("α-λ plot")
    ax.legend(fontsize=8)
    _save(fig, path)
