"""A new cell's fit (`uavuq fit battery` with a low-rate test among its data): the OCV stage's
posterior is the dynamic stage's prior, not a fixed point; bad bench tests are refused with
exit 2 and one line naming the file; the shipped fit is untouched without a low-rate test."""

from pathlib import Path

import jax
import numpy as np
import pandas as pd
import pytest
from numpyro.infer import Predictive
from typer.testing import CliRunner

from uavuq_bayes import datasets
from uavuq_bayes.cli import app
from uavuq_bayes.errors import InputError
from uavuq_bayes.inference import new_cell, problems
from uavuq_bayes.probabilistic import battery as pb
from uavuq_bayes.probabilistic import new_cell as nc

DATA = Path(__file__).resolve().parents[2] / "data"
runner = CliRunner()


def bench_files(*kinds: str, cell: str = "marquis2019") -> list[Path]:
    return [DATA / f"pybamm_{cell}_{k}.csv" for k in kinds]


def cut(path: Path, tmp_path: Path, rows: int, first: int = 0) -> Path:
    """Rows ``first`` to ``first + rows`` of a shipped test, its time from 0, as a lone file."""
    frame = pd.read_csv(path).iloc[first : first + rows].copy()
    frame["time_s"] -= frame["time_s"].iloc[0]
    out = tmp_path / path.name
    frame.to_csv(out, index=False)
    return out


@pytest.fixture(scope="module")
def problem():
    return problems.battery(bench_files("ocv", "cc_1c", "pulses"))


def test_a_low_rate_test_makes_the_fit_a_new_cells_and_the_others_its_dynamic_stage(problem):
    assert problem.model is nc.new_cell_model
    assert problem.attrs["ocv_test"].endswith("pybamm_marquis2019_ocv.csv")
    assert problem.data["data"].blocks.names == ("pybamm_marquis2019_cc_1c",
                                                 "pybamm_marquis2019_pulses")  # fmt: skip
    cell = problem.data["fixed"]
    assert cell.V_EOD == pytest.approx(3.105, abs=0.01)  # the low-rate test's cut-off
    assert cell.T_ambient == pytest.approx(298.15, abs=0.5)  # its first temperature reading


def test_without_a_low_rate_test_the_shipped_fit_is_built():
    spec = problems.battery([DATA / "battery_cc_2a.csv", DATA / "battery_step.csv"])
    assert spec.model is pb.battery_model


def test_the_ocv_stages_posterior_is_the_prior_of_the_dynamic_stage(problem, monkeypatch):
    frames = [datasets.load_battery(p) for p in bench_files("ocv")]
    stage = new_cell.ocv_stage(frames[0]).as_prior()
    keep = np.r_[0, 2 : stage.mean.size]  # eta, the low-rate test's own offset, left out
    priors = problem.data["priors"]
    np.testing.assert_allclose(priors.ocv_mean, stage.mean[keep])
    cov = stage.cov[np.ix_(keep, keep)]
    np.testing.assert_allclose(priors.ocv_root @ priors.ocv_root.T, cov, rtol=1e-6, atol=1e-7)
    # The model samples the curve from that prior (the physics stubbed out: only the sites).
    monkeypatch.setattr(nc, "block_voltage", lambda p, d, soc: jax.numpy.zeros(d.blocks.shape))
    draws = Predictive(problem.model, num_samples=4000)(
        jax.random.key(0), **problem.data, **problem.observed
    )
    theta = np.column_stack([draws["U_0p"], draws["A_p"] / 96487.0])
    sd = np.sqrt(np.diag(stage.cov[np.ix_(keep, keep)]))
    assert np.all(np.abs(theta.mean(0) - priors.ocv_mean) < 5 * sd / np.sqrt(4000))
    assert np.allclose(theta.std(0), sd, rtol=0.05)
    assert np.std(draws["q_mobile"]) > 0 and np.std(draws["t_diffusion"]) > 0


def test_the_ocv_parameters_asked_for_without_a_low_rate_test_exit_2_naming_the_files(tmp_path):
    out = tmp_path / "cell.nc"
    args = ["fit", "battery", "--ocv", "--out", str(out)]
    for path in bench_files("cc_1c", "pulses"):
        args += ["--data", str(path)]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert len(result.output.strip().splitlines()) == 1
    assert "pybamm_marquis2019_cc_1c.csv" in result.output and "no low-rate" in result.output
    assert not out.exists()


def test_a_pulse_train_without_rests_exits_2_naming_it(tmp_path):
    frame = pd.read_csv(bench_files("cc_1c")[0]).head(1200)
    frame.loc[1:, "current_a"] *= np.where(np.arange(1, len(frame)) % 120 < 60, 1.0, 1.8)
    bad = tmp_path / "pulses_no_rest.csv"
    frame.to_csv(bad, index=False)
    out = tmp_path / "cell.nc"
    result = runner.invoke(app, ["fit", "battery", "--data", str(bench_files("ocv")[0]), "--data",
                                 str(bad), "--out", str(out)])  # fmt: skip
    assert result.exit_code == 2, result.output
    assert len(result.output.strip().splitlines()) == 1
    assert str(bad) in result.output and "without rests" in result.output
    assert not out.exists()


def test_a_test_that_does_not_start_from_rest_at_full_charge_exits_2_naming_it(tmp_path):
    late = cut(bench_files("cc_1c")[0], tmp_path, rows=1500, first=900)  # from 80 % charge, loaded
    paths = [bench_files("ocv")[0], late]
    with pytest.raises(InputError, match=f"{late}: does not start from rest at full charge"):
        problems.battery(paths)
    result = runner.invoke(app, ["fit", "battery", "--data", str(paths[0]), "--data",
                                 str(late), "--out", str(tmp_path / "c.nc")])  # fmt: skip
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1


def test_the_low_rate_test_alone_is_refused():
    with pytest.raises(InputError, match="the low-rate test alone"):
        problems.battery(bench_files("ocv"))


def test_a_parameter_file_cannot_fix_what_the_new_cell_fit_calibrates(tmp_path):
    params = tmp_path / "cell.yaml"
    params.write_text("battery:\n  t_diffusion: 7.0e6\n")
    with pytest.raises(InputError, match="t_diffusion"):
        problems.battery(bench_files("ocv", "cc_1c"), params)


def test_the_surface_charge_is_the_exact_lag_of_the_1hz_current():
    frame = datasets.load_battery(bench_files("pulses")[0]).iloc[:2000]
    fixed = problems.battery_fixed()
    data, _ = nc.prepare([frame], fixed, ["pulses"])
    one = jax.tree.map(lambda a: a[0], nc.CellData(None, data.i, data.h))
    fast = nc._surface_change(fixed, one, data.blocks.moved[0], data.blocks.count[0])
    # pb.prepare's 1 Hz numpy recursion, at the same (fixed) t_diffusion, block-averaged
    reference, _ = pb.prepare([frame], fixed, ["pulses"], block=nc.BLOCK, charge_fraction=np.inf,
                              process_noise=False)  # fmt: skip
    np.testing.assert_allclose(np.asarray(fast), np.asarray(reference.dq_s_p[0]), atol=1e-9)


def test_a_workflow_fit_step_takes_ocv_as_the_cli_does(tmp_path):
    from uavuq_bayes import workflow

    data = ", ".join(str(p) for p in bench_files("cc_1c", "pulses"))
    wf = tmp_path / "wf.yaml"
    wf.write_text(
        f"name: x\nsteps: [{{step: fit, component: battery, data: [{data}], ocv: true}}]\n"
    )
    # ocv reaches the fit: without a low-rate test among the data that is refused, as
    # `uavuq fit battery --ocv` refuses it, and no posterior is written.
    with pytest.raises(InputError, match="no low-rate \\(OCV\\) test among the data"):
        workflow.run_workflow(wf, tmp_path / "run")
    assert not list((tmp_path / "run").glob("*_posterior.nc"))
    wf.write_text(f"name: x\nsteps: [{{step: fit, component: motor, data: [{data}], ocv: true}}]\n")
    with pytest.raises(InputError, match=r"steps\[0\].*ocv applies to the battery only"):
        workflow.run_workflow(wf, tmp_path / "run2")
    assert not (tmp_path / "run2").exists()
