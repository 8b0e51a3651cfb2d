"""The standardised one-step-ahead innovations of a new cell's fit, from its saved posterior:
white N(0, 1) where the model made the data at the posterior's values, and a check that fails
when the model is wrong (the discrepancy left out, an OCV 50 mV off)."""

import dataclasses
from pathlib import Path

import arviz as az
import jax
import numpy as np
import pandas as pd
import pytest

from uavuq_bayes.inference import innovations, nuts, problems
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import new_cell as nc

DATA = Path(__file__).resolve().parents[2] / "data"
T_SP = float(nc.lag_nodes()[0][nc.T_SP_NODES // 2])
TRUTH = {"q_mobile": 3150.0, "R_o": 0.15, "t_diffusion": 2.5e6, "t_sn": 2000.0,
         "sigma_v": 0.008, "sigma_d": 0.008, "ell_d": 600.0}  # fmt: skip


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    """The marquis2019 cell's new-cell problem on the first 80 blocks of its 1C discharge and
    the first 300 of its pulse train (the low-rate test whole)."""
    folder = tmp_path_factory.mktemp("bench")
    paths = [DATA / "pybamm_marquis2019_ocv.csv"]
    for kind, rows in (("cc_1c", 2401), ("pulses", 9001)):
        path = folder / f"pybamm_marquis2019_{kind}.csv"
        pd.read_csv(DATA / path.name).head(rows).to_csv(path, index=False)
        paths.append(path)
    return problems.battery(paths)


def simulate(spec, values: dict, seed: int = 0):
    """Block means drawn from the model's story at ``values`` (``t_sp`` at its middle node),
    and every site's value."""
    priors, data = spec.data["priors"], spec.data["data"]
    theta = priors.ocv_mean + priors.ocv_root @ values["ocv_z"]
    sites = {**values, "U_0p": theta[0], "A_p": bat.FARADAY * theta[1:], "t_sp": T_SP}
    params = dataclasses.replace(spec.data["fixed"], **{n: sites[n] for n in (*nc.CALIBRATED,
                                                                               *nc.OCV)})  # fmt: skip
    mean = nc.block_voltage(params, data, jax.numpy.asarray(sites["soc_0"]))
    noise = (sites[n] for n in nc.NOISE)
    return nc.Discrepancy(mean, *noise, data.blocks).sample(jax.random.key(seed)), sites


def saved(spec, sites: dict, y, path: Path):
    """A posterior file as the fit writes it (six identical draws at ``sites``), read back."""
    names = (*nc.CALIBRATED, *nc.OCV, *nc.NOISE, "soc_0")
    draws = {n: np.broadcast_to(np.asarray(sites[n]), (2, 3, *np.shape(sites[n]))) for n in names}
    idata = nuts.to_inference_data(
        posterior=draws, sample_stats={}, prior={}, log_likelihood={}, posterior_predictive={},
        observed={"voltage_v": np.asarray(y)}, labels=spec.labels,
    )  # fmt: skip
    idata.attrs.update(spec.attrs)
    nuts.write(idata, path)
    return az.from_netcdf(path)


@pytest.fixture(scope="module")
def made(spec):
    soc_0 = np.ones(spec.data["data"].blocks.shape[0])
    return simulate(spec, {**TRUTH, "ocv_z": np.zeros(spec.data["priors"].ocv_mean.size),
                           "soc_0": soc_0})  # fmt: skip


def test_the_innovations_of_data_the_model_made_are_white_standard_normal(spec, made, tmp_path):
    y, sites = made
    z = innovations.innovations(saved(spec, sites, y, tmp_path / "cell.nc"))
    assert z.dims == ("sample", "block") and z.sizes["block"] == np.size(y)
    assert set(np.asarray(z["experiment"]).astype(str)) == set(spec.data["data"].blocks.names)
    values = z.values[0]
    n = values.size
    assert abs(values.mean()) < 4 / np.sqrt(n) and abs(values.var() - 1) < 4 * np.sqrt(2 / n)
    result = innovations.check(z)
    assert result.passed, result.table
    assert list(result.table["blocks"]) == [80, 300]


def test_with_the_discrepancy_left_out_the_check_fails_on_correlated_innovations(
    spec, made, tmp_path
):
    y, sites = made
    off = {**sites, "sigma_d": np.asarray(1e-6)}
    result = innovations.check(innovations.innovations(saved(spec, off, y, tmp_path / "c.nc")))
    assert not result.passed
    assert not result.table["lag-1 autocorrelation ok"].any()
    assert (result.table["lag-1 autocorrelation"] > 0.5).all()


def test_a_wrong_ocv_makes_the_check_fail(spec, made, tmp_path):
    """Data of a cell whose OCV lies 50 mV above the posterior's: the discrepancy takes most
    of it up, but its innovations keep a mean off zero."""
    y, sites = made
    priors = spec.data["priors"]
    shift = np.linalg.solve(priors.ocv_root, np.r_[0.05, np.zeros(priors.ocv_mean.size - 1)])
    high, _ = simulate(spec, {**TRUTH, "ocv_z": shift, "soc_0": sites["soc_0"]})
    result = innovations.check(innovations.innovations(saved(spec, sites, high, tmp_path / "c.nc")))
    assert not result.passed
    assert (result.table["mean"] > 0).all()


def test_a_shipped_cells_posterior_without_its_inputs_is_refused(spec, made, tmp_path):
    y, sites = made
    idata = saved(spec, sites, y, tmp_path / "cell.nc")
    del idata.constant_data
    with pytest.raises(innovations.InputError, match="no constant_data"):
        innovations.innovations(idata)
    assert dataclasses.is_dataclass(innovations.WhiteNoise())
    assert jax.numpy.isfinite(innovations.WhiteNoise().bounds(100, 2)["Ljung-Box Q"])
