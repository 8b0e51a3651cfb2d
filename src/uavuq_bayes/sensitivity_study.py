"""The global sensitivity analysis the paper leaves to future work (Sections 3.2 and 5): the
models and plots of the workflow step ``sensitivity`` (:mod:`uavuq_bayes.steps.sensitivity`).

Sobol' first- and total-order indices (SALib) of the end-of-discharge time and of the steady
motor speed with respect to the registry's uncertain inputs, each drawn from its registry
prior; and the variance of two forecasts split by uncertainty category (grouped Sobol'
indices, one group per category of Figure 1): the EOD time (model parameters, initial
condition, operational load, numerical error) and Figure 4's voltage at ``t_end`` (initial
condition against the Eq. (2) model-abstraction noise). The step writes ``sensitivity.json``
and ``figures/sobol_*.png``, ``figures/variance_by_category_*.png``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import jax
import jax.numpy as jnp
import matplotlib
import numpy as np
import numpyro.distributions as dist

from uavuq_bayes import inputs, solve
from uavuq_bayes.case_study import DEGRADED, HEALTHY, png_writer, soc_0_distribution
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.uncertainty import distributions, propagation

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# The registry's quantities each model takes as an input.
EOD_INPUTS = ("q_mobile", "R_o", "soc_0", "load_multiplier", "solver_error")
SPEED_INPUTS = ("B", "J", "R_s", "L_M", "k_e", "C_q_multiplier")


def _complete(values: Mapping, defaults: Mapping) -> dict:
    """The sampled ``values`` plus every other model input held at its nominal value."""
    n = len(next(iter(values.values())))
    return {k: np.broadcast_to(values.get(k, v), n) for k, v in defaults.items()}


def eod_model(power_w: float, rtol: float):
    """EOD time (s) at ``power_w`` as a function of the :data:`EOD_INPUTS` (absent: nominal)."""
    nominal = bat.BatteryParams()

    def one(x):
        params = dataclasses.replace(nominal, q_mobile=x["q_mobile"], R_o=x["R_o"])
        load = inputs.ConstantPower(power_w * x["load_multiplier"])
        eod = solve.eod_time(
            params, load, bat.initial_state(params, x["soc_0"]), rtol=rtol, atol=rtol
        )
        return eod * (1.0 + x["solver_error"])

    defaults = {
        "q_mobile": nominal.q_mobile,
        "R_o": nominal.R_o,
        "soc_0": 1.0,
        "load_multiplier": 1.0,
        "solver_error": 0.0,
    }

    def fn(values):
        return {"eod_s": propagation.propagate(one, _complete(values, defaults))}

    return fn


def speed_model(s: Mapping):
    """Steady rotor speed (rad/s) of the averaged powertrain at a fixed supply, as a function of
    the :data:`SPEED_INPUTS`: spin-up from rest, mean speed over the last ``average_s``."""
    nominal = pt.PowertrainParams()
    n_avg = round(s["average_s"] / 0.01)

    def one(x):
        motor = dataclasses.replace(
            nominal.motor, **{k: x[k] for k in ("B", "J", "R_s", "L_M", "k_e")}
        )
        prop = dataclasses.replace(
            nominal.propeller, c_q=nominal.propeller.c_q * x["C_q_multiplier"]
        )
        params = dataclasses.replace(nominal, motor=motor, propeller=prop)
        out = pt.simulate_powertrain(
            params, s["duty"], s["t_end"], dt_save=0.01, supply_voltage=s["supply_voltage_v"]
        )
        speed = out["speed_rad_s"]
        return {"steady": speed[-n_avg:].mean(), "previous": speed[-2 * n_avg : -n_avg].mean()}

    m = nominal.motor
    defaults = {"B": m.B, "J": m.J, "R_s": m.R_s, "L_M": m.L_M, "k_e": m.k_e, "C_q_multiplier": 1.0}
    drift = []  # per call: how far from steady the last window still was (relative)

    def fn(values):
        out = propagation.propagate(one, _complete(values, defaults), chunk_size=s["chunk_size"])
        drift.append(float(np.max(np.abs(out["steady"] - out["previous"]) / out["steady"])))
        return {"steady_speed_rad_s": out["steady"]}

    return fn, drift


def voltage_model(s: Mapping):
    """Figure 4's voltage at ``t_end`` as a function of ``soc_0`` and of the noise path of
    Eq. (2), the latter indexed by ``noise_path`` in [0, 1) (a seed treated as an input, so that
    Sobol' estimators can attribute the variance of the intrinsic noise)."""
    params = bat.BatteryParams()
    load = inputs.ConstantPower(s["power_w"])

    def one(x):
        seed = jnp.floor(x["noise_path"] * 2.0**31).astype(jnp.uint32)
        _, xs = distributions.stochastic_discharge(
            params, load, bat.initial_state(params, x["soc_0"]), jax.random.key(seed),
            sigma_q_sp=math.sqrt(s["sigma2_q_sp"]), sigma_q_bp=math.sqrt(s["sigma2_q_bp"]),
            dt=s["dt"], t_end=s["t_end"], save_every=round(s["t_end"] / s["dt"]),
        )  # fmt: skip
        return bat.voltage(params, xs[-1])

    def fn(values):
        return {"voltage_v": propagation.propagate(one, dict(values), chunk_size=s["chunk_size"])}

    soc_0 = soc_0_distribution(s)
    return fn, {"soc_0": soc_0, "noise_path": dist.Uniform(0.0, 1.0)}


def indices_json(ds) -> dict:
    dim = [d for d in ds.dims if d != "output"][0]
    return {
        str(out): {
            str(label): {
                f: float(ds[f].sel(output=out, **{dim: label}))
                for f in ("S1", "S1_conf", "ST", "ST_conf")
            }
            for label in ds[dim].values
        }
        for out in ds["output"].values
    } | {"n_evaluations": int(ds.attrs["n_evaluations"])}


def bar_png(ds, title: str):
    """S1 and ST with their confidence half-widths as bars, for the first output of ``ds``."""
    dim = [d for d in ds.dims if d != "output"][0]
    labels = [str(v) for v in ds[dim].values]
    fig, ax = plt.subplots(figsize=(max(6, 1.1 * len(labels) + 2), 4), constrained_layout=True)
    x = np.arange(len(labels))
    out = ds["output"].values[0]
    for offset, field, color in ((-0.2, "S1", HEALTHY), (0.2, "ST", DEGRADED)):
        ax.bar(x + offset, ds[field].sel(output=out), 0.4, yerr=ds[f"{field}_conf"].sel(output=out),
               color=color, capsize=3, label=field)  # fmt: skip
    ax.set_xticks(x, labels, rotation=15, ha="right")
    low = min(0.0, float((ds["S1"] - ds["S1_conf"]).min())) - 0.05
    high = max(
        1.0, float((ds["S1"] + ds["S1_conf"]).max()), float((ds["ST"] + ds["ST_conf"]).max())
    )
    ax.set(ylabel="Sobol' index", title=title, ylim=(low, high + 0.05))
    ax.legend()
    return png_writer(fig)
