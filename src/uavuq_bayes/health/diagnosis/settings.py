"""Campaign settings: pydantic models nested like their YAML (workflows/fault_assessment.yaml).

Every key is optional (the defaults below are the short campaign that ``uavuq assess faults``
runs without ``--config``); an unknown key, a value out of its bounds or a rule between keys
broken stops the run with one line naming the file and the key (exit 2).
"""

from __future__ import annotations

import math
from typing import Annotated, Any

import numpy as np
from pydantic import (
    AfterValidator,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from uavuq_bayes.health import faults
from uavuq_bayes.settings import Settings, read_yaml, validate
from uavuq_bayes.solve import SOLVERS

CHANNELS = ("speed_rad_s", "battery_voltage_v", "battery_current_a")
NOISE = {
    "speed_rad_s": "sigma_omega",
    "battery_voltage_v": "sigma_v",
    "battery_current_a": "sigma_i",
}


def _tuple(value: Any) -> Any:
    """A YAML list read as a tuple: settings are hashable (the simulation cache key)."""
    return tuple(value) if isinstance(value, list) else value


def _invalid(text: str) -> PydanticCustomError:
    """A rule broken, its message as written (it starts with the key it names)."""
    return PydanticCustomError("campaign", text)


Pair = Annotated[tuple[float, float], BeforeValidator(_tuple)]
Numbers = Annotated[tuple[float, ...], BeforeValidator(_tuple), Field(min_length=1)]


class _Section(Settings):
    model_config = ConfigDict(allow_inf_nan=False)


class OperatingPoint(_Section):
    """Hover on a 6S pack: ``c_q = 2e-4`` (C_Q = 0.008 per rev^2, an APC-like 15 in propeller)
    draws 1.5 A; the reference's ``c_q = 5.4e-7`` leaves the battery all but unloaded."""

    duty: float = Field(0.8, gt=0.0, le=1.0)  # throttle (modulation index)
    n_series: int = Field(6, ge=1)  # cells in series
    c_q: float = Field(2.0e-4, gt=0.0)  # propeller torque coefficient, N m s^2


class Sensors(_Section):
    """Sample rates (Hz): rotor speed fast, pack voltage and current slow."""

    speed_hz: float = Field(100.0, gt=0.0)
    battery_hz: float = Field(1.0, gt=0.0)


class Inputs(_Section):
    """The throttle jitter the model is not told: relative sd and band (Hz), an assumption."""

    duty_jitter: float = Field(0.002, ge=0.0)
    duty_jitter_band_hz: Pair = (0.02, 0.5)

    @field_validator("duty_jitter_band_hz")
    @classmethod
    def _band(cls, band: tuple[float, float]) -> tuple[float, float]:
        if not 0.0 < band[0] <= band[1]:
            raise _invalid("must be [low, high] with 0 < low <= high")
        return band


class DetectorSettings(_Section):
    """The threshold keeps the per-run false-alarm rate below ``false_alarm_rate`` with
    probability ``confidence`` over calibration sets; ``cusum_drift`` is kappa in healthy
    standard deviations; ``isolation_window_s`` the data after an alarm used to isolate."""

    false_alarm_rate: float = Field(0.01, gt=0.0, lt=1.0)
    confidence: float = Field(0.99, gt=0.0, lt=1.0)
    cusum_drift: float = Field(0.5, gt=0.0)
    isolation_window_s: float = Field(4.0, gt=0.0)

    @property
    def calibration_needed(self) -> int:
        """Fewest calibration runs whose largest can bound the rate with the confidence."""
        return math.ceil(math.log(1.0 - self.confidence) / math.log(1.0 - self.false_alarm_rate))


class HealthyRuns(_Section):
    """Healthy runs: ``calibration`` fit the detector, ``test`` measure its false-alarm rate."""

    calibration: int = Field(500, ge=1)
    test: int = Field(800, ge=1)


class Solver(_Section):
    """The integrator of every replication (:data:`uavuq_bayes.solve.SOLVERS`)."""

    name: str = "kvaerno5"
    rtol: float = Field(1e-6, gt=0.0)
    atol: float = Field(1e-6, gt=0.0)

    @field_validator("name")
    @classmethod
    def _known(cls, name: str) -> str:
        if name not in SOLVERS:
            raise _invalid(f"must be one of {', '.join(SOLVERS)}")
        return name


def _magnitude(m: float, info: ValidationInfo) -> float:
    """A magnitude in the range of its entry's fault type (faults.KINDS)."""
    kind = info.data.get("type")
    problem = faults.magnitude_problem(kind, m) if kind else None
    if problem:
        raise _invalid(problem)
    return m


class FaultEntry(_Section):
    """One fault type of the campaign and the magnitudes it is injected with
    (:mod:`~uavuq_bayes.health.faults`); ``element`` only for ``switch_open``."""

    type: str
    magnitudes: Annotated[
        tuple[Annotated[float, AfterValidator(_magnitude)], ...],
        BeforeValidator(_tuple),
        Field(min_length=1),
    ]
    element: Annotated[tuple[int, int], BeforeValidator(_tuple)] = faults.DEFAULT_SWITCH

    @field_validator("type")
    @classmethod
    def _observable(cls, kind: str) -> str:
        if kind not in faults.KINDS:
            raise _invalid(f"unknown fault type (known: {', '.join(faults.KINDS)})")
        if kind == "pwm_frequency_drop":
            raise _invalid(
                "pwm_frequency_drop has no observable effect here: the campaign's ESC is "
                "self-commutated and f acts only in open-loop commutation (physics/esc.py)"
            )
        return kind

    @field_validator("element")
    @classmethod
    def _switch(cls, element: tuple[int, int], info: ValidationInfo) -> tuple[int, int]:
        kind = info.data.get("type")
        if kind is None:
            return element
        if kind != "switch_open":
            raise _invalid("only switch_open has an element")
        problem = faults.switch_problem(element)
        if problem:
            raise _invalid(problem)
        return element

    def fault(self, magnitude: float, onset: float) -> faults.Fault:
        return faults.make_fault(self.type, magnitude, onset, self.element)


DEFAULT_FAULTS = (
    FaultEntry(type="switch_open", element=(2, 3), magnitudes=(0.01, 0.03, 0.1)),
    FaultEntry(type="winding_resistance", magnitudes=(0.02, 0.05, 0.2)),
    FaultEntry(type="friction", magnitudes=(0.1, 0.3, 1.0)),
    FaultEntry(type="battery_resistance", magnitudes=(0.02, 0.05, 0.2)),
    FaultEntry(type="capacity_fade", magnitudes=(0.1, 0.3, 0.6)),
)


class Campaign(_Section):
    """A fault-assessment campaign. Monitoring starts after ``warmup_s`` of unmonitored hover
    (the cell's 6 s and 46 s overpotential lags have settled, as they have in flight) and lasts
    ``horizon_s``; residuals are referenced to ``baseline_s``; faults start at ``onsets_s``
    (s from the start of monitoring). ``replications`` per fault, magnitude and onset;
    ``budget_replications`` per uncertainty category; ``chunk_size`` runs per compiled batch."""

    operating_point: OperatingPoint = OperatingPoint()
    warmup_s: float = Field(120.0, ge=0.0)
    horizon_s: float = Field(30.0, gt=0.0)
    baseline_s: Pair = (0.0, 4.0)
    onsets_s: Numbers = (8.0, 16.0)
    sensors: Sensors = Sensors()
    inputs: Inputs = Inputs()
    detector: DetectorSettings = DetectorSettings()
    healthy: HealthyRuns = HealthyRuns()
    replications: int = Field(20, ge=1)
    budget_replications: int = Field(48, ge=2)  # a spread needs two
    faults: Annotated[
        tuple[FaultEntry, ...],
        BeforeValidator(_tuple),
        Field(min_length=1),
    ] = DEFAULT_FAULTS
    solver: Solver = Solver()
    chunk_size: int = Field(32, ge=1)
    _source: str = PrivateAttr("defaults")

    @field_validator("faults")
    @classmethod
    def _unique_types(cls, entries: tuple[FaultEntry, ...]) -> tuple[FaultEntry, ...]:
        kinds = [e.type for e in entries]
        if len(set(kinds)) != len(kinds):
            raise _invalid("each fault type may appear once (merge the magnitudes)")
        return entries

    @model_validator(mode="after")
    def _consistent(self) -> Campaign:
        """Rules between keys; each message starts with the key it names."""
        start, end = self.baseline_s
        if not 0.0 <= start < end < self.horizon_s:
            raise _invalid("baseline_s: must be [start, end] with 0 <= start < end < horizon_s")
        if not all(end < t < self.horizon_s for t in self.onsets_s):
            raise _invalid(
                f"onsets_s: must lie after the baseline window (> {end:g} s) and before "
                f"horizon_s ({self.horizon_s:g} s)"
            )
        ratio = self.sensors.speed_hz / self.sensors.battery_hz
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise _invalid("sensors.speed_hz: must be a whole multiple of sensors.battery_hz")
        det, needed = self.detector, self.detector.calibration_needed
        if self.healthy.calibration < needed:
            raise _invalid(
                f"healthy.calibration: {self.healthy.calibration} runs cannot bound a "
                f"false-alarm rate of {det.false_alarm_rate:g} with confidence "
                f"{det.confidence:g}: need at least {needed}"
            )
        if det.isolation_window_s < 2.0 / self.sensors.battery_hz:
            raise _invalid(
                "detector.isolation_window_s: must span two battery samples "
                f"({2.0 / self.sensors.battery_hz:g} s)"
            )
        return self

    @property
    def source(self) -> str:
        """The file the campaign was read from (``"defaults"`` without one)."""
        return self._source

    @property
    def n_fast(self) -> int:
        return round(self.horizon_s * self.sensors.speed_hz) + 1

    @property
    def ts(self) -> np.ndarray:
        """The fast (speed) sample times (s), from 0 to the horizon."""
        return np.arange(self.n_fast) / self.sensors.speed_hz

    @property
    def ratio(self) -> int:
        """Fast samples per battery sample."""
        return round(self.sensors.speed_hz / self.sensors.battery_hz)

    @property
    def slow_index(self) -> np.ndarray:
        """Fast-grid indices of the battery samples, at ``1, 2, ... / battery_hz``."""
        return np.arange(self.ratio, self.n_fast, self.ratio)

    def times(self, channel: str) -> np.ndarray:
        return self.ts if channel == CHANNELS[0] else self.ts[self.slow_index]


def load_campaign(path=None) -> Campaign:
    """The campaign of a YAML file (its keys over the defaults), or the default one."""
    if path is None:
        return Campaign()
    content = read_yaml(path, "campaign config")
    campaign = validate(Campaign, content, str(path))
    campaign._source = str(path)
    return campaign
