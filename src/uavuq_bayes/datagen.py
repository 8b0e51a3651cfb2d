"""Regenerate every shipped data file in ``data/`` and its ``data/MANIFEST.yaml``.

``python -m uavuq_bayes.datagen`` (``make data``) runs every registered generator with its
fixed seed and rewrites the files and the manifest; the same package versions give the same
bytes. Each manifest entry records the generator and its version, the true parameters, the
noise, the seed and the file's SHA-256, so a reader can check a file against its recipe.

Battery discharges come from NASA's progpy ``BatteryElectroChemEOD`` (an implementation we
did not write, a test dependency), integrated by its own RK4 at ``DT_S = 0.125 s`` (a power of
two, so its clock lands exactly on the 1 Hz save times) with parameters moved a few percent off
the defaults and the paper's Eq. (2) process noise on ``q_s_p`` and ``q_b_p``. progpy adds
``dt * N(0, s)`` to a state after every step, a per-step variance ``s^2 dt^2``: a diffusion of
``s sqrt(dt)`` per square-root second, so ``s = sigma / sqrt(dt)`` gives the Eq. (2) ``sigma``.
Sensor noise (``sigma_v``, ``sigma_i``, ``sigma_t``) is added to the saved samples.

Other generators (the motor spin-up tests, the survey flight) register themselves in
:data:`GENERATORS`.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

DATA_DIR = Path(__file__).resolve().parents[2] / "data"
MANIFEST = "MANIFEST.yaml"

DT_S = 0.125  # s, progpy's RK4 step: exactly representable, so t hits every whole second
# Battery truth: a few percent off the progpy defaults (q_mobile 7600 C, R_o 0.117215 ohm,
# t_diffusion 7e6); names as BatteryParams, progpy's own names in PROGPY_NAMES.
BATTERY_TRUTH = {"q_mobile": 7420.0, "R_o": 0.1230, "t_diffusion": 7.42e6}
PROGPY_NAMES = {"q_mobile": "qMobile", "R_o": "Ro", "t_diffusion": "tDiffusion"}
# Eq. (2) process noise (C/s^0.5): small but non-zero, well inside the registry's prior.
BATTERY_PROCESS_NOISE = {"sigma_q_sp": 0.5, "sigma_q_bp": 1.0}
BATTERY_SENSOR_NOISE = {"sigma_v": 0.004, "sigma_i": 0.010, "sigma_t": 0.1}  # V, A, degC
# A UAV-like duty cycle (A, s): climb, cruise, burst, idle, cruise; repeated until EOD.
STEP_PROFILE = ((3.5, 120.0), (2.0, 300.0), (5.0, 60.0), (0.0, 60.0), (3.0, 180.0))
BATTERY_FIXED_PARAMS = "battery_params.yaml"


@dataclass(frozen=True)
class Generated:
    """One generated file: its frame and its manifest entry (without the checksum)."""

    name: str
    frame: pd.DataFrame
    entry: dict


def step_current(t: float) -> float:
    """Current (A) of :data:`STEP_PROFILE` at time ``t`` (s)."""
    phase = t % sum(d for _, d in STEP_PROFILE)
    for current, duration in STEP_PROFILE:
        if phase < duration:
            return current
        phase -= duration
    return STEP_PROFILE[-1][0]


PROGPY_INTEGRATION = {
    "method": "rk4",
    "dt_s": DT_S,
    "saved_every_s": 1.0,
    "stop": "EOD event (V <= V_EOD = 3.0 V)",
}


def _true_progpy_cell():
    """progpy's BatteryElectroChemEOD with :data:`BATTERY_TRUTH` and Eq. (2) process noise."""
    from progpy.models import BatteryElectroChemEOD

    noise = dict.fromkeys(BatteryElectroChemEOD.states, 0.0)
    noise["qpS"] = BATTERY_PROCESS_NOISE["sigma_q_sp"] / np.sqrt(DT_S)
    noise["qpB"] = BATTERY_PROCESS_NOISE["sigma_q_bp"] / np.sqrt(DT_S)
    truth = {PROGPY_NAMES[k]: v for k, v in BATTERY_TRUTH.items()}
    return BatteryElectroChemEOD(process_noise=noise, measurement_noise=0.0, **truth)


def progpy_discharge(load: Callable[[float], float], seed: int) -> pd.DataFrame:
    """One progpy discharge to EOD at 1 Hz with process and sensor noise.

    Row ``k`` holds the current applied over ``(t_{k-1}, t_k]`` (the last RK4 step before
    ``t_k``), the convention of :mod:`uavuq_bayes.datasets`.
    """
    model = _true_progpy_cell()
    np.random.seed(seed)  # noqa: NPY002 - progpy draws from numpy's global generator
    result = model.simulate_to_threshold(
        lambda t, x=None: model.InputContainer({"i": load(t)}),
        dt=DT_S,
        save_freq=1.0,
        integration_method="rk4",
        events=["EOD"],
    )
    t = np.asarray(result.times)
    whole = np.isclose(t, np.round(t))  # drop the final, partial second at the EOD crossing
    t = np.round(t[whole])
    v = np.array([float(np.squeeze(z["v"])) for z in result.outputs])[whole]
    temp = np.array([float(np.squeeze(z["t"])) for z in result.outputs])[whole]
    i = np.array([load(tk - 0.5 * DT_S) for tk in t])
    rng = np.random.default_rng(seed)
    s = BATTERY_SENSOR_NOISE
    return pd.DataFrame(
        {
            "time_s": t,
            "current_a": i + rng.normal(0.0, s["sigma_i"], t.size),
            "voltage_v": v + rng.normal(0.0, s["sigma_v"], t.size),
            "temperature_c": temp + rng.normal(0.0, s["sigma_t"], t.size),
        }
    )


def progpy_flight(power: Callable[[float], float], seed: int) -> tuple[pd.DataFrame, float]:
    """A progpy flight of the true cell to EOD under a power demand ``power(t)`` (W).

    The recipe of :func:`progpy_discharge` (RK4 at :data:`DT_S`, Eq. (2) noise, sensor noise on
    the 1 Hz samples), the current drawn being ``P / V`` at the state of the step. Returns the
    1 Hz log (``time_s, current_a, voltage_v``; ``current_a[k]`` flowed over the second before
    ``time_s[k]``) and the true EOD time (s), the threshold crossing interpolated between the
    last two RK4 steps.
    """
    model = _true_progpy_cell()

    def load(t, x=None):
        v = 4.1 if x is None else float(np.squeeze(model.output(x)["v"]))
        return model.InputContainer({"i": power(t) / v})

    np.random.seed(seed)  # noqa: NPY002 - progpy draws from numpy's global generator
    result = model.simulate_to_threshold(
        load, dt=DT_S, save_freq=DT_S, integration_method="rk4", events=["EOD"]
    )
    t = np.asarray(result.times)
    v = np.array([float(np.squeeze(z["v"])) for z in result.outputs])
    eod = t[-2] + (t[-1] - t[-2]) * (v[-2] - 3.0) / (v[-2] - v[-1])
    whole = np.isclose(t, np.round(t)) & (t > 0)
    i = np.array([float(np.squeeze(u["i"])) for u in result.inputs])
    tk = np.round(t[whole])
    current = i[np.flatnonzero(whole) - 1]
    rng = np.random.default_rng(seed)
    s = BATTERY_SENSOR_NOISE
    frame = pd.DataFrame(
        {
            "time_s": np.concatenate([[0.0], tk]),
            "current_a": np.concatenate([[current[0]], current])
            + rng.normal(0, s["sigma_i"], tk.size + 1),
            "voltage_v": np.concatenate([[v[0]], v[whole]])
            + rng.normal(0, s["sigma_v"], tk.size + 1),
        }
    )
    return frame, float(eod)


FLIGHT_MISSION = "mission_survey.csv"
FLIGHT_SEED = 11


def flight_files() -> list[Generated]:
    """One flight of the true cell through the survey mission, its load drawn from the mission's
    load model (the plan times per-phase multipliers, fixed key): the observed flight, with a
    known EOD, of the main job's prognostic assessment."""
    import jax

    from uavuq_bayes.load_models import read_mission

    mission = read_mission(DATA_DIR / FLIGHT_MISSION)
    multipliers = np.asarray(mission.sample_multipliers(jax.random.key(FLIGHT_SEED), 1)[0])
    starts = np.asarray(mission.plan.times)
    demand = np.asarray(mission.plan.values) * multipliers

    def power(t):
        return float(demand[max(np.searchsorted(starts, t, side="right") - 1, 0)])

    frame, eod = progpy_flight(power, FLIGHT_SEED)
    entry = {
        "kind": "flight",
        "generator": "progpy.models.BatteryElectroChemEOD.simulate_to_threshold (uavuq_bayes.datagen.progpy_flight)",
        "versions": _versions("progpy", "numpy", "jax"),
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


def _versions(*names: str) -> dict:
    return {n: importlib.metadata.version(n) for n in names}


def battery_files() -> list[Generated]:
    """The three battery discharges: 2 A, 4 A and the step profile."""
    loads = (
        ("battery_cc_2a.csv", lambda t: 2.0, {"kind": "constant current", "current_a": 2.0}, 1),
        ("battery_cc_4a.csv", lambda t: 4.0, {"kind": "constant current", "current_a": 4.0}, 2),
        (
            "battery_step.csv",
            step_current,
            {"kind": "step profile, repeated", "segments_a_s": [list(s) for s in STEP_PROFILE]},
            3,
        ),
    )
    out = []
    for name, load, load_entry, seed in loads:
        entry = {
            "kind": "battery",
            "generator": "progpy.models.BatteryElectroChemEOD.simulate_to_threshold",
            "versions": _versions("progpy", "numpy"),
            "integration": dict(PROGPY_INTEGRATION),
            "load": load_entry,
            "true_parameters": dict(BATTERY_TRUTH),
            "other_parameters": "progpy BatteryElectroChemEOD defaults (= BatteryParams())",
            "process_noise": {
                **BATTERY_PROCESS_NOISE,
                "unit": "C/s^0.5",
                "progpy_process_noise": "qpS, qpB: sigma / sqrt(dt_s) (progpy adds dt*N(0, s))",
            },
            "measurement_noise": {**BATTERY_SENSOR_NOISE, "unit": "V, A, degC; Gaussian, iid"},
            "seed": {
                "progpy_process_noise": f"numpy.random.seed({seed})",
                "sensor_noise": f"numpy.random.default_rng({seed})",
            },  # fmt: skip
            "current_convention": "current_a[k] is applied over (time_s[k-1], time_s[k]]",
        }
        out.append(Generated(name, progpy_discharge(load, seed), entry))
    return out


def motor_files() -> list[Generated]:
    """The motor spin-up tests (:mod:`uavuq_bayes.datagen_motor`)."""
    from uavuq_bayes.datagen_motor import spin_up_files

    return spin_up_files()


GENERATORS: dict[str, Callable[[], list[Generated]]] = {
    "battery": battery_files,
    "motor": motor_files,
    "flight": flight_files,
}


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def write_all(data_dir: Path = DATA_DIR, kinds: tuple[str, ...] | None = None) -> dict:
    """Run the generators (all, or ``kinds``), write their files and merge the manifest."""
    data_dir.mkdir(parents=True, exist_ok=True)
    manifest_path = data_dir / MANIFEST
    manifest = yaml.safe_load(manifest_path.read_text()) if manifest_path.exists() else {}
    files = manifest.get("files", {})
    for kind, generator in GENERATORS.items():
        if kinds is not None and kind not in kinds:
            continue
        for item in generator():
            path = data_dir / item.name
            item.frame.to_csv(path, index=False, float_format="%.6f")
            files[item.name] = {**item.entry, "sha256": sha256(path)}
            print(f"wrote {path} ({len(item.frame)} rows)")
    if kinds is None or "battery" in kinds:
        fixed = {k: v for k, v in BATTERY_TRUTH.items() if k not in ("q_mobile", "R_o")}
        params_path = data_dir / BATTERY_FIXED_PARAMS
        params_path.write_text(
            "# Cell parameters a battery fit holds fixed (known from other tests); the rest are\n"
            "# the BatteryParams defaults. Use: uavuq fit battery --params data/battery_params.yaml\n"
            + yaml.safe_dump({"battery": fixed}, sort_keys=True)
        )
        files[BATTERY_FIXED_PARAMS] = {
            "kind": "parameters",
            "generator": "uavuq_bayes.datagen (the true values of BATTERY_TRUTH not calibrated)",
            "sha256": sha256(params_path),
        }
    manifest = {
        "regenerate": "make data  (python -m uavuq_bayes.datagen)",
        "files": dict(sorted(files.items())),
    }
    manifest_path.write_text(yaml.safe_dump(manifest, sort_keys=False, width=100))
    return manifest


def main() -> None:  # pragma: no cover - entry point
    write_all()


if __name__ == "__main__":  # pragma: no cover
    main()
