"""The shipped PyBaMM data (``data/pybamm_*``): the new-cell bench tests and flights of two real
cells by PyBaMM's DFN, made by :mod:`uavuq_bayes.datagen.pybamm`."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import yaml

from uavuq_bayes import datasets
from uavuq_bayes.datagen import sha256
from uavuq_bayes.datagen.battery import BATTERY_SENSOR_NOISE
from uavuq_bayes.datagen.pybamm import CELLS, MISSION_REFERENCE_CHARGE_C, bench_files
from uavuq_bayes.load_models import read_mission

DATA = Path(__file__).resolve().parents[1] / "data"
MANIFEST = yaml.safe_load((DATA / "MANIFEST.yaml").read_text())["files"]
TESTS = ("ocv", "cc_1c", "cc_2c", "pulses")
BENCH = [f"pybamm_{c.name}_{t}.csv" for c in CELLS for t in TESTS]
FLIGHTS = [f"pybamm_{c.name}_flight.csv" for c in CELLS]
MISSIONS = [f"mission_survey_{c.name}.csv" for c in CELLS]
SIGMA_V, SIGMA_I = BATTERY_SENSOR_NOISE["sigma_v"], BATTERY_SENSOR_NOISE["sigma_i"]
HAS_PYBAMM = importlib.util.find_spec("pybamm") is not None


def test_every_pybamm_file_is_listed_in_the_manifest_with_its_sha256():
    shipped = {p.name for p in DATA.glob("pybamm_*.csv")} | {
        p.name for p in DATA.glob("mission_survey_*.csv")
    }
    assert shipped == set(BENCH + FLIGHTS + MISSIONS)
    for name in sorted(shipped):
        assert MANIFEST[name]["sha256"] == sha256(DATA / name), name
    assert {MANIFEST[n]["kind"] for n in BENCH} == {"battery"}
    assert {MANIFEST[n]["kind"] for n in FLIGHTS} == {"flight"}
    # The manifest is for tests: no entry offers the fit a generator's truth to read.
    assert not any("true_parameters" in MANIFEST[n] for n in BENCH + FLIGHTS)


@pytest.mark.parametrize("name", BENCH + FLIGHTS)
def test_each_test_starts_at_rest_at_full_charge_and_ends_at_the_cut_off(name):
    entry = MANIFEST[name]
    cell = entry["cell"]
    frame = datasets.load_battery(DATA / name)
    t, i, v = (frame[c].to_numpy() for c in ("time_s", "current_a", "voltage_v"))
    assert t[0] == 0.0 and np.allclose(np.diff(t), entry["sampled_every_s"])
    # Row 0: the cell at rest before the test, at its full-charge open-circuit voltage.
    assert abs(i[0]) < 4 * SIGMA_I
    assert abs(v[0] - cell["upper_cut_off_v"]) < 4 * SIGMA_V
    # Never outside the cut-off-to-full range (noise apart); the last sample is the last one
    # before the cut-off crossing, and close to the cut-off voltage.
    assert v.min() > cell["lower_cut_off_v"] - 4 * SIGMA_V
    assert v.max() < cell["upper_cut_off_v"] + 4 * SIGMA_V
    end = entry.get("eod_true_s", entry.get("cut_off_crossing_s"))
    assert 0.0 <= end - t[-1] < entry["sampled_every_s"]
    assert abs(v[-1] - cell["lower_cut_off_v"]) < 0.03
    if "temperature_c" in frame:
        assert abs(frame["temperature_c"].iloc[0] - cell["ambient_temperature_c"]) < 0.5


@pytest.mark.parametrize("cell", CELLS, ids=lambda c: c.name)
def test_the_ocv_test_delivers_the_charge_between_the_cut_offs(cell):
    """Coulomb count of the C/20 test against PyBaMM's equilibrium window (electrode SOH).

    Tolerance: 0.5 % for the charge a C/20 test leaves behind at the cut-off, plus four standard
    deviations of the current noise's coulomb count (``sigma_i * dt * sqrt(n)``).
    """
    name = f"pybamm_{cell.name}_ocv.csv"
    entry = MANIFEST[name]
    frame = datasets.load_battery(DATA / name)
    t, i = frame["time_s"].to_numpy(), frame["current_a"].to_numpy()
    charge_ah = float(np.sum(i[1:] * np.diff(t))) / 3600.0
    window_ah = entry["cell"]["capacity_between_cut_offs_ah"]
    noise_ah = SIGMA_I * entry["sampled_every_s"] * np.sqrt(t.size - 1) / 3600.0
    assert abs(charge_ah - window_ah) < 0.005 * window_ah + 4 * noise_ah
    # A cell delivers at least its rating at a low rate.
    assert charge_ah > entry["cell"]["nominal_capacity_ah"]
    if HAS_PYBAMM:
        from uavuq_bayes.datagen.pybamm import capacity_between_cut_offs_ah

        assert window_ah == pytest.approx(capacity_between_cut_offs_ah(cell), abs=1e-6)


@pytest.mark.parametrize("cell", CELLS, ids=lambda c: c.name)
def test_the_flight_flies_the_scaled_mission_to_its_manifest_eod(cell):
    name, mission_name = f"pybamm_{cell.name}_flight.csv", f"mission_survey_{cell.name}.csv"
    entry = MANIFEST[name]
    frame = datasets.load_battery(DATA / name)
    t, i, v = (frame[c].to_numpy() for c in ("time_s", "current_a", "voltage_v"))
    assert 0.0 <= entry["eod_true_s"] - t[-1] < 1.0
    # The shipped mission is the survey mission scaled by the cell's rating.
    mission = read_mission(DATA / mission_name)
    survey = read_mission(DATA / "mission_survey.csv")
    scale = entry["cell"]["nominal_capacity_ah"] * 3600.0 / MISSION_REFERENCE_CHARGE_C
    assert entry["load"]["power_scale"] == pytest.approx(scale, rel=1e-8)
    assert np.allclose(mission.plan.values, np.asarray(survey.plan.values) * scale, atol=1e-6)
    # The logged power (current times the interval's mean voltage) follows the plan, the last
    # row held past the plan's end.
    starts, values = np.asarray(mission.plan.times), np.asarray(mission.plan.values)
    planned = values[np.searchsorted(starts, t[:-1], side="right") - 1]
    logged = i[1:] * 0.5 * (v[1:] + v[:-1])
    assert t[-1] > starts[-1]
    assert np.mean(logged) == pytest.approx(np.mean(planned), rel=0.01)


@pytest.mark.skipif(not HAS_PYBAMM, reason="pybamm (the `data` extra) is not installed")
def test_a_bench_test_regenerates_byte_identically():
    (item,) = bench_files(CELLS[0], only=("cc_2c",))
    path = DATA / item.name
    assert item.frame.to_csv(index=False, float_format="%.6f") == path.read_text()
    entry = {**item.entry, "sha256": MANIFEST[item.name]["sha256"]}
    assert entry == MANIFEST[item.name]
