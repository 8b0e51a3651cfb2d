"""The OCV stage of a new-cell fit on cells the project's model did not make (PyBaMM's DFN).

For each shipped PyBaMM cell: the conjugate OCV posterior of :mod:`uavuq_bayes.probabilistic.ocv`
from its C/20 test and the relaxed ends of its pulse-train rests, the number of Redlich–Kister
terms and the mole-fraction window chosen by held-out error (interior tenths of the charge
range). Reported: the residual on the data, the held-out error, the error of the fitted OCV
against the DFN's equilibrium OCV (the truth, from the parameter set: the benchmark may read it,
the fit does not), and the same representation fitted to that noise-free-but-for-4-mV truth
curve alone. The last also for a flat-OCV chemistry (LFP, ``Prada2013``), which is not shipped.

    PYTHONPATH=src .venv/bin/python benchmarks/bench_new_cell.py

With ``--forecast``: the whole new-cell fit instead, per cell, as the user runs it (``uavuq fit
battery --data ocv --data cc_1c --data pulses``, 4 chains, its wall time and gate; the
per-parameter contraction), then ``uavuq forecast eod`` of the cell's survey mission against
the DFN's end of discharge on that mission (``eod_true_s`` of its flight in the manifest: the
benchmark reads it, the fit and the forecast do not).

    PYTHONPATH=src .venv/bin/python benchmarks/bench_new_cell.py --forecast [--warmup 500] [--dir D]
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from _common import machine, table

from uavuq_bayes import datasets
from uavuq_bayes.datagen.battery import BATTERY_SENSOR_NOISE
from uavuq_bayes.probabilistic import ocv

DATA = Path(__file__).resolve().parents[1] / "data"
CELLS = {"marquis2019": "Marquis2019", "ecker2015": "Ecker2015"}
TERMS = (4, 6, 8, 10, 12, 13, 14, 16)
WINDOWS = tuple(ocv.Window(0.4, e) for e in (0.85, 0.9, 0.95, 0.99, 0.999))


def true_ocv(parameter_set: str, charge_c: np.ndarray) -> np.ndarray:
    """The DFN's equilibrium OCV (V) after ``charge_c`` (C) from full charge, and its window's
    charge (C): PyBaMM's electrode state-of-health stoichiometries, T = 298.15 K."""
    import inspect

    import pybamm

    values = pybamm.ParameterValues(parameter_set)
    x_0, x_100, y_100, y_0 = pybamm.lithium_ion.get_min_max_stoichiometries(values)
    param = pybamm.LithiumIonParameters()
    q_n = 3600.0 * values.evaluate(param.n.Q_init)
    q_p = 3600.0 * values.evaluate(param.p.Q_init)

    def ocp(name, sto):
        f = values[name]
        args = (pybamm.Vector(sto),)
        if len(inspect.signature(f).parameters) > 1:
            args += (pybamm.Scalar(298.15),)
        return values.process_symbol(f(*args)).evaluate().ravel()

    x = np.clip(x_100 - charge_c / q_n, x_0, x_100)
    y = np.clip(y_100 + charge_c / q_p, y_100, y_0)
    return ocp("Positive electrode OCP [V]", y) - ocp("Negative electrode OCP [V]", x)


def window_charge_c(parameter_set: str) -> float:
    from uavuq_bayes.datagen.pybamm import CELLS as SHIPPED
    from uavuq_bayes.datagen.pybamm import Cell, capacity_between_cut_offs_ah

    cell = next((c for c in SHIPPED if c.parameter_set == parameter_set), None)
    cell = cell or Cell(parameter_set.lower(), parameter_set, "", (1.0, 2.0), 0)
    return 3600.0 * capacity_between_cut_offs_ah(cell)


def truth_points(parameter_set: str, seed: int, n: int = 800) -> ocv.OcvPoints:
    """The equilibrium OCV over the whole window, relaxed, with 4 mV noise."""
    capacity = window_charge_c(parameter_set)
    q = np.linspace(0.0, capacity, n)
    v = true_ocv(parameter_set, q)
    v = v + np.random.default_rng(seed).normal(0.0, BATTERY_SENSOR_NOISE["sigma_v"], n)
    return ocv.OcvPoints(q, v, np.full(n, 298.15), np.zeros(n, bool), capacity)


def relaxed(points: ocv.OcvPoints) -> ocv.OcvPoints:
    return ocv.OcvPoints(
        points.charge_c, points.voltage_v, points.temperature_k,
        np.zeros_like(points.loaded), points.capacity_c,
    )  # fmt: skip


def curve_sd(fit: ocv.OcvPosterior, points: ocv.OcvPoints, cov: np.ndarray) -> float:
    """Median over the points of the posterior sd (mV) of the OCV curve (the coefficients
    themselves are confounded: the Redlich–Kister terms span a constant, as U_0p does)."""
    X, _ = ocv.design(relaxed(points), fit.window, fit.terms, fit.negative)
    return 1e3 * float(np.median(np.sqrt(np.einsum("ij,jk,ik->i", X, cov, X))))


def main() -> None:
    rows, truth_rows = [], []
    start = time.perf_counter()
    for name, parameter_set in CELLS.items():
        low = datasets.load_battery(DATA / f"pybamm_{name}_ocv.csv")
        pulses = datasets.load_battery(DATA / f"pybamm_{name}_pulses.csv")
        points = ocv.ocv_points(low, pulses)
        fit, scores = ocv.select(points, TERMS, WINDOWS)
        rest = points.subset(~points.loaded)
        # The fitted OCV (eta removed) against the DFN's equilibrium OCV along the C/20 test.
        curve = fit.predict(relaxed(points))
        error = curve - true_ocv(parameter_set, points.charge_c)
        share = points.charge_c / points.capacity_c
        middle = (share > 0.05) & (share < 0.95)
        sd = np.sqrt(np.diag(fit.cov))
        rows.append([
            name, points.charge_c.size, rest.charge_c.size, fit.terms, fit.window.x_empty,
            f"{ocv.rms_mv(fit, points):.1f}", f"{ocv.rms_mv(fit, rest):.1f}",
            f"{scores[(fit.window, fit.terms)]:.1f}", f"{1e3 * np.sqrt(np.mean(error**2)):.1f}",
            f"{1e3 * np.sqrt(np.mean(error[middle] ** 2)):.1f}",
            f"{1e3 * np.max(np.abs(error)):.0f}",
            f"{1e3 * fit.mean[1]:.1f} +- {1e3 * sd[1]:.1f}", f"{1e3 * fit.sigma_v:.1f}",
            f"{fit.residual_lag1:.3f}",
            f"{curve_sd(fit, points, fit.cov):.2f} / "
            f"{curve_sd(fit, points, fit.as_prior().cov):.2f}",
        ])  # fmt: skip
    for k, parameter_set in enumerate((*CELLS.values(), "Prada2013")):
        points = truth_points(parameter_set, seed=100 + k)
        fit, scores = ocv.select(points, TERMS, WINDOWS)
        truth_rows.append([
            parameter_set, fit.terms, fit.window.x_empty, f"{ocv.rms_mv(fit, points):.1f}",
            f"{scores[(fit.window, fit.terms)]:.1f}",
        ])  # fmt: skip
    wall = time.perf_counter() - start
    print(f"\n{machine()}; {wall:.0f} s; terms {TERMS}, x_empty {[w.x_empty for w in WINDOWS]}, "
          "x_full 0.4\n")  # fmt: skip
    print(table(
        ["cell", "points", "relaxed", "K", "x_empty", "rms all (mV)", "rms relaxed (mV)",
         "held-out (mV)", "vs true OCV rms (mV)", "same, 5-95 % (mV)", "max (mV)", "eta (mV)",
         "sigma (mV)", "residual lag-1 rho", "OCV sd iid / inflated (mV)"], rows,
    ))  # fmt: skip
    print("\nThe representation alone: fitted to the true equilibrium OCV plus 4 mV noise\n")
    print(table(["parameter set", "K", "x_empty", "rms (mV)", "held-out (mV)"], truth_rows))


def fit_and_forecast(
    cell: str, out_dir: Path, *, warmup: int, draws: int, samples: int, reuse: bool = False
):
    """One cell: the fit's wall time, gate and contraction; the forecast against the truth.
    ``reuse``: a ``<cell>.nc`` already in ``out_dir`` is read, not fitted again (its fit time
    is then reported as "reused", its gate as the file records it)."""
    import jax
    import yaml

    from uavuq_bayes import parallel
    from uavuq_bayes.health import posterior_forecast, prognosis
    from uavuq_bayes.inference.calibrate import calibrate
    from uavuq_bayes.load_models import read_mission
    from uavuq_bayes.report.summary import read_fit

    parallel.use_host_devices(4)
    paths = [DATA / f"pybamm_{cell}_{k}.csv" for k in ("ocv", "cc_1c", "pulses")]
    out = out_dir / f"{cell}.nc"
    if reuse and out.is_file():
        fit = read_fit(out, {})
        verdict = "passed" if fit.gate_passed else "failed: " + "; ".join(fit.failures)
        fit_time = "reused"
    else:
        start = time.perf_counter()
        _, gate = calibrate("battery", paths, out, warmup=warmup, draws=draws, force=True)
        fit_time = f"{time.perf_counter() - start:.0f}"
        verdict = gate.message().removeprefix("diagnostics gate ")
    fitted, params = posterior_forecast.read_posterior(out)
    mission = read_mission(DATA / f"mission_survey_{cell}.csv")
    k_draws, k_forecast = jax.random.split(jax.random.key(0))
    draws_ = prognosis.posterior_draws(fitted, samples, k_draws)
    start = time.perf_counter()
    eod = prognosis.forecast_eod(params, mission, draws_, k_forecast)["eod_s"].values
    forecast_s = time.perf_counter() - start
    manifest = yaml.safe_load((DATA / "MANIFEST.yaml").read_text())["files"]
    truth = float(manifest[f"pybamm_{cell}_flight.csv"]["eod_true_s"])
    q05, q50, q95 = np.quantile(eod, [0.05, 0.5, 0.95])
    row = [cell, fit_time, verdict,
           f"{truth:.1f}", f"{q50:.1f}", f"{100 * (q50 / truth - 1):+.2f}",
           f"[{q05:.0f}, {q95:.0f}]", "yes" if q05 <= truth <= q95 else "**no**",
           f"{forecast_s:.0f}"]  # fmt: skip
    taught = [[cell, p.name, f"{p.posterior_mean:.5g} +- {p.posterior_sd:.2g}",
               f"{p.prior_sd:.3g}", f"{p.contraction:.2f}", p.informed.value]
              for p in read_fit(out, {}).parameters]  # fmt: skip
    return row, taught


def forecast_main(argv) -> None:
    import argparse
    import os
    import tempfile

    ap = argparse.ArgumentParser()
    ap.add_argument("--forecast", action="store_true")
    ap.add_argument("--warmup", type=int, default=1000)
    ap.add_argument("--draws", type=int, default=1000)
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--cells", nargs="+", default=list(CELLS))
    ap.add_argument("--dir", type=Path, help="where the fits go; a <cell>.nc there is reused")
    args = ap.parse_args(argv)
    rows, taught = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for cell in args.cells:
            row, t = fit_and_forecast(cell, args.dir or Path(tmp), warmup=args.warmup,
                                      draws=args.draws, samples=args.samples,
                                      reuse=args.dir is not None)  # fmt: skip
            rows.append(row)
            taught += t
            print(row, flush=True)
    print(
        f"\n{machine()}; load average {os.getloadavg()[0]:.1f} at the end; 4 chains x "
        f"({args.warmup} warm-up + {args.draws} draws); {args.samples} forecast samples\n"
    )
    print(table(["cell", "fit (s)", "gate", "DFN EOD (s)", "median (s)", "error (%)",
                 "90 % interval (s)", "holds it", "forecast (s)"], rows))  # fmt: skip
    print()
    print(table(["cell", "parameter", "posterior", "prior sd", "contraction", "the data"], taught))


if __name__ == "__main__":
    import sys

    if "--forecast" in sys.argv:
        forecast_main(sys.argv[1:])
    else:
        main()
