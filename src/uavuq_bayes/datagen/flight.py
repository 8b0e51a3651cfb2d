"""A flight of the true cell through the shipped survey mission, with its true EOD."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uavuq_bayes.datagen.battery import (
    BATTERY_PROCESS_NOISE,
    BATTERY_SENSOR_NOISE,
    BATTERY_TRUTH,
    PROGPY_INTEGRATION,
    progpy_flight,
)
from uavuq_bayes.datagen.common import Generated, versions

FLIGHT_MISSION = "mission_survey.csv"
FLIGHT_SEED = 11


def flight_files(data_dir: Path) -> list[Generated]:
    """One flight of the true cell through the survey mission, its load drawn from the mission's
    load model (the plan times per-phase multipliers, fixed key): the observed flight, with a
    known EOD, of the main job's prognostic assessment."""
    import jax

    from uavuq_bayes.load_models import read_mission

    mission = read_mission(Path(data_dir) / FLIGHT_MISSION)
    multipliers = np.asarray(mission.sample_multipliers(jax.random.key(FLIGHT_SEED), 1)[0])
    starts = np.asarray(mission.plan.times)
    demand = np.asarray(mission.plan.values) * multipliers

    def power(t):
        return float(demand[max(np.searchsorted(starts, t, side="right") - 1, 0)])

    frame, eod = progpy_flight(power, FLIGHT_SEED)
    entry = {
        "kind": "flight",
        "generator": "progpy.models.BatteryElectroChemEOD.simulate_to_threshold (uavuq_bayes.datagen.battery.progpy_flight)",
        "versions": versions("progpy", "numpy", "jax"),
        "integration": dict(PROGPY_INTEGRATION),
        "load": {
            "kind": "power, i = P / V",
            "mission": FLIGHT_MISSION,
            "phase_multipliers": [round(float(m), 6) for m in multipliers],
            "multipliers_from": f"MissionLoad.sample_multipliers(jax.random.key({FLIGHT_SEED}), 1)",
        },
        "true_parameters": dict(BATTERY_TRUTH),
        "other_parameters": "progpy BatteryElectroChemEOD defaults (= BatteryParams())",
        "process_noise": {**BATTERY_PROCESS_NOISE, "unit": "C/s^0.5"},
        "measurement_noise": {k: BATTERY_SENSOR_NOISE[k] for k in ("sigma_v", "sigma_i")},
        "seed": {
            "progpy_process_noise": f"numpy.random.seed({FLIGHT_SEED})",
            "sensor_noise": f"numpy.random.default_rng({FLIGHT_SEED})",
        },  # fmt: skip
        "eod_true_s": round(eod, 4),
        "current_convention": "current_a[k] is applied over (time_s[k-1], time_s[k]]",
    }
    return [Generated("flight_survey.csv", frame, entry)]
