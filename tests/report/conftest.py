"""A small run folder, written by the library's own writers, for the report tests.

A posterior with prior and posterior draws (one parameter the data pin down, one they leave at
its prior), a forecast whose samples come from a known distribution, the assessment files of a
fault campaign and a manifest with a step blocked by a failed gate and one run on it. Building
it takes no sampling, so the tests that read it stay fast.
"""

import json

import arviz as az
import numpy as np
import pandas as pd
import pytest
import xarray as xr

from uavuq_bayes.health import prognosis
from uavuq_bayes.inference import nuts

MISSION_END_S = 2000.0


def write_posterior(path, *, gate_passed: bool, failures=(), rng=None, data_files=()):
    """A motor-like posterior: ``k_e`` narrowed by the data, ``R_s`` still at its prior, and a
    posterior-predictive check of two tests (``test x time``)."""
    rng = rng or np.random.default_rng(0)
    k_e_prior = 0.027 * np.exp(0.2 * rng.standard_normal((1, 400)))
    r_s_prior = 0.086 * np.exp(0.3 * rng.standard_normal((1, 400)))
    posterior = {
        "k_e": 0.0269 + 2e-5 * rng.standard_normal((2, 100)),
        "R_s": 0.086 * np.exp(0.3 * rng.standard_normal((2, 100))),
    }
    times = np.linspace(0.0, 0.5, 40)
    speed = np.stack([600 * (1 - np.exp(-times / 0.05)), 900 * (1 - np.exp(-times / 0.05))])
    observed = speed + rng.standard_normal(speed.shape)
    predictive = speed + rng.standard_normal((1, 80, *speed.shape))
    idata = az.from_dict(
        posterior=posterior,
        prior={"k_e": k_e_prior, "R_s": r_s_prior},
        observed_data={"speed_rad_s": observed},
        posterior_predictive={"speed_rad_s": predictive},
        sample_stats={"diverging": np.zeros((2, 100), bool), "energy": rng.normal(0, 1, (2, 100))},
        coords={"test": ["spinup_d030", "spinup_d050"], "time": times},
        dims={"speed_rad_s": ["test", "time"]},
    )
    idata.attrs.update(
        component="motor",
        calibrated=["k_e", "R_s"],
        data_files=[str(p) for p in data_files] or ["/machine/that/made/it/spinup_d030.csv"],
        gate_passed=int(gate_passed),
        gate_failures=list(failures) or ["none"],
    )
    nuts.write(idata, path)
    return path


def write_forecast(run, rng):
    """``forecast.nc`` and ``forecast.csv`` through :func:`prognosis.write_forecast`, with
    ``soc_at_end`` and ``charge_left_c`` rows as the forecast adds them at the profile's end."""
    eod = rng.normal(2100.0, 120.0, 300)
    times = np.linspace(0.0, 3000.0, 50)
    voltage = 4.1 - (1.1 * times / eod[:, None])
    voltage[voltage < 3.0] = np.nan
    ds = xr.Dataset(
        {"eod_s": ("sample", eod), "remaining_s": ("sample", eod),
         "voltage_v": (("sample", "time"), voltage)},
        coords={"sample": np.arange(eod.size), "time": times},
        attrs={"t_pred_s": 0.0, "mission_end_s": MISSION_END_S,
               "p_complete": float(np.mean(eod > MISSION_END_S)),
               "profile": "/machine/that/made/it/mission_survey.csv"},
    )  # fmt: skip
    prognosis.write_forecast(ds, run / "forecast.nc")
    table = pd.read_csv(run / "forecast.csv")
    rows = []
    for name, x in (("soc_at_end", rng.uniform(0.02, 0.2, 300)),
                    ("charge_left_c", rng.normal(800.0, 150.0, 300))):  # fmt: skip
        q05, median, q95 = np.quantile(x, [0.05, 0.5, 0.95])
        rows.append({"quantity": name, "mean": x.mean(), "median": median, "q05": q05, "q95": q95})
    pd.concat([table, pd.DataFrame(rows)]).to_csv(
        run / "forecast.csv", index=False, float_format="%.9g"
    )


def write_assessment(run):
    """``assessment/summary.json`` and ``detection.csv`` in the columns the campaign writes."""
    folder = run / "assessment"
    folder.mkdir()
    rows = [
        {"fault": "none", "magnitude": 0.0, "replications": 24, "false_alarm_rate": 1 / 24,
         "missed_detection_rate": np.nan, "detection_delay_mean_s": np.nan,
         "detection_delay_p95_s": np.nan, "isolation_accuracy": np.nan},
        {"fault": "switch_open", "magnitude": 0.3, "replications": 6, "false_alarm_rate": 0.0,
         "missed_detection_rate": 1 / 6, "detection_delay_mean_s": 0.0421,
         "detection_delay_p95_s": 0.0713, "isolation_accuracy": 0.8},
        {"fault": "battery_resistance", "magnitude": 0.5, "replications": 6,
         "false_alarm_rate": 0.0, "missed_detection_rate": 0.5, "detection_delay_mean_s": 1.25,
         "detection_delay_p95_s": 2.0, "isolation_accuracy": 1.0},
    ]  # fmt: skip
    pd.DataFrame(rows).to_csv(folder / "detection.csv", index=False)
    summary = {"false_alarm_rate": {
        "target_per_run": 0.1, "measured_on_test": 1 / 24, "ci95": [0.00105, 0.2112],
        "test_runs": 24, "calibration_runs": 22, "within_target": True,
    }}  # fmt: skip
    (folder / "summary.json").write_text(json.dumps(summary))


def write_manifest(run):
    steps = [
        {"id": "motor", "step": "fit", "seed": 1, "wall_s": 12.5, "outputs": ["motor_posterior.nc"],
         "fingerprint": "a", "result": {"posterior": "motor_posterior.nc"}, "skipped": False},
        {"id": "assess", "step": "assess", "seed": 2, "wall_s": 0.0, "outputs": [],
         "fingerprint": "b", "result": None, "skipped": False, "blocked_by": "motor"},
        {"id": "forecast", "step": "forecast", "seed": 3, "wall_s": 3.0,
         "outputs": ["forecast.nc"], "fingerprint": "c", "result": {}, "skipped": False,
         "ran_on_failed_gate": "motor"},
    ]  # fmt: skip
    (run / "manifest.json").write_text(json.dumps({"workflow": "small", "steps": steps}))


@pytest.fixture(scope="session")
def small_run(tmp_path_factory):
    run = tmp_path_factory.mktemp("small") / "run"
    run.mkdir()
    rng = np.random.default_rng(7)
    write_posterior(
        run / "motor_posterior.nc",
        gate_passed=False,
        failures=["R_s: r_hat 1.05 > 1.01", "(sampler): 3 divergent transitions"],
        rng=rng,
    )
    # gate.json says passed; the posterior file the report shows says otherwise.
    (run / "gate.json").write_text(json.dumps({"motor": {"passed": True, "failures": []}}))
    write_forecast(run, rng)
    write_assessment(run)
    write_manifest(run)
    return run
