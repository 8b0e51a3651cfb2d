"""Figures of a fault-assessment campaign (:mod:`uavuq_bayes.health.diagnosis`).

ROC curves per fault type (one curve per magnitude, false-alarm rate on healthy test runs),
the isolation confusion matrix, detection delays against magnitude, and the healthy bounds of
the residuals and of the indicator with one faulted run per fault type. Each function writes
one PNG to ``path`` (pass it through :func:`uavuq_bayes.io.atomic_write`).
"""

from __future__ import annotations

import math

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

UNITS = {"speed_rad_s": "rad/s", "battery_voltage_v": "V", "battery_current_a": "A"}
LABELS = {
    "speed_rad_s": "speed",
    "battery_voltage_v": "pack voltage",
    "battery_current_a": "battery current",
}


def _grid(n: int, width: float = 3.6, height: float = 3.2):
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False,
                             constrained_layout=True)  # fmt: skip
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, axes.flat


def _save(fig, path) -> None:
    fig.savefig(path, format="png", dpi=120)
    plt.close(fig)


def plot_roc(roc: pd.DataFrame, path, *, false_alarm_rate: float, n_healthy: int) -> None:
    """Detection rate against false-alarm rate as the threshold moves; the dot on each curve is
    the calibrated threshold, the dashed line the target false-alarm rate. A false-alarm rate of
    0 (none in ``n_healthy`` runs) is drawn at ``0.5 / n_healthy``."""
    kinds = list(dict.fromkeys(roc["fault"]))
    fig, axes = _grid(len(kinds))
    floor = 0.5 / n_healthy
    for ax, kind in zip(axes, kinds, strict=False):
        rows = roc[roc["fault"] == kind]
        for i, (m, curve) in enumerate(rows.groupby("magnitude")):
            color = plt.cm.viridis(i / max(1, rows["magnitude"].nunique() - 1))
            far = np.maximum(curve["false_alarm_rate"], floor)
            ax.step(far, curve["detection_rate"], where="post", color=color, label=f"m = {m:g}")
            at = curve.iloc[(curve["threshold_over_operating"] - 1.0).abs().argmin()]
            ax.plot(max(at["false_alarm_rate"], floor), at["detection_rate"], "o", color=color)
        ax.axvline(false_alarm_rate, color="0.4", ls="--", lw=1)
        ax.set(xscale="log", xlim=(floor, 1.0), ylim=(-0.02, 1.02), title=kind,
               xlabel="false-alarm rate per run", ylabel="detection rate")  # fmt: skip
        ax.legend(fontsize=8, loc="lower right")
    _save(fig, path)


def plot_confusion(confusion: pd.DataFrame, path) -> None:
    """Rows: the true condition; columns: the isolated one ("none": no alarm). Shares of each
    row, with the counts written in the cells."""
    counts = confusion.to_numpy()
    shares = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1)
    labels = [str(c) for c in confusion.columns]
    fig, ax = plt.subplots(
        figsize=(1.1 * len(labels) + 3, 0.8 * len(labels) + 2), constrained_layout=True
    )
    im = ax.imshow(shares, cmap="Blues", vmin=0.0, vmax=1.0)
    for (i, j), n in np.ndenumerate(counts):
        ax.text(j, i, f"{n}\n{shares[i, j]:.0%}", ha="center", va="center", fontsize=8,
                color="white" if shares[i, j] > 0.6 else "black")  # fmt: skip
    ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
    ax.set_yticks(range(len(labels)), [str(r) for r in confusion.index])
    ax.set(
        xlabel="isolated as", ylabel="true condition", title="Isolation (all magnitudes, onsets)"
    )
    fig.colorbar(im, ax=ax, label="share of the row")
    _save(fig, path)


def plot_delays(delays: pd.DataFrame, detection: pd.DataFrame, path) -> None:
    """Detection delays (s) of the detected runs, per fault type against magnitude; at the top of each
    panel, in red, the share of the replications detected (``detection``: the detection.csv table)."""
    kinds = list(dict.fromkeys(detection["fault"][detection["fault"] != "none"]))
    fig, axes = _grid(max(1, len(kinds)))
    for ax, kind in zip(axes, kinds, strict=False):
        rows = delays[delays["fault"] == kind]
        table = detection[detection["fault"] == kind]
        mags = list(table["magnitude"])
        data = [rows.loc[rows["magnitude"] == m, "delay_s"].to_numpy() for m in mags]
        ax.boxplot(data, tick_labels=[f"{m:g}" for m in mags], whis=(5, 95), showfliers=False)
        for k, d in enumerate(data, start=1):
            jitter = 0.15 * (np.random.default_rng(k).random(len(d)) - 0.5)
            ax.plot(np.full(len(d), k) + jitter, d, ".", color="C0", alpha=0.4, ms=3)
        ax.set(yscale="log", title=kind, xlabel="magnitude", ylabel="detection delay (s)")
        ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        for k, missed in enumerate(table["missed_detection_rate"], start=1):
            # Inside the top of the panel, clear of its title.
            ax.annotate(f"{1 - missed:.0%}", (k, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(0, -3), textcoords="offset points", ha="center", va="top",
                        fontsize=8, color="C3")  # fmt: skip
    fig.suptitle("Detection delay of the detected runs (share detected at the top of each panel)")
    _save(fig, path)


def plot_indicator_bounds(bounds: dict, path) -> None:
    """Healthy 95 % and 99 % bands of each channel's baseline-referenced residual and of the
    indicator ``G``, against one faulted run per fault type (dotted: its onset)."""
    channels = list(bounds["residual_q"])
    fig, axes = plt.subplots(len(channels) + 1, 1, figsize=(9, 2.3 * (len(channels) + 1)),
                             sharex=True, constrained_layout=True)  # fmt: skip
    colors = {k: f"C{i + 1}" for i, k in enumerate(bounds["residual_examples"])}
    for ax, c in zip(axes, channels, strict=False):
        t, q = bounds["times"][c], bounds["residual_q"][c]
        ax.fill_between(t, q[0], q[3], color="0.85", label="healthy 99 %")
        ax.fill_between(t, q[1], q[2], color="0.7", label="healthy 95 %")
        for kind, r in bounds["residual_examples"].items():
            ax.plot(t, r[c], color=colors[kind], lw=0.7, label=kind)
        ax.set_ylabel(f"{LABELS.get(c, c)}\nresidual ({UNITS.get(c, '')})")
    ax = axes[-1]
    t, q = bounds["ts"], bounds["G_healthy_q"]
    ax.fill_between(t, 0, q[2], color="0.85", label="healthy 99 %")
    ax.fill_between(t, 0, q[1], color="0.7", label="healthy 95 %")
    for kind, g in bounds["G_examples"].items():
        ax.plot(t, g, color=colors[kind], lw=0.8, label=kind)
    ax.axhline(bounds["threshold"], color="k", ls="--", lw=1, label="threshold")
    for kind, onset in bounds["onsets"].items():
        for a in axes:
            a.axvline(onset, color=colors[kind], ls=":", lw=0.8)
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set(ylim=(0.0, None), ylabel="indicator G", xlabel="time (s)")
    # Above the panels, off the residuals.
    fig.legend(*axes[0].get_legend_handles_labels(), loc="outside upper center", ncol=4, fontsize=7)
    _save(fig, path)
