"""`uavuq fit battery`: bad data and bad parameter files refused with exit code 2 before any
sampling; what a fit holds fixed comes from the parameter file, never from a data manifest;
the saved posterior is one ArviZ's pointwise tools understand."""

import json
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from uavuq_bayes import datasets
from uavuq_bayes.cli import app
from uavuq_bayes.errors import InputError
from uavuq_bayes.inference.calibrate import calibrate

DATA = Path(__file__).resolve().parents[2] / "data"
runner = CliRunner()


def test_fit_battery_on_a_file_with_a_nan_exits_2_naming_the_row_and_writes_nothing(tmp_path):
    frame = pd.read_csv(DATA / "battery_cc_2a.csv").head(50)
    frame.loc[7, "voltage_v"] = float("nan")
    bad = tmp_path / "bad.csv"
    frame.to_csv(bad, index=False)
    out = tmp_path / "post.nc"
    result = runner.invoke(app, ["fit", "battery", "--data", str(bad), "--out", str(out)])
    assert result.exit_code == 2
    assert "row 8: column 'voltage_v'" in result.output and str(bad) in result.output
    assert not out.exists()


def test_fit_battery_on_a_motor_file_exits_2_naming_the_missing_column(tmp_path):
    bad = tmp_path / "motor.csv"
    pd.DataFrame({"time_s": [0.0, 1.0], "duty": [0.5, 0.5]}).to_csv(bad, index=False)
    result = runner.invoke(
        app, ["fit", "battery", "--data", str(bad), "--out", str(tmp_path / "p.nc")]
    )
    assert result.exit_code == 2 and "missing column 'current_a'" in result.output


def cut(tmp_path: Path, name: str, rows: int = 400) -> Path:
    """The first ``rows`` of a shipped discharge, as a lone file (no manifest beside it)."""
    path = tmp_path / name
    pd.read_csv(DATA / name).head(rows).to_csv(path, index=False)
    return path


def test_a_fit_never_reads_the_manifest_beside_its_data(tmp_path):
    from uavuq_bayes.inference import problems

    lone = tmp_path / "lone"
    lone.mkdir()
    shutil.copy(DATA / "battery_cc_2a.csv", lone)
    beside = problems.battery([DATA / "battery_cc_2a.csv"])
    alone = problems.battery([lone / "battery_cc_2a.csv"])
    assert not any(k.startswith("true_") for k in beside.attrs)
    assert beside.attrs == alone.attrs
    # The manifest's true t_diffusion (7.42e6) is not the default (7e6) the fit holds.
    assert json.loads(beside.attrs["fixed_parameters"])["t_diffusion"] == 7e6


@pytest.fixture(scope="module")
def beside_and_alone(tmp_path_factory):
    """The suite's small battery fit (the first 400 s of the 2 A discharge) beside a manifest
    naming its truth, and as a lone copy: the two posterior files."""
    from tests.posteriors import TINY_BATTERY_FIT, tiny_battery_file

    folder = tmp_path_factory.mktemp("beside_and_alone")
    path = tiny_battery_file(folder / "beside")
    entry = yaml.safe_load((DATA / "MANIFEST.yaml").read_text())["files"]["battery_cc_2a.csv"]
    (path.parent / "MANIFEST.yaml").write_text(yaml.safe_dump({"files": {path.name: entry}}))
    assert datasets.manifest_entry(path)["true_parameters"]["t_diffusion"] == 7.42e6
    lone = tiny_battery_file(folder / "lone")
    outs = folder / "beside.nc", folder / "alone.nc"
    for data, out in zip((path, lone), outs, strict=True):
        calibrate("battery", [data], out, seed=2, **TINY_BATTERY_FIT)
    return outs


def test_the_same_data_beside_its_manifest_or_alone_give_the_same_posterior(beside_and_alone):
    import arviz as az

    a, b = (az.from_netcdf(path) for path in beside_and_alone)
    for name in ("q_mobile", "R_o", "sigma_v"):
        np.testing.assert_array_equal(a.posterior[name].values, b.posterior[name].values)


def test_the_shipped_params_file_sets_what_the_fit_holds_fixed():
    from uavuq_bayes.inference import problems

    fixed = problems.battery_fixed(DATA / "battery_params.yaml")
    assert float(fixed.t_diffusion) == 7.42e6 and float(fixed.q_mobile) == 7600.0


def test_the_current_sensors_noise_is_a_setting_of_the_params_file(tmp_path):
    """``sensors: sigma_i`` (A), the datasheet's, not calibrated; 10 mA (the shipped files'
    sensor) without it; 0 leaves the current error out of the likelihood."""
    from uavuq_bayes.inference import problems
    from uavuq_bayes.probabilistic import battery as pb

    path = [DATA / "battery_cc_2a.csv"]
    default = problems.battery(path, DATA / "battery_params.yaml")
    assert default.attrs["sigma_i"] == pb.SIGMA_I == 0.01
    params = tmp_path / "cell.yaml"
    for sigma_i in (0.0, 0.02):
        params.write_text(f"battery:\n  t_diffusion: 7420000.0\nsensors:\n  sigma_i: {sigma_i}\n")
        problem = problems.battery(path, params)
        assert problem.attrs["sigma_i"] == sigma_i and "sigma_i" not in problem.var_names
        ratio = problem.data["data"].K_i / default.data["data"].K_i.clip(1e-300)
        assert np.allclose(ratio[default.data["data"].mask], (sigma_i / 0.01) ** 2, rtol=1e-12)
    assert problems.battery_fixed(params) == problems.battery_fixed(DATA / "battery_params.yaml")


@pytest.mark.parametrize(
    "content, message",
    [
        ("battery:\n  t_difusion: 7.0e6\n", "unknown key 't_difusion'"),
        ("battery:\n  t_diffusion: fast\n", "t_diffusion: input should be a valid number"),
        ("battery:\n  t_diffusion: -1.0\n", "t_diffusion: input should be greater than 0"),
        ("battery:\n  x_p_max: 0.3\n", "x_n_max must exceed 1 - x_p_max"),
        ("R_o: 0.1\n", "'R_o' is calibrated by the fit"),
        ("sensors:\n  sigma_i: -0.01\n", "sigma_i: input should be greater than or equal to 0"),
        ("sensors:\n  sigma_v: 0.004\n", "unknown key 'sigma_v'"),
    ],
)
def test_a_bad_params_file_is_one_line_naming_file_and_key_and_nothing_is_written(
    tmp_path, content, message
):
    params = tmp_path / "cell.yaml"
    params.write_text(content)
    out = tmp_path / "post.nc"
    with pytest.raises(InputError) as err:
        calibrate("battery", [DATA / "battery_cc_2a.csv"], out, params=params)
    assert message in str(err.value) and str(params) in str(err.value)
    assert "\n" not in str(err.value) and not out.exists()


def test_arviz_pointwise_tools_run_on_a_saved_battery_posterior(beside_and_alone):
    """Needs one log-likelihood term per filter block (BlockKalman.log_prob with the blocks as
    its batch shape); with one joint term per draw az.loo sees a single observation."""
    import arviz as az
    import matplotlib

    matplotlib.use("Agg")
    out = beside_and_alone[1]
    idata = az.from_netcdf(out)
    assert idata.posterior["q_mobile"].attrs["uncertainty"] == "model_parameter"
    assert set(idata.constant_data["current_a"].dims) == {"experiment", "sample"}
    assert set(idata.observed_data["voltage_v"].coords) >= {"experiment", "time_s"}
    loo = az.loo(idata, var_name="voltage_v", pointwise=True)
    assert loo.n_data_points > 1 and np.isfinite(loo.pareto_k.values).all()
    assert np.isfinite(az.loo_pit(idata, y="voltage_v")).all()
    az.plot_ppc(idata, var_names=["voltage_v"], num_pp_samples=10)
    az.plot_trace(idata, var_names=["q_mobile", "R_o"])
