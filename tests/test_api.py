"""The Python API a notebook calls (``uavuq_bayes.fit``, ``forecast``, ``assess``,
``load_posterior``, ``run_workflow``), on shipped data in a small configuration: the same
checks, files and numbers as the CLI and the workflow steps."""

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import uavuq_bayes as uq
from tests.health.test_diagnosis import TINY
from uavuq_bayes.errors import InputError

DATA = Path(__file__).resolve().parents[1] / "data"
MISSION = DATA / "mission_survey.csv"


def test_importing_the_package_stays_light_and_enables_float64():
    code = (
        "import sys, uavuq_bayes, jax.numpy as jnp\n"
        "heavy = [m for m in ('numpyro', 'arviz', 'pandas', 'matplotlib', 'uavuq_bayes.workflow')"
        " if m in sys.modules]\n"
        "print(heavy, jnp.ones(1).dtype)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[] float64"
    assert {"fit", "forecast", "assess", "load_posterior", "run_workflow"} <= set(dir(uq))


@pytest.fixture(scope="module")
def posterior(tmp_path_factory):
    from tests.posteriors import TINY_BATTERY_FIT, tiny_battery_file

    folder = tmp_path_factory.mktemp("api")
    path = folder / "battery_posterior.nc"
    data = tiny_battery_file(folder)
    idata, gate = uq.fit("battery", [data], path, seed=3, progress=None, **TINY_BATTERY_FIT)
    return path, idata, gate


def test_fit_writes_a_gated_posterior_that_load_posterior_reads_back(posterior):
    path, idata, gate = posterior
    assert not gate.passed  # 60 draws of two chains cannot reach an ESS of 400
    loaded = uq.load_posterior(path)
    assert loaded.posterior.sizes["chain"] == 2 and loaded.posterior.sizes["draw"] == 60
    np.testing.assert_array_equal(loaded.posterior["R_o"], idata.posterior["R_o"])
    assert loaded.attrs["component"] == "battery"
    with pytest.raises(InputError, match="already exists"):
        uq.fit("battery", [DATA / "battery_cc_4a.csv"], path, chains=1, warmup=5, draws=5)
    with pytest.raises(InputError, match="nope.nc: posterior file not found"):
        uq.load_posterior(path.parent / "nope.nc")


def test_forecast_and_the_workflow_step_give_the_same_samples_at_the_same_seed(posterior, tmp_path):
    path = posterior[0]
    ds = uq.forecast(path, MISSION, samples=16, seed=5, out=tmp_path / "f.nc")
    assert ds["eod_s"].sizes == {"sample": 16} and np.isfinite(ds["eod_s"]).all()
    assert (tmp_path / "f.nc").is_file() and (tmp_path / "f.csv").is_file()
    wf = tmp_path / "wf.yaml"
    wf.write_text(textwrap.dedent(f"""\
        name: api
        steps:
          - {{step: forecast, seed: 5, posterior: {path}, profile: {MISSION}, samples: 16}}
        """))  # fmt: skip
    manifest = uq.run_workflow(wf, tmp_path / "run")
    assert manifest["complete"] and manifest["steps"][0]["seed"] == 5
    with xr.open_dataset(tmp_path / "run" / "forecast.nc", engine="h5netcdf") as step:
        np.testing.assert_array_equal(step["eod_s"].values, ds["eod_s"].values)


def test_assess_runs_a_campaign_on_the_fitted_battery(posterior, tmp_path):
    config = tmp_path / "campaign.yaml"
    battery_only = {
        **TINY,
        "faults": [f for f in TINY["faults"] if f["type"] == "battery_resistance"],
    }
    config.write_text(yaml.safe_dump(battery_only))
    result = uq.assess([posterior[0]], tmp_path / "assessment", config=config, seed=1)
    assert (tmp_path / "assessment" / "detection.csv").is_file()
    far = result["summary"]["false_alarm_rate"]
    assert far["test_runs"] == TINY["healthy"]["test"] and 0.0 <= far["measured_on_test"] <= 1.0
