"""`uavuq simulate powertrain`: columns, fixed supply and battery, exit 2 on bad input."""

import pandas as pd
import pytest
from typer.testing import CliRunner

from uavuq_bayes.cli import app

runner = CliRunner()

REQUIRED = [
    "time_s", "speed_rad_s", "i_a_a", "i_b_a", "i_c_a", "v_ab_v", "v_bc_v", "v_ca_v",
    "torque_nm", "battery_current_a", "battery_voltage_v",
]  # fmt: skip


def _run(tmp_path, *args):
    return runner.invoke(app, ["simulate", "powertrain", *args])


def test_fixed_supply_run_writes_the_columns_and_a_plot(tmp_path):
    out, png = tmp_path / "pt.csv", tmp_path / "pt.png"
    result = _run(tmp_path, "--voltage", "12", "--duty", "0.5", "--t-end", "0.1", "--dt", "1e-3",
                  "--out", str(out), "--plot", str(png))  # fmt: skip
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out)
    assert set(REQUIRED) <= set(frame.columns) and frame.columns[0] == "time_s"
    assert len(frame) == 101
    assert (frame["battery_voltage_v"] == 12.0).all()
    assert frame["speed_rad_s"].iloc[-1] == pytest.approx(91.8, rel=5e-3)
    assert (frame[["i_a_a", "i_b_a", "i_c_a"]].sum(axis=1).abs() < 1e-6).all()
    assert png.stat().st_size > 10_000


def test_battery_run_in_switching_mode_draws_from_the_cell(tmp_path):
    out = tmp_path / "pt.csv"
    result = _run(tmp_path, "--battery", "--duty", "1", "--t-end", "0.005", "--mode", "switching",
                  "--out", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out)
    assert len(frame) == 1601  # default step 1 / (20 f_st) = 3.125 us
    assert frame["battery_voltage_v"].iloc[-1] < frame["battery_voltage_v"].iloc[0] < 4.25
    assert frame["charge_drawn_c"].iloc[-1] > 0
    assert "soc" in frame.columns


def test_params_file_sets_motor_and_pack(tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text("motor:\n  k_e: 0.053\nn_series: 3\n")
    out = tmp_path / "pt.csv"
    result = _run(tmp_path, "--battery", "--duty", "1", "--t-end", "0.05", "--dt", "1e-3",
                  "--mode", "dq", "--params", str(params), "--out", str(out))  # fmt: skip
    assert result.exit_code == 0, result.output
    frame = pd.read_csv(out)
    assert 11.0 < frame["battery_voltage_v"].iloc[0] < 12.7
    # Twice the back-EMF constant: about half the speed per volt of the default motor.
    assert (
        0.9
        < frame["speed_rad_s"].iloc[-1]
        / (frame["battery_voltage_v"].iloc[-1] / 2 / (0.053 * 1.2159))
        < 1.0
    )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--voltage", "-4", "--duty", "0.5"], "--voltage must be a positive finite number"),
        (["--voltage", "inf", "--duty", "0.5"], "--voltage must be a positive finite number"),
        (["--voltage", "4", "--duty", "1.2"], "--duty must lie in [0, 1]"),
        (["--voltage", "4", "--duty", "-0.1"], "--duty must lie in [0, 1]"),
        (["--duty", "0.5"], "exactly one of --voltage V or --battery"),
        (["--voltage", "4", "--battery", "--duty", "0.5"], "exactly one of --voltage V or --battery"),
        (["--voltage", "4", "--duty", "0.5", "--mode", "switching", "--dt", "1e-5"],
         "too large for --mode switching"),
        (["--voltage", "4", "--duty", "0.5", "--mode", "fast"], "--mode must be one of"),
    ],
)  # fmt: skip
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, args, message):
    out = tmp_path / "pt.csv"
    result = _run(tmp_path, *args, "--t-end", "0.01", "--out", str(out))
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert len(result.output.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("params_yaml", "message"),
    [
        ("motor:\n  R_s: -0.1\n", "R_s must be positive"),
        ("motor:\n  Rs: 0.1\n", "unknown parameter 'Rs'"),
        ("gearbox:\n  ratio: 2\n", "unknown key 'gearbox'"),
        ("n_series: 0\n", "n_series must be a positive integer"),
        ("esc:\n  switch_matrix: [[1, -1]]\n", "3x3"),
    ],
)
def test_bad_params_file_exits_2(tmp_path, params_yaml, message):
    params = tmp_path / "p.yaml"
    params.write_text(params_yaml)
    out = tmp_path / "pt.csv"
    result = _run(tmp_path, "--voltage", "4", "--duty", "0.5", "--t-end", "0.01", "--params",
                  str(params), "--out", str(out))  # fmt: skip
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert not out.exists()
