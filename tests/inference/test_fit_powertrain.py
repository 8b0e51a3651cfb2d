"""`uavuq fit powertrain`: bad stand files and wrong --prior files refused with exit code 2
before any sampling, nothing written; the block design of a stand test; component posteriors
summarised on the log scale and refused where that summary would misstate them."""

from pathlib import Path

import arviz as az
import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from uavuq_bayes.cli import app
from uavuq_bayes.errors import InputError
from uavuq_bayes.inference import component_prior
from uavuq_bayes.physics import stand_blocks as sb

DATA = Path(__file__).resolve().parents[2] / "data"
STEPS = DATA / "powertrain_stand_steps.csv"
runner = CliRunner()


def _fit(tmp_path, *args):
    out = tmp_path / "pt.nc"
    result = runner.invoke(app, ["fit", "powertrain", *args, "--out", str(out)])
    return result, out


def test_fit_powertrain_on_a_stand_file_without_thrust_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "no_thrust.csv"
    pd.read_csv(STEPS).head(200).drop(columns="thrust_n").to_csv(bad, index=False)
    result, out = _fit(tmp_path, "--data", str(bad))
    assert result.exit_code == 2
    assert "missing column 'thrust_n'" in result.output and str(bad) in result.output
    assert not out.exists()


def test_fit_powertrain_with_a_throttle_above_1_exits_2_naming_the_row(tmp_path):
    frame = pd.read_csv(STEPS).head(200)
    frame.loc[120, "throttle"] = 1.2
    bad = tmp_path / "throttle.csv"
    frame.to_csv(bad, index=False)
    result, out = _fit(tmp_path, "--data", str(bad))
    assert result.exit_code == 2
    assert "row 121: column 'throttle'" in result.output and str(bad) in result.output
    assert not out.exists()


def _posterior(path: Path, component: str, names, n=400, seed=0) -> Path:
    rng = np.random.default_rng(seed)
    draws = {
        k: np.exp(rng.normal(np.log(1e-3 * (j + 1)), 0.05, (2, n))) for j, k in enumerate(names)
    }
    idata = az.from_dict(posterior=draws)
    idata.attrs["component"] = component
    idata.to_netcdf(str(path))
    return path


@pytest.mark.parametrize(
    ("component", "names", "says"),
    [
        ("powertrain", ("B", "R_s"), "component 'powertrain' cannot be a prior"),
        ("motor", ("B", "J"), "a motor posterior without R_s, L_M, k_e"),
    ],
)
def test_fit_powertrain_with_a_wrong_component_prior_exits_2_and_writes_nothing(
    tmp_path, component, names, says
):
    prior = _posterior(tmp_path / "other.nc", component, names)
    result, out = _fit(tmp_path, "--data", str(STEPS), "--prior", str(prior))
    assert result.exit_code == 2, result.output
    assert says in result.output and str(prior) in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


def test_prior_is_refused_for_the_component_fits(tmp_path):
    prior = _posterior(tmp_path / "b.nc", "battery", ("q_mobile", "R_o"))
    result = runner.invoke(app, ["fit", "motor", "--data", str(DATA / "motor_spinup_a_d030.csv"),
                                 "--out", str(tmp_path / "m.nc"), "--prior", str(prior)])  # fmt: skip
    assert result.exit_code == 2 and "--prior is for the powertrain fit only" in result.output


def test_component_prior_is_the_log_scale_mean_and_covariance_of_the_draws(tmp_path):
    path = _posterior(tmp_path / "b.nc", "battery", ("q_mobile", "R_o"), n=2000)
    names, loc, cov, record = component_prior.combine([path])
    idata = az.from_netcdf(str(path))
    logs = np.log(np.stack([idata.posterior[n].values.ravel() for n in names]))
    assert names == ("q_mobile", "R_o")
    np.testing.assert_allclose(loc, logs.mean(axis=1), rtol=1e-12)
    np.testing.assert_allclose(cov, np.cov(logs), rtol=1e-12)
    assert "battery" in record[0]


def test_component_prior_refuses_a_posterior_far_from_normal_on_the_log_scale(tmp_path):
    rng = np.random.default_rng(1)
    # Two separated modes: the normal summary's median sits between them, where no draw is.
    modes = np.where(rng.random((2, 1000)) < 0.5, -3.0, 3.0) + 0.1 * rng.normal(size=(2, 1000))
    draws = {"q_mobile": 7400 * np.exp(0.01 * modes), "R_o": 0.12 * np.exp(0.01 * modes)}
    idata = az.from_dict(posterior=draws)
    idata.attrs["component"] = "battery"
    path = tmp_path / "bimodal.nc"
    idata.to_netcdf(str(path))
    with pytest.raises(InputError, match="not near-normal on the log scale"):
        component_prior.read(path)


def test_two_posteriors_of_one_component_are_refused(tmp_path):
    a = _posterior(tmp_path / "a.nc", "battery", ("q_mobile", "R_o"))
    b = _posterior(tmp_path / "b.nc", "battery", ("q_mobile", "R_o"), seed=1)
    with pytest.raises(InputError, match="a second battery posterior"):
        component_prior.combine([a, b])


def test_blocks_cut_runs_of_one_throttle_with_the_change_sample_alone():
    # Row 0 at rest; then 3 samples at 0.2, 25 at 0.5, 12 at 0.0.
    throttle = np.concatenate([[0.0], np.full(3, 0.2), np.full(25, 0.5), np.zeros(12)])
    d = sb.blocks(throttle, 0.01, 10)
    counts = np.asarray(d.count).astype(int).tolist()
    assert counts == [1, 2, 1, 10, 10, 4, 1, 10, 1]
    assert np.asarray(d.start).tolist() == [1, 2, 4, 5, 15, 25, 29, 30, 40]
    assert np.asarray(d.seg_first_block).tolist() == [0, 2, 6]
    np.testing.assert_array_equal(np.asarray(d.seg_prev), [0.0, 0.2, 0.5])
    # Every sample in exactly one block, each block of one throttle.
    assert sum(counts) == throttle.size - 1
    for s, c, u in zip(np.asarray(d.start), counts, np.asarray(d.throttle), strict=True):
        assert np.all(throttle[s : s + c] == u)
    values = np.arange(throttle.size, dtype=float)
    assert sb.block_means(values, d)[3] == pytest.approx(np.mean(values[5:15]))
