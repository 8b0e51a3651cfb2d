"""Synthetic motor spin-up tests: the motor half of the shipped data (``data/motor_spinup_*``).

Each test starts the motor at rest, fed by a bench supply of fixed voltage, and steps the
ESC's duty (modulation index) at ``t = 0``. The truth is the **switching** powertrain
(:func:`~uavuq_bayes.physics.powertrain.simulate_powertrain`, mode ``Switching``: square-wave
ESC at a fixed step of ``1 / (20 f_st)``, trapezoidal back-EMF, propeller load) with motor
parameters off their nominal values. The calibration model is the rotor-frame ``DQ`` model
(:mod:`uavuq_bayes.probabilistic.motor`), so the method mismatch of a real bench test is
present here too.

The acquisition averages over each sample period, as an anti-alias filter would: the row at
``t_k = k dt`` holds the mean over ``(t_{k-1}, t_k]``, computed exactly from integrated states:

- ``speed_rad_s``: ``(theta_e(t_k) - theta_e(t_{k-1})) / (pole_pairs dt)``, what an encoder
  counting over the period measures;
- ``current_a``: the DC supply current into the ESC, ``(Q(t_k) - Q(t_{k-1})) / dt`` with ``Q``
  the charge drawn (the powertrain's ``i_batt = P_in / V``; the inverter is lossless).

The row at ``t = 0`` is the motor at rest. Gaussian sensor noise is added from a seeded
``numpy`` generator. :mod:`uavuq_bayes.datagen` runs :func:`spin_up_files` (``make data``).
"""

from __future__ import annotations

import dataclasses
import importlib.metadata

import numpy as np

from uavuq_bayes.datagen.common import Generated
from uavuq_bayes.physics.esc import ESCParams
from uavuq_bayes.physics.motor import MotorParams
from uavuq_bayes.physics.propeller import PropellerParams


@dataclasses.dataclass(frozen=True)
class SpinUpSet:
    """One motor's spin-up tests: one file per duty, the same truth and noise for all."""

    name: str
    motor: MotorParams
    supply_voltage: float  # V, bench supply
    duties: tuple[float, ...]  # -, one test each
    seed: int  # sensor noise of test i from numpy's default_rng(seed + i)
    duration_s: float = 0.5
    sample_period_s: float = 1e-3  # 1 kHz acquisition
    sigma_omega: float = 0.5  # rad/s, speed sensor noise
    sigma_current: float = 0.05  # A, supply current sensor noise
    esc: ESCParams = dataclasses.field(default_factory=ESCParams)
    propeller: PropellerParams = dataclasses.field(default_factory=PropellerParams)

    def file_name(self, duty: float) -> str:
        return f"motor_spinup_{self.name}_d{round(100 * duty):03d}.csv"


# Off-nominal truths about one prior standard deviation (registry log-normals, Eq. 4) from
# the nominal values, in mixed directions: motor "a" on a 3S supply, motor "b" on a 4S one.
SETS = (
    SpinUpSet(
        name="a",
        motor=MotorParams(B=1.27e-4, J=2.46e-5, R_s=0.0860, L_M=7.90e-5, k_e=0.0269),
        supply_voltage=11.1,
        duties=(0.3, 0.5, 0.7, 0.9),
        seed=1100,
    ),
    SpinUpSet(
        name="b",
        motor=MotorParams(B=0.80e-4, J=3.00e-5, R_s=0.0780, L_M=8.60e-5, k_e=0.0259),
        supply_voltage=14.8,
        duties=(0.25, 0.5, 0.75, 1.0),
        seed=2200,
    ),
)


def noise_free_means(spec: SpinUpSet, duty: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean speed (rad/s) and supply current (A) of the switching model per sample period."""
    from uavuq_bayes.physics import motor as mot
    from uavuq_bayes.physics import powertrain as pt

    params = pt.PowertrainParams(esc=spec.esc, motor=spec.motor, propeller=spec.propeller)
    dt = spec.sample_period_s
    out = pt.simulate_powertrain(
        params, duty, spec.duration_s, dt_save=dt, mode=pt.Switching(),
        supply_voltage=spec.supply_voltage,
    )  # fmt: skip
    state = np.asarray(out["state"])
    speed = np.diff(state[:, mot.THETA_E], prepend=0.0) / (spec.motor.pole_pairs * dt)
    current = np.diff(state[:, pt.Q_DRAWN], prepend=0.0) / dt
    return speed, current


def spin_up_test(spec: SpinUpSet, duty: float, seed: int):
    """One test as a frame ``time_s, duty, supply_voltage_v, speed_rad_s, current_a``."""
    import pandas as pd

    speed, current = noise_free_means(spec, duty)
    rng = np.random.default_rng(seed)
    n = speed.size
    return pd.DataFrame(
        {
            "time_s": np.arange(n) * spec.sample_period_s,
            "duty": np.full(n, duty),
            "supply_voltage_v": np.full(n, spec.supply_voltage),
            "speed_rad_s": speed + spec.sigma_omega * rng.standard_normal(n),
            "current_a": current + spec.sigma_current * rng.standard_normal(n),
        }
    )


def manifest_entry(spec: SpinUpSet, duty: float, seed: int) -> dict:
    """How a file is made (its ``data/MANIFEST.yaml`` entry, without the checksum)."""
    from uavuq_bayes.physics.powertrain import SWITCHING_STEPS_PER_CARRIER

    m = spec.motor
    return {
        "kind": "motor",
        "motor": spec.name,
        "generator": "uavuq_bayes.physics.powertrain.simulate_powertrain, mode switching "
        "(uavuq_bayes.datagen.motor)",
        "versions": {n: importlib.metadata.version(n) for n in ("uavuq_bayes", "jax", "numpy")},
        "integration": {
            "method": "Heun (RK2), ESC square waves averaged exactly over each step",
            "dt_s": 1.0 / (SWITCHING_STEPS_PER_CARRIER * float(spec.esc.f_st)),
            "f_st_hz": float(spec.esc.f_st),
        },
        "inputs": {
            "duty": duty,
            "supply_voltage_v": spec.supply_voltage,
            "duration_s": spec.duration_s,
            "start": "motor at rest, duty stepped at t = 0, rotor commutation",
        },
        "true_parameters": {"B": m.B, "J": m.J, "R_s": m.R_s, "L_M": m.L_M, "k_e": m.k_e},
        "other_parameters": {
            "pole_pairs": m.pole_pairs,
            "C_q": float(spec.propeller.C_q),
            "propeller": "PropellerParams() defaults",
            "esc": "ESCParams() defaults (healthy switch matrix)",
        },
        "measurement_noise": {
            "sigma_omega": spec.sigma_omega,
            "sigma_current": spec.sigma_current,
            "unit": "rad/s, A; Gaussian, iid",
        },
        "seed": {"sensor_noise": f"numpy.random.default_rng({seed})"},
        "sampling": "speed_rad_s and current_a at time_s[k] are means over "
        "(time_s[k-1], time_s[k]] (encoder count, averaging DAQ); current_a is the DC "
        "supply current; row 0 is the motor at rest",
    }


def spin_up_files() -> list:
    """Every test of :data:`SETS` as :class:`~uavuq_bayes.datagen.common.Generated` items."""
    return [
        Generated(
            spec.file_name(duty),
            spin_up_test(spec, duty, spec.seed + i),
            manifest_entry(spec, duty, spec.seed + i),
        )
        for spec in SETS
        for i, duty in enumerate(spec.duties)
    ]
