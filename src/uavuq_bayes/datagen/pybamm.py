"""Bench tests and a mission flight of two real cells by PyBaMM's DFN (a model we did not write).

PyBaMM's Doyle–Fuller–Newman model with a lumped thermal model, parameterised from measurements
of real cells (:data:`CELLS`: ``Marquis2019``, LiCoO2/graphite; ``Ecker2015``, NMC/graphite),
stands in for the real world: it is not a Daigle–Kulkarni cell, so a fit of the project's model
to these files is a fit under misspecification. Every test starts from rest at full charge
(``initial_soc = 1``, the upper cut-off) and ends at the parameter set's lower voltage cut-off,
the model's own ``Minimum voltage [V]`` event. The load is a sequence of constant segments (a
current, or a power for the flight), each integrated by IDAKLU from the state the previous one
left, so a change of load falls exactly on a sample time.

The tests (C-rates of the parameter set's nominal capacity): ``ocv``, C/20 sampled every 10 s
(a day long: 1 Hz would give some 90 000 rows); ``cc_1c`` and ``cc_2c``; ``pulses``, 1C for
6 min (a tenth of the rating) then 30 min of rest (the voltage then moves by about 1 mV
over the rest's last 10 min), repeated to cut-off. The flight flies the survey mission with its
power scaled by the cell's rated charge over the 7600 C of the cell the mission is planned for
(``BatteryParams().q_mobile``): the C-rates of the plan stay those it has on the project's cell,
a datasheet rating is what a user knows of a new cell, and the scale needs no model.

Sampling follows :mod:`uavuq_bayes.datagen.battery`: row ``k`` is the state at ``time_s[k]``;
``current_a[k]`` is the mean current over ``(time_s[k-1], time_s[k]]`` (the coulomb counter's
increment over the interval, so the logged charge is the charge drawn); row 0 is the cell at
rest before the test (no current, its open-circuit voltage). The last row is the last sample
time at or before the cut-off crossing. Gaussian sensor noise (:data:`BATTERY_SENSOR_NOISE`) is
added from a seeded ``numpy.random.default_rng``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from uavuq_bayes.datagen.battery import BATTERY_SENSOR_NOISE
from uavuq_bayes.datagen.common import Generated, versions
from uavuq_bayes.datagen.flight import FLIGHT_MISSION

MODEL_OPTIONS = {"thermal": "lumped"}
SOLVER = {"name": "IDAKLUSolver", "rtol": 1e-6, "atol": 1e-8}
# The mission is planned for the project's default 18650 cell (BatteryParams().q_mobile, C);
# a cell flies it with its power scaled by its rated charge over this one.
MISSION_REFERENCE_CHARGE_C = 7600.0
OCV_C_RATE, OCV_PERIOD_S = 1.0 / 20.0, 10.0
PULSE_C_RATE, PULSE_S, PULSE_REST_S = 1.0, 360.0, 1800.0
BENCH_COLUMNS = ("current_a", "voltage_v", "temperature_c")
FLIGHT_COLUMNS = ("current_a", "voltage_v")
FLIGHT_SEED_OFFSET = 4  # the flight's seed: the cell's seed plus this (after the four tests)
HOLD_CHARGE = 3.0  # a load held "until cut-off" lasts for this many times the rated charge
CURRENT_CONVENTION = (
    "current_a[k] is the mean current over (time_s[k-1], time_s[k]]; row 0 is the cell at rest "
    "before the test (current 0, its open-circuit voltage)"
)


@dataclass(frozen=True)
class Cell:
    """A PyBaMM parameter set of a real cell, the C-rates of its constant-current tests and the
    seed of its first file (the others follow)."""

    name: str
    parameter_set: str
    chemistry: str
    cc_rates: tuple[float, float]
    seed: int


CELLS = (
    Cell("marquis2019", "Marquis2019", "LiCoO2/graphite, Kokam SLPB78205130H", (1.0, 2.0), 21),
    Cell("ecker2015", "Ecker2015", "NMC/graphite, Kokam SLPB 75106100", (1.0, 2.0), 31),
)


@dataclass(frozen=True)
class Segment:
    """A constant load held for ``duration_s``: a current (A) or, for ``power``, a power (W);
    positive on discharge (PyBaMM's sign)."""

    value: float
    duration_s: float


@dataclass(frozen=True)
class Run:
    """A DFN run to cut-off: the log at every whole sample period (``current_a`` the interval's
    mean, row 0 at rest) and the time of the cut-off crossing (s)."""

    time_s: np.ndarray
    current_a: np.ndarray
    voltage_v: np.ndarray
    temperature_c: np.ndarray
    end_s: float


def parameter_values(cell: Cell):
    """The cell's PyBaMM parameter values (a fresh copy)."""
    import pybamm

    return pybamm.ParameterValues(cell.parameter_set)


def rated_charge_c(cell: Cell) -> float:
    """The parameter set's nominal capacity (C)."""
    return 3600.0 * float(parameter_values(cell)["Nominal cell capacity [A.h]"])


def simulate(
    cell: Cell, segments: tuple[Segment, ...], *, power: bool = False, period_s: float = 1.0
) -> Run:
    """Run the DFN of ``cell`` from rest at full charge through ``segments`` to its cut-off.

    Raises ``RuntimeError`` if the segments end before the cut-off.
    """
    import pybamm

    options = {**MODEL_OPTIONS, **({"operating mode": "power"} if power else {})}
    model = pybamm.lithium_ion.DFN(options)
    values = parameter_values(cell)
    values.set_initial_state(1.0, options=model.options)
    load = "Power function [W]" if power else "Current function [A]"
    values.update({load: "[input]"})
    solver = pybamm.IDAKLUSolver(rtol=SOLVER["rtol"], atol=SOLVER["atol"])
    sim = pybamm.Simulation(model, parameter_values=values, solver=solver)
    sim.build()
    solution = None
    for segment in segments:
        grid = period_s * np.arange(np.floor(segment.duration_s / period_s) + 1.0)
        solution = solver.step(
            solution, sim.built_model, segment.duration_s, t_interp=grid,
            inputs={load: segment.value},
        )  # fmt: skip
        if solution.termination.startswith("event: Minimum voltage"):
            break
    else:
        raise RuntimeError(f"{cell.name}: the load ended before the cut-off")
    t = solution["Time [s]"].entries
    charge = 3600.0 * solution["Discharge capacity [A.h]"].entries
    # Whole sample periods only, each once: a segment's end is also the next one's start.
    on_grid = np.abs(t / period_s - np.round(t / period_s)) < 1e-9
    _, first = np.unique(np.round(t[on_grid] / period_s), return_index=True)
    keep = np.flatnonzero(on_grid)[first]
    tk = np.round(t[keep], 9)
    current = np.concatenate([[0.0], np.diff(charge[keep]) / np.diff(tk)])
    voltage = solution["Terminal voltage [V]"].entries[keep]
    voltage[0] = solution["Battery open-circuit voltage [V]"].entries[0]
    kelvin = solution["Volume-averaged cell temperature [K]"].entries[keep]
    return Run(tk, current, voltage, kelvin - 273.15, float(t[-1]))


def with_noise(run: Run, seed: int, columns: tuple[str, ...] = BENCH_COLUMNS) -> pd.DataFrame:
    """The 1 Hz log of ``run`` with the sensor noise of :data:`BATTERY_SENSOR_NOISE`."""
    rng = np.random.default_rng(seed)
    sigma = {"current_a": "sigma_i", "voltage_v": "sigma_v", "temperature_c": "sigma_t"}
    frame = {"time_s": run.time_s}
    for column in columns:
        value = getattr(run, column)
        frame[column] = value + rng.normal(0.0, BATTERY_SENSOR_NOISE[sigma[column]], value.size)
    return pd.DataFrame(frame)


def bench_tests(cell: Cell, rated_a: float) -> list[tuple[str, tuple[Segment, ...], float, dict]]:
    """The four bench tests: (name, segments, sample period in s, manifest load entry)."""

    def hold(rate):
        return Segment(rate * rated_a, float(np.ceil(HOLD_CHARGE * 3600.0 / rate)))

    tests = [
        (
            "ocv",
            (hold(OCV_C_RATE),),
            OCV_PERIOD_S,
            {"kind": "constant current, low rate (the open-circuit-voltage test)",
             "c_rate": OCV_C_RATE, "current_a": OCV_C_RATE * rated_a},
        ),
    ]  # fmt: skip
    for rate in cell.cc_rates:
        tests.append(
            (
                f"cc_{rate:g}c",
                (hold(rate),),
                1.0,
                {"kind": "constant current", "c_rate": rate, "current_a": rate * rated_a},
            )
        )
    n_pulses = int(np.ceil(HOLD_CHARGE / (PULSE_C_RATE * PULSE_S / 3600.0)))
    pulse = (Segment(PULSE_C_RATE * rated_a, PULSE_S), Segment(0.0, PULSE_REST_S))
    tests.append(
        (
            "pulses",
            pulse * n_pulses,
            1.0,
            {"kind": "pulse train with rests, repeated to cut-off", "c_rate": PULSE_C_RATE,
             "current_a": PULSE_C_RATE * rated_a, "pulse_s": PULSE_S, "rest_s": PULSE_REST_S,
             "pulse_charge_fraction_of_rating": PULSE_C_RATE * PULSE_S / 3600.0},
        )
    )  # fmt: skip
    return tests


def scaled_mission(cell: Cell, data_dir: Path) -> tuple[pd.DataFrame, float]:
    """The shipped survey mission with its power scaled to the cell: (mission, scale)."""
    mission = pd.read_csv(Path(data_dir) / FLIGHT_MISSION)
    scale = rated_charge_c(cell) / MISSION_REFERENCE_CHARGE_C
    scaled = mission.assign(power_w=np.round(mission["power_w"].to_numpy(float) * scale, 6))
    return scaled[["time_s", "power_w", "phase"]], scale


def capacity_between_cut_offs_ah(cell: Cell) -> float:
    """The charge (A h) between the cut-offs at equilibrium: PyBaMM's electrode state-of-health
    stoichiometry window times the negative electrode's capacity."""
    import pybamm

    values = parameter_values(cell)
    x_0, x_100, _, _ = pybamm.lithium_ion.get_min_max_stoichiometries(values)
    q_n = values.evaluate(pybamm.LithiumIonParameters().n.Q_init)
    return float((x_100 - x_0) * q_n)


def _entry(cell: Cell, values, kind: str, load: dict, seed: int, columns, period_s) -> dict:
    names = {"current_a": "sigma_i", "voltage_v": "sigma_v", "temperature_c": "sigma_t"}
    return {
        "kind": kind,
        "generator": "pybamm DFN, constant load segments stepped by IDAKLU to the cut-off "
        "event (uavuq_bayes.datagen.pybamm.simulate)",
        "versions": versions("pybamm", "pybammsolvers", "casadi", "numpy"),
        "model": {"name": "pybamm.lithium_ion.DFN", "options": dict(MODEL_OPTIONS),
                  "mesh": "PyBaMM default var_pts"},
        "parameter_set": cell.parameter_set,
        "chemistry": cell.chemistry,
        "cell": {
            "nominal_capacity_ah": float(values["Nominal cell capacity [A.h]"]),
            "lower_cut_off_v": float(values["Lower voltage cut-off [V]"]),
            "upper_cut_off_v": float(values["Upper voltage cut-off [V]"]),
            "ambient_temperature_c": round(float(values["Ambient temperature [K]"]) - 273.15, 6),
            "capacity_between_cut_offs_ah": round(capacity_between_cut_offs_ah(cell), 6),
            "initial_soc": 1.0,
        },
        "solver": dict(SOLVER),
        "load": load,
        "sampled_every_s": period_s,
        "measurement_noise": {
            **{names[c]: BATTERY_SENSOR_NOISE[names[c]] for c in columns},
            "unit": "V, A, degC; Gaussian, iid",
        },
        "seed": {"sensor_noise": f"numpy.random.default_rng({seed})"},
        "current_convention": CURRENT_CONVENTION,
    }  # fmt: skip


def bench_files(cell: Cell, only: tuple[str, ...] | None = None) -> list[Generated]:
    """The four bench tests of one cell (or those named in ``only``)."""
    values = parameter_values(cell)
    rated_a = float(values["Nominal cell capacity [A.h]"])
    out = []
    for k, (test, segments, period, load) in enumerate(bench_tests(cell, rated_a)):
        if only is not None and test not in only:
            continue
        run = simulate(cell, segments, period_s=period)
        entry = _entry(cell, values, "battery", load, cell.seed + k, BENCH_COLUMNS, period)
        entry["cut_off_crossing_s"] = round(run.end_s, 4)
        frame = with_noise(run, cell.seed + k)
        out.append(Generated(f"pybamm_{cell.name}_{test}.csv", frame, entry))
    return out


def flight_files(cell: Cell, data_dir: Path) -> list[Generated]:
    """The cell's flight through the survey mission scaled to it, and that scaled mission."""
    values = parameter_values(cell)
    mission, scale = scaled_mission(cell, data_dir)
    mission_name = f"mission_survey_{cell.name}.csv"
    starts = mission["time_s"].to_numpy(float)
    # The last power, held: HOLD_CHARGE times the rated charge at the lower cut-off's current.
    rated_c = 3600.0 * float(values["Nominal cell capacity [A.h]"])
    last_a = float(mission["power_w"].iloc[-1]) / float(values["Lower voltage cut-off [V]"])
    durations = np.append(np.diff(starts), np.ceil(HOLD_CHARGE * rated_c / last_a))
    segments = tuple(
        Segment(float(p), float(d)) for p, d in zip(mission["power_w"], durations, strict=True)
    )
    run = simulate(cell, segments, power=True)
    seed = cell.seed + FLIGHT_SEED_OFFSET
    load = {
        "kind": "power (PyBaMM power operating mode); the last row's power held until cut-off",
        "mission": mission_name,
        "power_scale": round(scale, 9),
        "power_scale_from": f"nominal capacity (C) / {MISSION_REFERENCE_CHARGE_C:g} C "
        f"(BatteryParams().q_mobile, the cell {FLIGHT_MISSION} is planned for)",
    }
    entry = _entry(cell, values, "flight", load, seed, FLIGHT_COLUMNS, 1.0)
    entry["eod_true_s"] = round(run.end_s, 4)
    mission_entry = {
        "kind": "mission",
        "generator": f"{FLIGHT_MISSION} with power_w times {round(scale, 9)}, rounded to 1 uW "
        "(uavuq_bayes.datagen.pybamm.scaled_mission)",
        "parameter_set": cell.parameter_set,
        "power_scale": round(scale, 9),
    }
    return [
        Generated(f"pybamm_{cell.name}_flight.csv", with_noise(run, seed, FLIGHT_COLUMNS), entry),
        Generated(mission_name, mission, mission_entry),
    ]


def pybamm_files(data_dir: Path) -> list[Generated]:
    """Every cell's bench tests, flight and scaled mission (reads the survey mission)."""
    return [item for cell in CELLS for item in bench_files(cell) + flight_files(cell, data_dir)]
