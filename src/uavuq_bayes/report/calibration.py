"""Calibration report pieces: ArviZ diagnostics of a NUTS posterior, ready for a notebook.

Thin wrappers that fix the choices a reader of many reports wants fixed (which variables,
which intervals, figure sizes, number formats and units) so the notebook stays a list of
calls. Every figure is drawn for the report's width (10 in), with labelled axes and units and
its legend outside the data; tables print numbers through :mod:`uavuq_bayes.report.format`.
"""

from __future__ import annotations

import enum
import math

import arviz as az
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.ticker import Formatter, MaxNLocator

from uavuq_bayes.report import format as fmt

WIDTH = 10.0  # in: the report's text width at the figure DPI nbconvert embeds


def parameter_names(idata: az.InferenceData) -> list[str]:
    """Scalar posterior variables (the calibrated parameters and noise scales), without the
    sampler's coordinates (``<name>_z`` beside ``<name>``, e.g. the battery model's); the
    calibrated physics parameters first, in the file's ``calibrated`` order."""
    post = idata.posterior
    scalar = [n for n, var in post.data_vars.items() if set(var.dims) <= {"chain", "draw"}]
    names = [n for n in scalar if not (n.endswith("_z") and n.removesuffix("_z") in post)]
    first = [str(n) for n in np.atleast_1d(idata.attrs.get("calibrated", [])) if str(n) in names]
    return first + [n for n in names if n not in first]


def summary(idata: az.InferenceData) -> pd.DataFrame:
    """ArviZ summary (mean, sd, 90 % HDI, MCSE, bulk/tail ESS, R-hat) of the parameters, one
    row per parameter with its unit, numbers to three significant digits."""
    table = az.summary(idata, var_names=parameter_names(idata), hdi_prob=0.9, round_to="none")
    out = pd.DataFrame(index=pd.Index(table.index, name="parameter"))
    out["unit"] = [fmt.unit(n) or "–" for n in table.index]
    for column in ("mean", "sd", "hdi_5%", "hdi_95%", "mcse_mean"):
        out[column.replace("hdi_", "90 % HDI ")] = table[column].map(fmt.number)
    for column in ("ess_bulk", "ess_tail"):
        out[column.replace("_", " ")] = table[column].map(lambda x: f"{x:.0f}")
    out["R-hat"] = table["r_hat"].map(lambda x: f"{x:.3f}")
    return out


def truth_table(idata: az.InferenceData, truth: dict[str, float]) -> pd.DataFrame:
    """Posterior 5-95 % interval beside the known true value, where the data came with one."""
    rows = []
    for name in parameter_names(idata):
        if name not in truth:
            continue
        draws = idata.posterior[name].values.ravel()
        q05, q50, q95 = np.quantile(draws, [0.05, 0.5, 0.95])
        rows.append(
            {"parameter": name, "unit": fmt.unit(name) or "–", "true": fmt.number(truth[name]),
             "median": fmt.number(q50), "5 %": fmt.number(q05), "95 %": fmt.number(q95),
             "true inside 90 %": "yes" if q05 <= truth[name] <= q95 else "NO"}
        )  # fmt: skip
    return pd.DataFrame(rows).set_index("parameter") if rows else pd.DataFrame()


def _tick_labels(values) -> list[str]:
    """Labels of the ticks ``values`` with as few digits as tell them apart exactly: fixed point
    with one number of decimals (``0.02688, 0.02690``; ``0.0, 0.5, 1.0``), or, where
    :func:`fmt.number` would print a tick in scientific notation, significant digits
    (``1.225e-04, 1.25e-04``)."""
    values = np.asarray(values, dtype=float)
    step = np.min(np.diff(np.sort(values))) if values.size > 1 else 0.0

    def exact(labels):
        back = [float(x) for x in labels]
        return step <= 0 or np.allclose(back, values, rtol=0, atol=1e-3 * step)

    size = np.abs(values[values != 0])
    if size.size and ((size < fmt.FIXED_LOW) | (size >= fmt.FIXED_HIGH)).any():
        candidates = ([fmt.number(v, d) for v in values] for d in range(2, 9))
    else:
        candidates = ([f"{v:.{d}f}" for v in values] for d in range(0, 9))
    for labels in candidates:
        if exact(labels):
            return labels
    return labels


class _TickFormatter(Formatter):
    def format_ticks(self, values):
        return _tick_labels(values)

    def __call__(self, x, pos=None):
        return fmt.number(x)


def _readable_ticks(ax, axis: str = "x", bins: int = 4, rotate: bool = False) -> None:
    """At most ``bins`` ticks on ``axis`` labelled by :func:`_tick_labels`: no offset text
    floating over the panel above, no ``1e-5`` multiplier to read off the corner."""
    target = ax.xaxis if axis == "x" else ax.yaxis
    target.set_major_locator(MaxNLocator(bins))
    target.set_major_formatter(_TickFormatter())
    if rotate:
        ax.tick_params(axis=axis, labelrotation=30)


def plot_trace_and_rank(idata: az.InferenceData):
    """Trace (density per chain, draws) and rank plots, each panel titled with its unit."""
    names = parameter_names(idata)
    axes = az.plot_trace(idata, var_names=names, compact=True, figsize=(WIDTH, 1.9 * len(names)))
    for row, name in zip(np.atleast_2d(axes), names, strict=True):
        for ax in row:
            ax.set_title(fmt.with_unit(name), fontsize=9)
            ax.tick_params(labelsize=7)
        _readable_ticks(row[0], "x")
        _readable_ticks(row[1], "y", bins=3)
        row[0].set_yticks([])
        row[1].set_xlabel("draw", fontsize=8)
    plt.tight_layout()
    columns = min(4, len(names))
    rows = math.ceil(len(names) / columns)
    axes = az.plot_rank(idata, var_names=names, grid=(rows, columns), figsize=(WIDTH, 2.4 * rows))
    for ax, name in zip(np.ravel(axes), names, strict=False):
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("rank (all chains)", fontsize=8)
        ax.set_ylabel("chain", fontsize=8)
        ax.tick_params(labelsize=7)
    plt.tight_layout()


def plot_pair_and_energy(idata: az.InferenceData):
    """Pair plot with divergences marked (marginals on the diagonal), then the energy plot."""
    names = parameter_names(idata)
    size = min(1.6 * len(names) + 1.0, 14.0)
    stats = idata.sample_stats if "sample_stats" in idata.groups() else {}
    axes = az.plot_pair(
        idata, var_names=names, kind="scatter", divergences="diverging" in stats, marginals=True,
        figsize=(size, size), scatter_kwargs={"alpha": 0.2}, textsize=8,
    )  # fmt: skip
    axes = np.atleast_2d(axes)
    for i, row in enumerate(axes):
        for j, ax in enumerate(row):
            if ax is None or ax.figure is None or not ax.get_visible():
                continue  # arviz removes the upper triangle
            ax.tick_params(labelsize=6)
            if i == len(axes) - 1:
                ax.set_xlabel(fmt.with_unit(names[j]), fontsize=7)
            if j == 0:  # the top-left panel is a marginal: no value axis to name
                ax.set_ylabel(fmt.with_unit(names[i]) if i > 0 else "", fontsize=7)
            _readable_ticks(ax, "x", bins=3, rotate=True)
            if i == j:
                ax.set_yticks([])
            else:
                _readable_ticks(ax, "y", bins=3)
    if "energy" in stats:
        ax = az.plot_energy(idata, figsize=(7, 3.2))
        handles, labels = ax.get_legend_handles_labels()
        ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
                  frameon=False)  # fmt: skip
        ax.set_xlabel("energy minus its mean (nats)", fontsize=8)
        ax.set_yticks([])
        plt.tight_layout()


class Informed(enum.Enum):
    """What the data taught about a parameter, from its contraction ``c``."""

    LEARNED = "learned"  # c >= 0.5: the posterior is less than half as spread as the prior
    WEAKLY = "weakly informed"  # 0.1 <= c < 0.5
    NOT_INFORMED = "not informed by these tests"  # c < 0.1: the prior is still the answer

    @classmethod
    def of(cls, contraction: float) -> Informed:
        if contraction >= 0.5:
            return cls.LEARNED
        if contraction >= 0.1:
            return cls.WEAKLY
        return cls.NOT_INFORMED


def contraction(prior: np.ndarray, posterior: np.ndarray) -> float:
    """``1 - var_post / var_prior`` of the draws (Betancourt 2018, "Calibrating model-based
    inferences"): 1 when the data pinned the parameter down, about 0 when the posterior is the
    prior."""
    return float(1.0 - np.var(posterior) / np.var(prior))


def plot_prior_vs_posterior(idata: az.InferenceData, columns: int = 3):
    """Prior and posterior density of each parameter, one panel each with its unit and its
    contraction ``1 - var_post/var_prior`` in the title; one legend above the panels."""
    names = [n for n in parameter_names(idata) if "prior" in idata.groups() and n in idata.prior]
    if not names:
        return None
    rows = math.ceil(len(names) / columns)
    fig, axes = plt.subplots(
        rows, columns, figsize=(WIDTH, 2.6 * rows + 0.5), squeeze=False, layout="constrained"
    )
    for ax, name in zip(axes.ravel(), names, strict=False):
        prior = np.asarray(idata.prior[name]).ravel()
        post = np.asarray(idata.posterior[name]).ravel()
        lo, hi = np.quantile(np.concatenate([np.quantile(prior, [0.01, 0.99]), post]), [0, 1])
        bins = np.linspace(lo, hi, 60)
        ax.hist(prior, bins=bins, density=True, histtype="stepfilled", color="0.6", alpha=0.5,
                label="prior")  # fmt: skip
        ax.hist(post, bins=bins, density=True, histtype="stepfilled", color="C0", alpha=0.7,
                label="posterior")  # fmt: skip
        c = contraction(prior, post)
        ax.set_title(f"{name}: contraction {c:.2f}\n{Informed.of(c).value}", fontsize=9)
        ax.set_xlabel(fmt.with_unit(name), fontsize=8)
        ax.set_yticks([])
        ax.tick_params(axis="x", labelsize=7)
        _readable_ticks(ax, "x")
    for ax in axes.ravel()[len(names) :]:
        ax.set_visible(False)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside upper center", ncols=2, fontsize=9, frameon=False)
    return fig


def _along(obs, kind: str) -> str | None:
    """The coordinate of a one-dimensional observed variable that labels each point with its
    ``kind`` (``experiment``/``test``, ``time_s``): ``kind`` or ``<site>_<kind>``."""
    for name, coord in obs.coords.items():
        if name not in obs.dims and coord.dims == obs.dims:
            if name == kind or str(name).endswith(f"_{kind}"):
                return str(name)
    return None


def _panels(obs) -> tuple[list[tuple[str, np.ndarray, np.ndarray]], str]:
    """``(experiment, x, flat indices)`` of each experiment of an observed variable, and the x
    axis label. Experiments are the first of two dimensions (``test x time``) or, for points
    on one dimension (ArviZ's pointwise layout), the ``experiment``/``test`` coordinate along
    it, with the ``time_s`` coordinate as x."""
    values = np.arange(obs.size).reshape(obs.shape)
    if obs.ndim == 2:
        exp_dim, x_dim = obs.dims
        x = np.asarray(obs[x_dim]) if x_dim in obs.coords else np.arange(obs.shape[1])
        label = "time (s)" if x_dim == "time" else str(x_dim)
        return [(str(e), x, values[k]) for k, e in enumerate(np.asarray(obs[exp_dim]))], label
    group = (_along(obs, "experiment") or _along(obs, "test")) if obs.ndim == 1 else None
    if group is None:
        dim = obs.dims[0] if obs.dims else "observation"
        return [("all observations", np.arange(obs.size), values.ravel())], (
            f"{dim} (experiments in file order)"
        )
    time = _along(obs, "time_s")
    labels = np.asarray(obs[group]).astype(str)
    panels = []
    for label in dict.fromkeys(labels):
        sel = np.flatnonzero(labels == label)
        x = np.asarray(obs[time])[sel] if time else np.arange(sel.size)
        panels.append((label, x, sel))
    return panels, "time (s)" if time else f"{obs.dims[0]} of the experiment"


# The predictive groups a fit writes, with the group holding the measured values they are
# checked against: the fitted points, or the held-out points the likelihood did not see.
PREDICTIVE_CHECKS = {
    "prior_predictive": ("observed_data", "prior predictive"),
    "posterior_predictive": ("observed_data", "posterior predictive"),
    "predictions": ("predictions_constant_data", "posterior predictive at held-out points"),
}


def plot_predictive_bands(
    idata: az.InferenceData, group: str = "posterior_predictive", max_panels: int = 12
) -> pd.DataFrame | None:
    """Measured data over the 5-95 % band of ``group`` (:data:`PREDICTIVE_CHECKS`): one panel
    per experiment (rows) and observed quantity (columns). Returns the share of points inside
    the band per panel."""
    measured, title = PREDICTIVE_CHECKS[group]
    if group not in idata.groups() or measured not in idata.groups():
        return None
    pred, observed = idata[group], idata[measured]
    names = [n for n in observed.data_vars if n in pred]
    if not names:
        return None
    layout = {name: _panels(observed[name]) for name in names}
    panels = {name: p[:max_panels] for name, (p, _) in layout.items()}
    n_rows = max(len(p) for p in panels.values())
    fig, axes = plt.subplots(
        n_rows, len(names), figsize=(WIDTH, 2.3 * n_rows + 0.6), squeeze=False,
        layout="constrained",
    )  # fmt: skip
    coverage = []
    for col, name in enumerate(names):
        obs = observed[name]
        y_all = obs.values.ravel()
        draws = pred[name].values.reshape(-1, y_all.size)
        for row, (label, x, sel) in enumerate(panels[name]):
            ax = axes[row, col]
            lo, mid, hi = np.quantile(draws[:, sel], [0.05, 0.5, 0.95], axis=0)
            y = y_all[sel]
            ax.fill_between(x, lo, hi, color="C0", alpha=0.3, lw=0, label="90 % predictive band")
            ax.plot(x, mid, color="C0", lw=1, label="predictive median")
            ax.plot(x, y, ".", color="k", ms=1.5, label="observed")
            inside = float(np.mean((y >= lo) & (y <= hi)))
            coverage.append({"quantity": name, "experiment": label, "inside 90 % band": inside})
            ax.set_title(f"{label}: {inside * 100:.1f} % inside", fontsize=9)
            ax.set_ylabel(fmt.column_label(name), fontsize=8)
            ax.tick_params(labelsize=7)
            if row == len(panels[name]) - 1:
                ax.set_xlabel(layout[name][1], fontsize=8)
        for row in range(len(panels[name]), n_rows):
            axes[row, col].set_visible(False)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=3, fontsize=9, frameon=False)
    fig.suptitle(title, fontsize=11)
    table = pd.DataFrame(coverage).pivot(index="experiment", columns="quantity")
    table = table["inside 90 % band"][names].map(fmt.percent)
    table.columns = [f"{fmt.column_label(str(q))}: inside the 90 % band" for q in table.columns]
    return table.loc[list(dict.fromkeys(c["experiment"] for c in coverage))]
