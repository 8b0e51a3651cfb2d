"""The paper's case study (Section 4, Figures 4-8): one function per figure.

``figureN(settings, key, save)`` draws the figure through ``save`` and returns the numbers
behind it. The workflow step ``paper_figures`` (:mod:`uavuq_bayes.steps.paper_figures`, whose
settings hold the paper's numbers; ``workflows/paper_case_study.yaml`` spells them out) writes
them as ``figures/fig4a_...png`` .. ``fig8_...png`` and ``summary.json``. The sensitivity study
that follows it in that workflow is :mod:`uavuq_bayes.sensitivity_study`.

Figure 4's initial spread: the paper's ``V0 ~ N(4.6, 0.316)`` lies above the voltage of the
18650 cell at full charge (4.19 V), and even its relative spread (7 %) would need states of
charge spread over most of [0, 1]. The initial condition is therefore made by sampling the
initial state of charge, ``soc_0 ~ TruncatedNormal(loc, scale)`` on [0, 1] (the registry's
``soc_0``), and the resulting ``V0`` mean and spread are reported next to the paper's.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import jax
import matplotlib
import numpy as np
import numpyro.distributions as dist
import scipy.stats

from uavuq_bayes import inputs
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import esc
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.report import figures_esc
from uavuq_bayes.uncertainty import distributions, propagation, taxonomy

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HEALTHY, DEGRADED = "C0", "C1"  # the paper's blue and dashed orange
RPM = 60.0 / (2.0 * math.pi)  # rad/s -> rev/min

# A figure is written by save(name, writer): writer(tmp_path) draws it; its result is returned.
Save = Callable[[str, Callable[[Path], Any]], Any]


def png_writer(fig) -> Callable[[Path], None]:
    """A writer that saves the matplotlib figure ``fig`` as PNG and closes it."""

    def write(path: Path) -> None:
        fig.savefig(path, format="png", dpi=120)
        plt.close(fig)

    return write


def figure_saver(write: Callable[[str, Callable[[Path], None]], Any]) -> Save:
    """``save`` writing ``figures/<name>.png`` with ``write(relative_path, writer)`` (a
    workflow step's :meth:`~uavuq_bayes.workflow.StepContext.write`), returning what the
    figure's writer returned."""

    def save(name: str, writer: Callable[[Path], Any]):
        result = []
        write(f"figures/{name}.png", lambda tmp: result.append(writer(tmp)))
        return result[0]

    return save


# --------------------------------------------------------------------------- figure 4


def soc_0_distribution(s: Mapping) -> dist.Distribution:
    """Figure 4's initial state of charge (see the module docstring)."""
    return dist.TruncatedNormal(s["soc_0_loc"], s["soc_0_scale"], low=0.0, high=1.0)


def figure4(s: Mapping, key: jax.Array, save: Save):
    """Eq. (2): Monte Carlo voltage paths at constant power (4a) and the KDE at t_end (4b)."""
    params = bat.BatteryParams()
    soc_0 = soc_0_distribution(s)
    ds = propagation.battery_ensemble(
        params, inputs.ConstantPower(s["power_w"]), key, s["n_samples"], soc_0=soc_0,
        sigma_q_sp=math.sqrt(s["sigma2_q_sp"]), sigma_q_bp=math.sqrt(s["sigma2_q_bp"]),
        dt=s["dt"], t_end=s["t_end"], chunk_size=s["chunk_size"],
    )  # fmt: skip
    t = ds["time"].values
    v = ds["voltage"].values
    v_end = v[:, -1]
    mean, sd = float(v_end.mean()), float(v_end.std(ddof=1))
    grid = np.linspace(v_end.min() - sd, v_end.max() + sd, 400)
    density = propagation.kde(v_end, grid, s["kde_bandwidth"])
    gauss = scipy.stats.norm.pdf(grid, mean, sd)

    fig_a, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    shown = min(s["paths_shown"], v.shape[0])
    ax.plot(t, v[:shown].T, lw=0.6, alpha=0.6)
    ax.plot(t, v.mean(axis=0), color="k", lw=1.8, label="mean")
    ax.set(xlabel="time (s)", ylabel="voltage (V)",
           title=f"Eq. (2) at P = {s['power_w']:g} W: {shown} of {v.shape[0]} Monte Carlo paths")  # fmt: skip
    ax.legend()
    fig_b, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.hist(v_end, bins=40, density=True, color="0.85", label="samples")
    ax.plot(grid, density, color=HEALTHY, lw=2, label=f"KDE, bandwidth {s['kde_bandwidth']:g} x sd")
    ax.plot(grid, gauss, color=DEGRADED, ls="--", lw=2, label=f"N({mean:.3f}, {sd:.3f}²)")
    ax.set(
        xlabel=f"voltage at t = {t[-1]:g} s (V)", ylabel="density", title="KDE against a Gaussian"
    )
    ax.legend()

    stats = propagation.summarize(ds[["voltage"]])["voltage"]
    every = max(1, (len(t) - 1) // 10)
    ks = scipy.stats.kstest(v_end, "norm", args=(mean, sd))
    v0 = v[:, 0]
    # Var(q_p) grows by (sigma_sp^2 + sigma_bp^2) t plus the spread the random current adds.
    dq = ds["q_p"].values - ds["q_p"].values[:, :1]
    slope = float(np.polyfit(t, dq.var(axis=0, ddof=1), 1)[0])
    summary = {
        "initial_spread": {
            "method": "initial state of charge sampled: soc_0 ~ TruncatedNormal(loc, scale) on [0, 1]; "
            "the paper's V0 ~ N(4.6, 0.316) is above the cell's full-charge voltage",
            "soc_0": taxonomy.describe(soc_0),
            "paper_V0": {"mean": 4.6, "sd": 0.316},
            "V_full_charge": float(bat.voltage(params, bat.initial_state(params, 1.0))),
            "V0_mean": float(v0.mean()),
            "V0_sd": float(v0.std(ddof=1)),
            "V0_sd_over_mean": float(v0.std(ddof=1) / v0.mean()),
            "paper_sd_over_mean": 0.316 / 4.6,
        },
        "voltage": {
            "time_s": t[::every],
            **{
                name: stats.sel(statistic=name).values[::every]
                for name in stats["statistic"].values
            },
        },
        "at_t_end": {
            "mean": mean,
            "sd": sd,
            "skewness": float(scipy.stats.skew(v_end)),
            "kde_bandwidth_factor": s["kde_bandwidth"],
            "kde_bandwidth_convention": "scipy.stats.gaussian_kde bw_method: kernel sd = "
            "factor x sample sd",
            "kde_kernel_sd_v": s["kde_bandwidth"] * sd,
            "ks_statistic_vs_gaussian": float(ks.statistic),
            "ks_pvalue_vs_gaussian": float(ks.pvalue),
            "l1_distance_kde_gaussian": float(np.trapezoid(np.abs(density - gauss), grid)),
        },
        "q_p_variance_slope_c2_per_s": slope,
        "q_p_variance_slope_from_noise_alone": s["sigma2_q_sp"] + s["sigma2_q_bp"],
    }
    save("fig4a_battery_paths", png_writer(fig_a))
    save("fig4b_voltage_kde", png_writer(fig_b))
    return summary


# --------------------------------------------------------------------------- figures 5, 6


def figure5(s: Mapping, key: jax.Array, save: Save):
    """PWM F_1 and line voltages for f and f* = f_ratio f (drawn by
    :func:`~uavuq_bayes.report.figures_esc.figure_5`), and Eq. (3) paths that lead to f*."""
    f_star = s["f_ratio"] * s["f"]
    signals = save(
        "fig5_pwm_and_line_voltages",
        lambda tmp: figures_esc.figure_5(
            tmp,
            V=s["voltage"],
            duty=s["duty"],
            f=s["f"],
            f_st=s["f_st"],
            f_ratio=s["f_ratio"],
            t_end=s["t_end"],
            n=s["n_points"],
        ),  # fmt: skip
    )
    F_h, v_h = signals["healthy"]["F"], signals["healthy"]["v"]
    F_d, v_d = signals["degraded"]["F"], signals["degraded"]["v"]

    # Eq. (3): a deterministic rate that lowers f to f* by the horizon, with log-normal factors.
    horizon = s["degradation_horizon_s"]
    rate = (s["f"] - f_star) / horizon

    def path(k):
        return distributions.degraded_frequency(
            s["f"], rate, k, sigma_eta=s["sigma_eta"], dt=s["degradation_dt"], t_end=horizon
        )[1]

    fs = np.asarray(jax.vmap(path)(jax.random.split(key, s["degradation_paths"])))
    t_deg = np.arange(fs.shape[1]) * s["degradation_dt"] / 3600.0
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.plot(t_deg, fs.T, lw=0.8, alpha=0.7)
    ax.plot(t_deg, s["f"] - rate * t_deg * 3600.0, color="k", lw=1.8, label="deterministic rate")
    ax.axhline(f_star, color=DEGRADED, ls="--", label=f"f* = {s['f_ratio']:g} f")
    ax.set(
        xlabel="operating time (h)",
        ylabel="f (Hz)",
        title=f"Eq. (3): monotone degradation, sigma_eta = {s['sigma_eta']:g}",
    )
    ax.legend()
    save("fig5_eq3_frequency_degradation", png_writer(fig))

    return {
        "f_hz": s["f"],
        "f_star_hz": f_star,
        "f_st_hz": s["f_st"],
        "F1_time_fraction_differing": float(np.mean(F_h[:, 0] != F_d[:, 0])),
        "F1_duty_mean": {"healthy": float(F_h[:, 0].mean()), "degraded": float(F_d[:, 0].mean())},
        "line_voltage_rms_v": {
            "healthy": np.sqrt((v_h**2).mean(axis=0)),
            "degraded": np.sqrt((v_d**2).mean(axis=0)),
        },
        "rms_difference_v": np.sqrt(((v_h - v_d) ** 2).mean(axis=0)),
        "eq3_degradation": {
            "rate_hz_per_s": rate,
            "final_f_mean": float(fs[:, -1].mean()),
            "final_f_sd": float(fs[:, -1].std(ddof=1)),
            "final_f_min": float(fs[:, -1].min()),
            "final_f_max": float(fs[:, -1].max()),
            "never_increases": bool(np.all(np.diff(fs, axis=1) <= 0.0)),
        },
    }


def figure6(s: Mapping, key: jax.Array, save: Save):
    """Line voltages with the switch of SM(row, col) failed, Eq. (1) element set to 0 (drawn by
    :func:`~uavuq_bayes.report.figures_esc.figure_6`); failure times of the six switches."""
    row, col = s["failed_element"]
    signals = save(
        "fig6_switch_failure",
        lambda tmp: figures_esc.figure_6(
            tmp,
            V=s["voltage"],
            duty=s["duty"],
            f=s["f"],
            f_st=s["f_st"],
            element=(row, col),
            t_end=s["t_end"],
            n=s["n_points"],
        ),  # fmt: skip
    )
    v_h, v_f = signals["healthy"]["v"], signals["faulted"]["v"]
    healthy = np.asarray(esc.HEALTHY_SWITCH_MATRIX)

    # The reliability view: failure times of the six switches under an exponential law.
    rate = s["failure_rate_per_h"] / 3600.0
    law = distributions.ExponentialFailure(rate)
    times = jax.vmap(lambda k: distributions.switch_failure_times(k, law, healthy))(
        jax.random.split(key, s["failure_samples"])
    )
    mission = s["mission_h"] * 3600.0
    any_failed = np.any(np.asarray(times) <= mission, axis=(1, 2))
    n_switches = int(np.count_nonzero(healthy))
    return {
        "failed_element": [row, col],
        "original_value": float(healthy[row - 1, col - 1]),
        "line_voltage_rms_v": {
            "healthy": np.sqrt((v_h**2).mean(axis=0)),
            "failed": np.sqrt((v_f**2).mean(axis=0)),
        },
        "mean_v_ab_plus_v_bc_plus_v_ca": {
            "healthy": float(v_h.sum(axis=1).mean()),
            "failed": float(v_f.sum(axis=1).mean()),
        },
        "reliability": {
            "failure_rate_per_h_per_switch": s["failure_rate_per_h"],
            "switches": n_switches,
            "mission_h": s["mission_h"],
            "p_any_failure_monte_carlo": float(any_failed.mean()),
            "p_any_failure_exact": float(1.0 - distributions.survival(law, mission) ** n_switches),
            "samples": s["failure_samples"],
        },
    }


# --------------------------------------------------------------------------- figures 7, 8


def motor_lognormal(corr: float) -> dist.Distribution:
    """Eq. (4) for ``(B, J)`` with the registry's medians and log-sigmas, log-correlation ``corr``."""
    priors = [taxonomy.get(name).prior() for name in ("B", "J")]
    median = np.exp([float(p.loc) for p in priors])
    sigma = np.array([float(p.scale) for p in priors])
    return distributions.lognormal(median, sigma, None if corr == 0 else [[1.0, corr], [corr, 1.0]])


def figure7(s: Mapping, key: jax.Array, save: Save):
    """Eq. (4): log-normal B and J, samples against the analytic densities."""
    samples = np.asarray(motor_lognormal(s["corr_lnB_lnJ"]).sample(key, (s["n_samples"],)))
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), constrained_layout=True)
    summary = {}
    for j, (name, ax) in enumerate(zip(("B", "J"), axes[:2], strict=True)):
        q = taxonomy.get(name)
        prior = q.prior()
        x = samples[:, j]
        grid = np.linspace(x.min() * 0.8, x.max() * 1.05, 400)
        ax.hist(x, bins=60, density=True, color="0.85", label="samples")
        ax.plot(
            grid,
            np.exp(np.asarray(prior.log_prob(grid))),
            color=HEALTHY,
            lw=2,
            label="log-normal pdf",
        )
        ax.set(xlabel=f"{name} ({q.unit})", ylabel="density")
        ax.set_title(f"{name}: {taxonomy.describe(prior)}", fontsize=9, pad=14)
        ax.ticklabel_format(axis="both", style="sci", scilimits=(-3, 3))
        ax.legend()
        summary[name] = {
            "median_set": float(np.exp(prior.loc)),
            "sigma_ln_set": float(prior.scale),
            "median_sampled": float(np.median(x)),
            "sigma_ln_sampled": float(np.log(x).std(ddof=1)),
            "min": float(x.min()),
            "all_positive": bool(np.all(x > 0)),
        }
    # Eq. (4) lives in log space: there the pair is bivariate normal.
    axes[2].plot(
        np.log(samples[:, 0]), np.log(samples[:, 1]), ".", ms=1.5, alpha=0.4, color=HEALTHY
    )
    axes[2].set(xlabel="ln B", ylabel="ln J", title=f"corr(ln B, ln J) = {s['corr_lnB_lnJ']:g}")
    summary["corr_lnB_lnJ_set"] = s["corr_lnB_lnJ"]
    summary["corr_lnB_lnJ_sampled"] = float(np.corrcoef(np.log(samples).T)[0, 1])
    save("fig7_lognormal_B_J", png_writer(fig))
    return summary


def figure8(s: Mapping, key: jax.Array, save: Save, corr: float):
    """(B.1) spin-up from rest to omega_n for samples of B and J (back-EMF and load neglected)."""
    samples = np.asarray(motor_lognormal(corr).sample(key, (s["n_samples"],)))
    B, J = samples[:, :1], samples[:, 1:]
    omega_n = s["omega_n_rpm"] / RPM
    t = np.linspace(0.0, s["t_end"], s["n_points"])
    omega = np.asarray(mot.mechanical_spin_up(mot.MotorParams(B=B, J=J), omega_n, t[None, :]))
    nominal = mot.MotorParams()
    fig, ax = plt.subplots(figsize=(7, 4.5), constrained_layout=True)
    ax.plot(t, omega.T * RPM, lw=0.8, alpha=0.7)
    ax.plot(
        t,
        np.asarray(mot.mechanical_spin_up(nominal, omega_n, t)) * RPM,
        color="k",
        lw=1.8,
        label="median B, J",
    )
    ax.axhline(s["omega_n_rpm"], color="0.4", ls=":", label=f"omega_n = {s['omega_n_rpm']:g} RPM")
    ax.set(
        xlabel="time (s)",
        ylabel="speed (RPM)",
        title=f"Spin-up for {s['n_samples']} samples of B and J",
    )
    ax.legend(loc="lower right")
    tau = (J / B).ravel()
    t95 = tau * math.log(20.0)  # omega = 0.95 omega_n
    summary = {
        "omega_n_rpm": s["omega_n_rpm"],
        "time_constant_s": {
            "median": float(np.median(tau)),
            "min": float(tau.min()),
            "max": float(tau.max()),
        },
        "t95_s": {
            "median": float(np.median(t95)),
            "min": float(t95.min()),
            "max": float(t95.max()),
        },
        "speed_at_t_end_rpm": {
            "min": float(omega[:, -1].min() * RPM),
            "max": float(omega[:, -1].max() * RPM),
        },
    }
    save("fig8_spin_up", png_writer(fig))
    return summary
