"""Load models: constant, power, piecewise and CSV profiles, and their input validation."""

import numpy as np
import pytest

from uavuq_bayes import inputs
from uavuq_bayes.errors import InputError


def test_power_load_draws_p_over_v():
    load = inputs.ConstantPower(8.0)
    assert float(load.current(0.0, 4.0)) == pytest.approx(2.0)


def test_piecewise_holds_each_value_until_next_row():
    load = inputs.piecewise([0.0, 10.0, 20.0], [1.0, 2.0, 3.0])
    got = [float(load.current(t, 4.0)) for t in (0.0, 9.999, 10.0, 19.0, 25.0)]
    assert got == [1.0, 1.0, 2.0, 2.0, 3.0]


def test_csv_power_profile(tmp_path):
    path = tmp_path / "mission.csv"
    path.write_text("time_s,power_w\n0,5\n60,12\n")
    load = inputs.parse_load(str(path))
    assert load.kind == "power"
    assert float(load.current(70.0, 4.0)) == pytest.approx(3.0)
    np.testing.assert_array_equal(np.asarray(load.jump_times), [60.0])


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("t,current_a\n0,1\n", "missing column 'time_s'"),
        ("time_s,volts\n0,1\n", "current_a' or 'power_w'"),
        ("time_s,current_a\n0,1\n10,\n", "row 2: value is not a finite number"),
        ("time_s,current_a\n0,1\n10,2\n5,2\n", "row 3: time 5 s does not increase"),
        ("time_s,current_a\n0,1\n0,2\n", "row 2: time 0 s does not increase"),
    ],
)
def test_bad_profiles_name_the_file_and_row(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_text(content)
    with pytest.raises(InputError, match=message) as info:
        inputs.parse_load(str(path))
    assert str(path) in str(info.value)


@pytest.mark.parametrize("spec", ["voltage:3", "current:abc", "power:-1", "nofile.csv"])
def test_bad_load_specs_are_input_errors(spec):
    with pytest.raises(InputError):
        inputs.parse_load(spec)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("time_s,current_a\n0,1\n10,-2\n", "row 2: current -2 is negative"),
        ("time_s,power_w\n0,1\n10,-2\n", "row 2: power -2 is negative"),
    ],
)
def test_charging_is_refused_alike_for_current_and_power(tmp_path, content, message):
    path = tmp_path / "charge.csv"
    path.write_text(content)
    with pytest.raises(InputError, match=message):
        inputs.parse_load(str(path))
    for spec in ("current:-2", "power:-2"):
        with pytest.raises(InputError, match="must be non-negative"):
            inputs.parse_load(spec)


def test_limit_violation_names_the_first_row_above_the_limit():
    load = inputs.piecewise([0.0, 10.0, 20.0], [1.0, 50.0, 60.0])
    assert inputs.limit_violation(load, 40.0, 30.0) == (": row 2", 50.0, "A", 40.0)
    assert inputs.limit_violation(inputs.ConstantPower(31.0), 40.0, 30.0) == ("", 31.0, "W", 30.0)
    assert inputs.limit_violation(inputs.ConstantCurrent(40.0), 40.0, 30.0) is None
