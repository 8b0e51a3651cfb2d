"""How the report prints numbers, units and data files."""

import pandas as pd

from uavuq_bayes.report import format as fmt


def test_tiny_values_print_in_scientific_notation_and_ordinary_ones_in_fixed_point():
    assert fmt.number(2.5e-05) == "2.5e-05"  # the motor's B, not 0.000025
    assert fmt.number(0.000437545) == "4.38e-04"
    assert fmt.number(0.123) == "0.123"
    assert fmt.number(0.004) == "0.00400"
    assert fmt.number(7420.4) == "7420"
    assert fmt.number(2211.97933) == "2212"
    assert fmt.number(-1.21852) == "-1.22"
    assert fmt.number(3.2e7) == "3.2e+07"
    assert fmt.number(float("nan")) == "n/a"
    assert fmt.number(float("inf")) == "∞"
    assert fmt.number(0) == "0"


def test_units_come_from_the_uncertainty_registry():
    assert fmt.unit("B") == "N m s/rad"
    assert fmt.unit("R_o") == "ohm"
    assert fmt.unit("soc_0") == ""  # dimensionless
    assert fmt.unit("not_a_quantity") == ""
    assert fmt.with_unit("J") == "J (kg m^2)"


def test_axis_labels_carry_the_unit_of_the_column_suffix():
    assert fmt.column_label("speed_rad_s") == "speed (rad/s)"
    assert fmt.column_label("voltage_v") == "voltage (V)"
    assert fmt.column_label("current_a") == "current (A)"
    assert fmt.column_label("eod_median_s") == "eod median (s)"
    assert fmt.column_label("magnitude") == "magnitude"


def test_a_data_file_is_named_without_the_machines_absolute_path(tmp_path):
    run = tmp_path / "run"
    (run / "data").mkdir(parents=True)
    inside = run / "data" / "cell.csv"
    inside.write_text("time_s,current_a,voltage_v\n0,1,4.1\n")
    outside = tmp_path / "elsewhere" / "motor.csv"
    outside.parent.mkdir()
    outside.write_text("x\n")
    digest = fmt.sha256(inside)
    shown = fmt.data_file(str(inside), run)
    assert shown.startswith("data/cell.csv (SHA-256 " + digest[:12])
    assert str(tmp_path) not in shown
    assert fmt.data_file(outside, run).startswith("motor.csv (SHA-256 ")
    assert fmt.data_file(outside, run, recorded_sha256="ab" * 32).startswith(
        "motor.csv (SHA-256 abababababab"
    )
    gone = fmt.data_file("/nowhere/battery_cc_2a.csv", run)
    assert gone == "battery_cc_2a.csv (checksum not recorded, file not found)"


def test_tables_show_units_in_the_column_names_and_formatted_numbers():
    frame = pd.DataFrame(
        {"fault": ["battery_resistance"], "magnitude": [0.5], "replications": [6],
         "detection_delay_mean_s": [0.0123456], "interval_holds_truth": [True]}
    )  # fmt: skip
    shown = fmt.table(frame)
    assert list(shown.columns) == [
        "fault", "magnitude", "replications", "detection delay mean (s)", "interval holds truth"
    ]  # fmt: skip
    assert shown.iloc[0].tolist() == ["battery resistance", "0.500", "6", "0.0123", "yes"]
