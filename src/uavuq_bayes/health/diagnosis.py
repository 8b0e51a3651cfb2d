"""Fault detection and isolation with bounds from the healthy posterior predictive.

**Measurements** (what a small UAV logs): rotor speed at ``speed_hz`` (100 Hz) with noise
``sigma_omega``; pack voltage and battery current at ``battery_hz`` (1 Hz) with ``sigma_v`` and
``sigma_i``, the current being the mean over each sample interval (a coulomb counter's reading).

**Healthy posterior predictive**: replications of the healthy powertrain at a hover operating
point, each with its own draw of every uncertainty source, tagged by its registry category. A
run starts from the motor's equilibrium on a rested cell and hovers ``warmup_s`` unmonitored
before the monitored horizon. It integrates the ``"dq"`` mode (rotor-frame averages; a switch
fault acts there through its positive-sequence voltage, see :mod:`~uavuq_bayes.health.faults`),
the only one cheap enough for thousands of replications of minutes of flight.

* ``model_parameter``: a posterior draw of the cell (``q_mobile``, ``R_o``) and of the motor
  (``B, J, R_s, L_M, k_e``); a component without a posterior draws from its registry priors;
* ``measure_equipment``: sensor noise with the same draw's ``sigma_*`` (a noise scale no
  posterior gives is drawn from its registry prior);
* ``input_external``: the propeller load off nominal by ``C_q_multiplier`` (registry prior);
* ``input_operational``: an unknown band-limited jitter of the throttle the model is given;
* ``input_initial_condition``: the initial state of charge ``soc_0`` (registry prior);
* ``method_numerical``: the solver's tolerance, measured as the deviation from a tight solve.

**Indicators**. Residuals ``e = y - mu(t)`` against the predictive mean ``mu``, referenced to
their own mean over an in-flight baseline window (the first seconds monitored, before any onset):
the run-constant part of a parameter or load draw shifts a whole run and is no fault, and this
takes it out. ``z = r / s(t)`` standardises them by the healthy predictive spread ``s(t)``.
Per channel a two-sided CUSUM ``S± = max(0, S± ± z - kappa)`` (recursive, the GLR for a mean
shift of ``2 kappa`` standard deviations); the run's indicator is ``G(t) = max_c g_c(t) /
scale_c`` with ``g_c = max(S+, S-)`` and ``scale_c`` the median healthy maximum of channel
``c`` (so that a fast and a slow channel weigh alike).

**Threshold** for a stated false-alarm rate ``alpha`` per run: an order statistic of ``max_t G``
over ``N`` healthy calibration runs (each scored against references fitted without it,
:func:`fit_detector`), the smallest that keeps the rate below ``alpha`` with probability
``confidence`` over calibration sets (:func:`pac_threshold`; distribution-free for exchangeable
runs). The rate is then measured on separate healthy test runs, with a Clopper-Pearson
interval. After an alarm the CUSUMs restart.

**Isolation** compares fault hypotheses by their posterior probabilities given the data from
the end of the baseline to ``isolation_window_s`` after the alarm: each channel's residual means
over :data:`N_ISOLATION_WINDOWS` windows (so that a step, a lagged step and a ramp differ). Under
hypothesis ``k`` with magnitude ``m`` and onset ``tau`` their mean is the fault's simulated
response (nominal model, :mod:`~uavuq_bayes.health.faults`) from ``tau``, and their covariance
the healthy predictive one over the same windows (calibration runs): a Gaussian likelihood whose
spread carries every uncertainty source above. Magnitude (log-spaced grid) and onset (every
battery sample before the alarm) are marginalised, hypotheses are equally likely a priori, and
the most probable one is the isolation. This uses the physics' fault signatures
rather than a classifier: no labelled fault data are needed (there are none for a new UAV), a
new fault type is one more hypothesis, and the healthy uncertainty enters the decision instead
of being learnt away on the same simulator the campaign then scores.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
import scipy.linalg
import scipy.special
import scipy.stats
import xarray as xr
import yaml

from uavuq_bayes import io
from uavuq_bayes.errors import InputError
from uavuq_bayes.health import faults
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.physics import propeller as prop
from uavuq_bayes.probabilistic import battery as battery_model
from uavuq_bayes.probabilistic import motor as motor_model
from uavuq_bayes.uncertainty import propagation
from uavuq_bayes.uncertainty.taxonomy import Category, get

CHANNELS = ("speed_rad_s", "battery_voltage_v", "battery_current_a")
NOISE = {
    "speed_rad_s": "sigma_omega",
    "battery_voltage_v": "sigma_v",
    "battery_current_a": "sigma_i",
}
BATTERY_PARAMETERS = battery_model.CALIBRATED  # q_mobile, R_o
MOTOR_PARAMETERS = motor_model.PARAMETER_NAMES  # B, J, R_s, L_M, k_e
POSTERIOR_VARIABLES = {
    "battery": (*BATTERY_PARAMETERS, "sigma_v"),
    "motor": (*MOTOR_PARAMETERS, "sigma_omega"),
}
JITTER = "duty_jitter"  # the throttle jitter: input_operational, not a registered quantity
RANDOM_CATEGORIES = (
    Category.MODEL_PARAMETER,
    Category.MEASURE_EQUIPMENT,
    Category.INPUT_EXTERNAL,
    Category.INPUT_OPERATIONAL,
    Category.INPUT_INITIAL_CONDITION,
)
N_JITTER_TONES = 8
N_SIGNATURE_MAGNITUDES = 12
# Largest signature magnitude of a bounded fault, as a fraction of its bound: a 99 % capacity
# fade empties the cell within the horizon, where the solver then took a million steps (one
# such lane held its vmapped chunk for half an hour); 90 % leaves it most of its charge.
SIGNATURE_BOUND_FRACTION = 0.9
MAX_STEPS = 100_000  # per solve; the campaign's runs take 80-1700 (benchmarks/RESULTS.md)
N_ISOLATION_WINDOWS = 6
INDICATOR_BLOCK = 64  # runs per compiled CUSUM call
TIGHT_TOLERANCE = 1e-10  # the reference solve of the method_numerical check
OUTPUT_FILES = (
    "detection.csv", "roc.csv", "confusion.csv", "uncertainty_budget.csv", "runs.nc",
    "summary.json", "roc.png", "confusion.png", "delays.png", "indicator_bounds.png",
)  # fmt: skip

DEFAULT_FAULTS = (
    {"type": "switch_open", "element": [2, 3], "magnitudes": [0.01, 0.03, 0.1]},
    {"type": "winding_resistance", "magnitudes": [0.02, 0.05, 0.2]},
    {"type": "friction", "magnitudes": [0.1, 0.3, 1.0]},
    {"type": "battery_resistance", "magnitudes": [0.02, 0.05, 0.2]},
    {"type": "capacity_fade", "magnitudes": [0.1, 0.3, 0.6]},
)
DEFAULTS: dict[str, Any] = {
    # Hover on a 6S pack; c_q = 2e-4 (C_Q = 0.008 per rev^2, an APC-like 15 in propeller)
    # draws 1.5 A: the reference's c_q = 5.4e-7 leaves the battery all but unloaded.
    "operating_point": {"duty": 0.8, "n_series": 6, "c_q": 2.0e-4},
    # Monitoring starts after warmup_s of hover (not monitored): the cell's 6 s and 46 s
    # overpotential lags have settled, as they have in flight.
    "warmup_s": 120.0,
    "horizon_s": 30.0,
    "baseline_s": [0.0, 4.0],
    "onsets_s": [8.0, 16.0],
    "sensors": {"speed_hz": 100.0, "battery_hz": 1.0},
    # Relative sd of the throttle jitter and its band (an assumption: no data).
    "inputs": {"duty_jitter": 0.002, "duty_jitter_band_hz": [0.02, 0.5]},
    # The threshold keeps the per-run false-alarm rate below false_alarm_rate with probability
    # confidence over calibration sets.
    "detector": {
        "false_alarm_rate": 0.01,
        "confidence": 0.99,
        "cusum_drift": 0.5,
        "isolation_window_s": 4.0,
    },
    "healthy": {"calibration": 500, "test": 800},
    "replications": 20,
    "budget_replications": 48,
    "faults": list(DEFAULT_FAULTS),
    "solver": {"name": "kvaerno5", "rtol": 1e-6, "atol": 1e-6},
    "chunk_size": 32,
}
FAULT_KEYS = ("type", "magnitudes", "element")


# --------------------------------------------------------------------------- campaign config


@dataclasses.dataclass(frozen=True)
class FaultSpec:
    kind: str
    magnitudes: tuple[float, ...]
    element: tuple[int, int] = faults.DEFAULT_SWITCH

    def fault(self, magnitude: float, onset: float) -> faults.Fault:
        return faults.make_fault(self.kind, magnitude, onset, self.element)


@dataclasses.dataclass(frozen=True)
class Campaign:
    """A fault-assessment campaign (see :data:`DEFAULTS` and workflows/fault_assessment.yaml)."""

    duty: float
    n_series: int
    c_q: float
    warmup_s: float
    horizon_s: float
    baseline_s: tuple[float, float]
    onsets_s: tuple[float, ...]
    speed_hz: float
    battery_hz: float
    duty_jitter: float
    jitter_band_hz: tuple[float, float]
    false_alarm_rate: float
    confidence: float
    cusum_drift: float
    isolation_window_s: float
    n_calibration: int
    n_test: int
    replications: int
    budget_replications: int
    faults: tuple[FaultSpec, ...]
    solver: str
    rtol: float
    atol: float
    chunk_size: int
    source: str = "defaults"

    @property
    def ts(self) -> np.ndarray:
        """The fast (speed) sample times (s), from 0 to the horizon."""
        return np.arange(self.n_fast) / self.speed_hz

    @property
    def n_fast(self) -> int:
        return round(self.horizon_s * self.speed_hz) + 1

    @property
    def ratio(self) -> int:
        """Fast samples per battery sample."""
        return round(self.speed_hz / self.battery_hz)

    @property
    def slow_index(self) -> np.ndarray:
        """Fast-grid indices of the battery samples, at ``1, 2, ... / battery_hz``."""
        return np.arange(self.ratio, self.n_fast, self.ratio)

    def times(self, channel: str) -> np.ndarray:
        return self.ts if channel == CHANNELS[0] else self.ts[self.slow_index]


def _merge(defaults: Mapping, given: Mapping, where: str) -> dict:
    merged = dict(defaults)
    for key, value in given.items():
        if key not in defaults:
            raise InputError(f"{where}: unknown key {key!r} (known: {', '.join(defaults)})")
        if isinstance(defaults[key], Mapping):
            if not isinstance(value, Mapping):
                raise InputError(f"{where}.{key}: expected a mapping")
            value = _merge(defaults[key], value, f"{where}.{key}")
        merged[key] = value
    return merged


def _number(value, where: str, *, positive=True, integer=False) -> float:
    kinds = (int,) if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, kinds) or not math.isfinite(value):
        raise InputError(
            f"{where}: expected a {'whole' if integer else 'finite'} number, got {value!r}"
        )
    if positive and not value > 0:
        raise InputError(f"{where}: must be positive, got {value!r}")
    return value


def _numbers(value, where: str, length: int | None = None) -> tuple[float, ...]:
    if not isinstance(value, list) or not value or (length and len(value) != length):
        n = f"{length} " if length else "a non-empty list of "
        raise InputError(f"{where}: expected {n}numbers, got {value!r}")
    return tuple(float(_number(v, f"{where}[{i}]", positive=False)) for i, v in enumerate(value))


def _fault_specs(entries, where: str) -> tuple[FaultSpec, ...]:
    if not isinstance(entries, list) or not entries:
        raise InputError(f"{where}: expected a non-empty list of faults")
    specs = []
    for i, entry in enumerate(entries):
        here = f"{where}[{i}]"
        if not isinstance(entry, Mapping) or "type" not in entry or "magnitudes" not in entry:
            raise InputError(f"{here}: expected a mapping with 'type' and 'magnitudes'")
        unknown = [k for k in entry if k not in FAULT_KEYS]
        if unknown:
            raise InputError(f"{here}: unknown key {unknown[0]!r} (known: {', '.join(FAULT_KEYS)})")
        kind = entry["type"]
        if kind not in faults.KINDS:
            raise InputError(
                f"{here}.type: unknown fault type {kind!r} (known: {', '.join(faults.KINDS)})"
            )
        if kind == "pwm_frequency_drop":
            raise InputError(
                f"{here}.type: pwm_frequency_drop has no observable effect here: the campaign's "
                "ESC is self-commutated and f acts only in open-loop commutation (physics/esc.py)"
            )
        if "element" in entry and kind != "switch_open":
            raise InputError(f"{here}.element: only switch_open has an element")
        magnitudes = _numbers(entry["magnitudes"], f"{here}.magnitudes")
        spec = FaultSpec(kind, magnitudes, tuple(entry.get("element", faults.DEFAULT_SWITCH)))
        for j, m in enumerate(magnitudes):
            try:
                spec.fault(m, 0.0)
            except InputError as err:
                raise InputError(f"{here}.magnitudes[{j}]: {err}") from None
        specs.append(spec)
    kinds = [s.kind for s in specs]
    if len(set(kinds)) != len(kinds):
        raise InputError(f"{where}: each fault type may appear once (merge the magnitudes)")
    return tuple(specs)


def campaign_from_mapping(content: Mapping, source: str = "defaults") -> Campaign:
    """Check a campaign mapping against :data:`DEFAULTS` (unknown keys, types, ranges)."""
    s = _merge(DEFAULTS, content, source)
    op, sen, inp, det, hea, sol = (
        s[k] for k in ("operating_point", "sensors", "inputs", "detector", "healthy", "solver")
    )
    w = source
    duty = _number(op["duty"], f"{w}: operating_point.duty")
    if duty > 1:
        raise InputError(f"{w}: operating_point.duty must lie in (0, 1], got {duty!r}")
    horizon = _number(s["horizon_s"], f"{w}: horizon_s")
    baseline = _numbers(s["baseline_s"], f"{w}: baseline_s", 2)
    if not 0 <= baseline[0] < baseline[1] < horizon:
        raise InputError(f"{w}: baseline_s must be [start, end] with 0 <= start < end < horizon_s")
    onsets = _numbers(s["onsets_s"], f"{w}: onsets_s")
    if not all(baseline[1] < t < horizon for t in onsets):
        raise InputError(
            f"{w}: onsets_s must lie after the baseline window (> {baseline[1]:g} s) and before "
            f"horizon_s ({horizon:g} s)"
        )
    speed_hz = _number(sen["speed_hz"], f"{w}: sensors.speed_hz")
    battery_hz = _number(sen["battery_hz"], f"{w}: sensors.battery_hz")
    ratio = speed_hz / battery_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise InputError(f"{w}: sensors.speed_hz must be a whole multiple of sensors.battery_hz")
    band = _numbers(inp["duty_jitter_band_hz"], f"{w}: inputs.duty_jitter_band_hz", 2)
    if not 0 < band[0] <= band[1]:
        raise InputError(f"{w}: inputs.duty_jitter_band_hz must be [low, high], 0 < low <= high")
    alpha = _number(det["false_alarm_rate"], f"{w}: detector.false_alarm_rate")
    if alpha >= 1:
        raise InputError(f"{w}: detector.false_alarm_rate must lie in (0, 1), got {alpha!r}")
    confidence = _number(det["confidence"], f"{w}: detector.confidence")
    if confidence >= 1:
        raise InputError(f"{w}: detector.confidence must lie in (0, 1), got {confidence!r}")
    n_cal = _number(hea["calibration"], f"{w}: healthy.calibration", integer=True)
    needed = math.ceil(math.log(1 - confidence) / math.log(1 - alpha))
    if n_cal < needed:
        raise InputError(
            f"{w}: healthy.calibration = {n_cal} runs cannot bound a false-alarm rate of "
            f"{alpha:g} with confidence {confidence:g}: need at least {needed}"
        )
    window = _number(det["isolation_window_s"], f"{w}: detector.isolation_window_s")
    if window < 2.0 / battery_hz:
        raise InputError(
            f"{w}: detector.isolation_window_s must span two battery samples ({2 / battery_hz:g} s)"
        )
    from uavuq_bayes.solve import SOLVERS

    if sol["name"] not in SOLVERS:
        raise InputError(
            f"{w}: solver.name must be one of {', '.join(SOLVERS)}, got {sol['name']!r}"
        )
    return Campaign(
        duty=float(duty),
        n_series=int(_number(op["n_series"], f"{w}: operating_point.n_series", integer=True)),
        c_q=float(_number(op["c_q"], f"{w}: operating_point.c_q")),
        warmup_s=float(_number(s["warmup_s"], f"{w}: warmup_s", positive=False)),
        horizon_s=float(horizon),
        baseline_s=baseline,
        onsets_s=onsets,
        speed_hz=float(speed_hz),
        battery_hz=float(battery_hz),
        duty_jitter=float(_number(inp["duty_jitter"], f"{w}: inputs.duty_jitter", positive=False)),
        jitter_band_hz=band,
        false_alarm_rate=float(alpha),
        confidence=float(confidence),
        cusum_drift=float(_number(det["cusum_drift"], f"{w}: detector.cusum_drift")),
        isolation_window_s=float(window),
        n_calibration=int(n_cal),
        n_test=int(_number(hea["test"], f"{w}: healthy.test", integer=True)),
        replications=int(_number(s["replications"], f"{w}: replications", integer=True)),
        budget_replications=int(
            _number(s["budget_replications"], f"{w}: budget_replications", integer=True)
        ),
        faults=_fault_specs(s["faults"], f"{w}: faults"),
        solver=sol["name"],
        rtol=float(_number(sol["rtol"], f"{w}: solver.rtol")),
        atol=float(_number(sol["atol"], f"{w}: solver.atol")),
        chunk_size=int(_number(s["chunk_size"], f"{w}: chunk_size", integer=True)),
        source=source,
    )


def load_campaign(path: str | Path | None = None) -> Campaign:
    """The campaign of a YAML file (its keys over :data:`DEFAULTS`), or the default one."""
    if path is None:
        return campaign_from_mapping({})
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: campaign config not found")
    try:
        content = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise InputError(f"{path}: not valid YAML ({err})".replace("\n", " ")) from None
    if not isinstance(content, Mapping):
        raise InputError(f"{path}: expected a mapping of campaign settings")
    return campaign_from_mapping(content, str(path))


# --------------------------------------------------------------------------- healthy model


@dataclasses.dataclass(frozen=True)
class HealthyModel:
    """Posterior draws per component (``"battery"``, ``"motor"``): name -> ``(n_draws,)``, and
    the cell's fixed parameters (the battery fit's). A component absent from ``draws`` takes its
    parameters and noise scale from the registry's priors."""

    draws: Mapping[str, Mapping[str, np.ndarray]]
    files: Mapping[str, str]
    battery: bat.BatteryParams = dataclasses.field(default_factory=bat.BatteryParams)

    def source(self, name: str) -> str:
        for component, values in self.draws.items():
            if name in values:
                return f"posterior {self.files[component]}"
        return "registry prior"


def _posterior_kind(posterior: xr.Dataset, path: Path) -> str:
    names = set(posterior.data_vars)
    hits = [kind for kind, need in POSTERIOR_VARIABLES.items() if names & set(need[:-1])]
    if len(hits) != 1:
        raise InputError(
            f"{path}: cannot tell a battery posterior ({', '.join(POSTERIOR_VARIABLES['battery'])}) "
            f"from a motor one ({', '.join(POSTERIOR_VARIABLES['motor'])}): it has "
            f"{', '.join(sorted(names)) or 'no variables'}"
        )
    kind = hits[0]
    missing = [n for n in POSTERIOR_VARIABLES[kind] if n not in names]
    if missing:
        raise InputError(f"{path}: {kind} posterior lacks variable {missing[0]!r}")
    return kind


def read_posteriors(paths: Sequence[str | Path]) -> HealthyModel:
    """The healthy model from ``uavuq fit`` posteriors (ArviZ NetCDF): at most one battery and
    one motor posterior, told apart by their variables."""
    import arviz as az

    draws, files, battery = {}, {}, bat.BatteryParams()
    for p in paths:
        path = Path(p)
        if not path.is_file():
            raise InputError(f"{path}: posterior file not found")
        try:
            idata = az.from_netcdf(path)
        except (OSError, ValueError) as err:
            raise InputError(f"{path}: not an ArviZ NetCDF file ({err})") from None
        if "posterior" not in idata.groups():
            raise InputError(f"{path}: has no posterior group")
        posterior = idata.posterior
        kind = _posterior_kind(posterior, path)
        if kind in draws:
            raise InputError(f"{path}: a second {kind} posterior (first: {files[kind]})")
        names = {n: n for n in POSTERIOR_VARIABLES[kind]}
        if kind == "motor" and "sigma_current" in posterior:
            # The motor fit's current is the DC supply current, the battery current here.
            names["sigma_i"] = "sigma_current"
        values = {}
        for name, variable in names.items():
            v = np.asarray(posterior[variable].stack(sample=("chain", "draw")).values, dtype=float)
            if v.ndim != 1:
                raise InputError(
                    f"{path}: posterior variable {variable!r} is not a scalar per draw"
                )
            if not (np.all(np.isfinite(v)) and np.all(v > 0)):
                raise InputError(
                    f"{path}: posterior variable {variable!r} must be positive and finite"
                )
            values[name] = v
        if kind == "battery":
            # The fit's fixed cell parameters, and its draws read as its own module reads them.
            batched = battery_model.battery_params_from_posterior(idata)
            values |= {n: np.asarray(getattr(batched, n)) for n in BATTERY_PARAMETERS}
            battery = dataclasses.replace(
                batched, **{n: float(values[n].mean()) for n in BATTERY_PARAMETERS}
            )
        draws[kind], files[kind] = values, str(path)
    return HealthyModel(draws, files, battery)


def check_coverage(campaign: Campaign, model: HealthyModel) -> None:
    """Each fault needs the posterior of the component it hits (the ESC's is the motor's)."""
    for spec in campaign.faults:
        component = faults.KINDS[spec.kind].component
        needed = "battery" if component == "battery" else "motor"
        if needed not in model.draws:
            raise InputError(
                f"{campaign.source}: fault {spec.kind} needs the {needed} posterior "
                f"(--posterior {needed.upper()}.nc from uavuq fit {needed})"
            )


# --------------------------------------------------------------------------- replications


class Jitter(eqx.Module):
    """Throttle ``duty (1 + a sqrt(2/K) sum_k cos(2 pi nu_k t + phi_k))`` from ``start`` on (a
    constant ``duty`` before): sd ``a``, band-limited to the tones' frequencies ``nu_k``."""

    duty: jax.Array
    amplitude: jax.Array
    freqs: jax.Array
    phases: jax.Array
    start: float = 0.0  # s

    def __call__(self, t):
        tones = jnp.cos(2.0 * jnp.pi * self.freqs * t + self.phases)
        jitter = self.amplitude * jnp.sqrt(2.0 / tones.size) * jnp.sum(tones)
        return self.duty * (1.0 + jnp.where(t >= self.start, jitter, 0.0))


class Replications(eqx.Module):
    """One row per run: parameter values, inputs, noise scales and the fault."""

    values: dict[str, jax.Array]  # parameter draws, C_q_multiplier, soc_0, sigma_*
    battery: bat.BatteryParams  # the fixed cell parameters, repeated per row
    jitter_amplitude: jax.Array
    freqs: jax.Array  # (n, K)
    phases: jax.Array  # (n, K)
    fault: faults.Fault
    noise_key: jax.Array


def _prior(name: str):
    return get(name).prior()


def sample_replications(
    model: HealthyModel,
    campaign: Campaign,
    key: jax.Array,
    fault_list: Sequence[faults.Fault],
    active: Sequence[Category] = RANDOM_CATEGORIES,
) -> Replications:
    """Draw one replication per fault of ``fault_list``; categories not ``active`` are held at
    their nominal value (posterior or prior mean; no noise, no jitter, nominal load)."""
    n = len(fault_list)
    k_draw, k_prior, k_freq, k_phase, k_noise = jax.random.split(key, 5)
    values: dict[str, np.ndarray] = {}
    for i, (_, draws) in enumerate(sorted(model.draws.items())):
        n_draws = len(next(iter(draws.values())))
        index = np.asarray(jax.random.randint(jax.random.fold_in(k_draw, i), (n,), 0, n_draws))
        for name, v in draws.items():
            on = get(name).category in active
            values[name] = v[index] if on else np.full(n, v.mean())
    names = (*BATTERY_PARAMETERS, *MOTOR_PARAMETERS, "C_q_multiplier", "soc_0", *NOISE.values())
    for i, name in enumerate(names):
        if name in values:
            continue
        prior = _prior(name)
        if get(name).category in active:
            values[name] = np.asarray(prior.sample(jax.random.fold_in(k_prior, i), (n,)))
        else:
            values[name] = np.full(n, float(prior.mean))
    for name in NOISE.values():
        if Category.MEASURE_EQUIPMENT not in active:
            values[name] = np.zeros(n)
    low, high = campaign.jitter_band_hz
    jitter_on = Category.INPUT_OPERATIONAL in active
    return Replications(
        values={k: jnp.asarray(v, dtype=jnp.float64) for k, v in values.items()},
        battery=jax.tree.map(
            lambda x: np.broadcast_to(np.asarray(x, dtype=float), (n, *np.shape(x))), model.battery
        ),
        jitter_amplitude=jnp.full(n, campaign.duty_jitter if jitter_on else 0.0),
        freqs=jax.random.uniform(k_freq, (n, N_JITTER_TONES), minval=low, maxval=high),
        phases=jax.random.uniform(k_phase, (n, N_JITTER_TONES), maxval=2.0 * jnp.pi),
        fault=faults.stack(fault_list),
        noise_key=jax.random.split(k_noise, n),
    )


def powertrain_params(campaign: Campaign, rep: Replications) -> pt.PowertrainParams:
    """One replication's powertrain: its cell, its parameter draws and its load."""
    values = rep.values
    return pt.PowertrainParams(
        battery=dataclasses.replace(rep.battery, **{n: values[n] for n in BATTERY_PARAMETERS}),
        motor=dataclasses.replace(mot.MotorParams(), **{n: values[n] for n in MOTOR_PARAMETERS}),
        propeller=prop.PropellerParams(c_q=campaign.c_q * values["C_q_multiplier"]),
        n_series=campaign.n_series,
    )


def _simulation_settings(campaign: Campaign) -> Campaign:
    """The campaign with only what a replication's simulation depends on (the cache key)."""
    keep = ("duty", "n_series", "c_q", "warmup_s", "horizon_s", "speed_hz", "battery_hz", "solver",
            "rtol", "atol")  # fmt: skip
    return dataclasses.replace(campaign_from_mapping({}), **{k: getattr(campaign, k) for k in keep})


def hover_state(params: pt.PowertrainParams, duty, soc) -> jax.Array:
    """A rested cell at ``soc`` driving the motor at its equilibrium (``"dq"`` state): the
    steady speed at the cell's voltage and the currents that make the current rates zero."""
    y = pt.initial_state(params, soc)
    voltage = pt.supply_voltage(params, y)
    y = y.at[mot.OMEGA_M].set(pt.steady_speed(params, voltage, duty))
    currents = pt.MOTOR.start + mot.I_Q, pt.MOTOR.start + mot.I_D + 1

    def current_rates(i):
        return pt.rates(params, 0.0, y.at[currents[0] : currents[1]].set(i), duty, None, "dq")[
            currents[0] : currents[1]
        ]

    zero = jnp.zeros(2)  # the current rates are affine in the currents
    i = -jnp.linalg.solve(jax.jacfwd(current_rates)(zero), current_rates(zero))
    return y.at[currents[0] : currents[1]].set(i)


@functools.lru_cache(maxsize=8)
def _run_fn(campaign: Campaign) -> Callable:
    """One replication -> its noise-free channels; cached so that propagate() compiles once."""
    ts = jnp.asarray(campaign.ts)
    slow = jnp.asarray(campaign.slow_index)
    ratio = campaign.ratio

    def run(row):
        rep, rtol = row
        params = jax.tree.map(jnp.asarray, powertrain_params(campaign, rep))
        # The warm-up only settles the cell: at a constant throttle it takes a few steps.
        duty = Jitter(jnp.asarray(campaign.duty), rep.jitter_amplitude, rep.freqs, rep.phases,
                      campaign.warmup_s)  # fmt: skip
        kw = dict(mode="dq", solver=campaign.solver, rtol=rtol,
                  atol=rtol * campaign.atol / campaign.rtol, max_steps=MAX_STEPS)  # fmt: skip
        y0 = hover_state(params, duty(0.0), rep.values["soc_0"])
        # One run through warm-up and horizon, saved over the horizon; onsets count from its start.
        fault = dataclasses.replace(rep.fault, onset=rep.fault.onset + campaign.warmup_s)
        ys = faults.trajectory(params, fault, duty, ts + campaign.warmup_s, y0=y0, **kw)
        voltage = jax.vmap(
            lambda t, y: pt.supply_voltage(faults.params_at(params, rep.fault, t), y)
        )(ts[slow], ys[slow])  # (monitored times against monitored onsets)
        charge = ys[:, pt.Q_DRAWN]
        current = (charge[slow] - charge[slow - ratio]) * campaign.battery_hz
        return {CHANNELS[0]: ys[:, mot.OMEGA_M], CHANNELS[1]: voltage, CHANNELS[2]: current}

    return run


def simulate(campaign: Campaign, reps: Replications, rtol=None) -> dict:
    """Noise-free channels of every replication: name -> ``(n, n_samples)`` (NumPy).

    ``rtol``: per-replication relative tolerances (default the campaign's). The lanes of one
    vmapped solve advance together, so a chunk runs as long as its slowest lane, and lanes
    whose solves differ in shape slow each other down: 16 runs mixing healthy ones (whose
    faulted segment is empty) with faulted ones took 2.5-3.5 s against 0.5-0.7 s for 16 of
    either alone (mixing fault kinds or onsets cost nothing), and one tight-tolerance run sets
    the pace of its whole chunk (2.6x). Runs are therefore grouped by
    (faulted, tolerance), each group padded to whole chunks with copies of its own rows, so
    that every call runs the one compilation of ``chunk_size`` rows on homogeneous lanes.
    """
    n = reps.jitter_amplitude.shape[0]
    tol = np.broadcast_to(np.asarray(campaign.rtol if rtol is None else rtol, dtype=float), (n,))
    faulted = np.isfinite(np.asarray(reps.fault.onset))
    chunk = campaign.chunk_size
    kinds = dict.fromkeys(zip(faulted, tol, strict=True))
    groups = [np.flatnonzero((faulted == f) & (tol == t)) for f, t in kinds]
    index = np.concatenate([g[np.minimum(np.arange(-(-len(g) // chunk) * chunk), len(g) - 1)]
                            for g in groups])  # fmt: skip
    # NumPy leaves: never weakly typed, so every call meets the same compiled signature.
    rows = jax.tree.map(lambda leaf: np.asarray(leaf)[index], (reps, tol))
    fn = _run_fn(_simulation_settings(campaign))
    out = propagation.propagate(fn, rows, chunk_size=chunk)
    first = np.unique(index, return_index=True)[1]  # each run's first place in the padded order
    out = {name: value[first] for name, value in out.items()}
    bad = np.flatnonzero(~np.all([np.isfinite(v).all(axis=1) for v in out.values()], axis=0))
    if bad.size:
        raise InputError(
            f"campaign: {bad.size} run(s) did not complete within {MAX_STEPS} solver steps "
            f"(first: row {bad[0]} of {n}); lower the largest fault magnitudes or the horizon"
        )
    return out


def measure(clean: Mapping[str, np.ndarray], reps: Replications) -> dict[str, np.ndarray]:
    """Add each sensor's noise (its ``sigma_*`` of the replication) to the clean channels."""
    out = {}
    for i, name in enumerate(CHANNELS):
        x = clean[name]
        eps = jax.vmap(
            lambda k, i=i, s=x.shape[1:]: jax.random.normal(jax.random.fold_in(k, i), s)
        )(reps.noise_key)
        out[name] = x + np.asarray(reps.values[NOISE[name]])[:, None] * np.asarray(eps)
    return out


# --------------------------------------------------------------------------- detection


@dataclasses.dataclass(frozen=True)
class Detector:
    """Residual references, spreads and the calibrated CUSUM threshold (see module docstring)."""

    mean: Mapping[str, np.ndarray]  # healthy predictive mean per channel, (n_samples,)
    sd: Mapping[str, np.ndarray]  # spread of the baseline-referenced residual, (n_samples,)
    baseline: Mapping[str, np.ndarray]  # bool masks of the baseline samples
    monitored: Mapping[str, np.ndarray]  # bool masks of the monitored samples (after baseline)
    kappa: float
    scale: np.ndarray  # (C,)
    threshold: float


def _masks(campaign: Campaign):
    b0, b1 = campaign.baseline_s
    times = {c: campaign.times(c) for c in CHANNELS}
    baseline = {c: (t >= b0 - 1e-9) & (t <= b1 + 1e-9) for c, t in times.items()}
    monitored = {c: t > b1 + 1e-9 for c, t in times.items()}
    return baseline, monitored


def referenced(measured: Mapping[str, np.ndarray], mean, baseline) -> dict[str, np.ndarray]:
    """Residuals ``y - mean``, less their mean over the baseline window."""
    out = {}
    for c in CHANNELS:
        e = measured[c] - mean[c]
        out[c] = e - e[:, baseline[c]].mean(axis=1, keepdims=True)
    return out


def _on_fast_grid(campaign: Campaign, per_channel: Mapping[str, np.ndarray], fill=0.0):
    """Stack channels on the fast grid ``(n, n_fast, C)``, battery samples at their indices."""
    n = per_channel[CHANNELS[0]].shape[0]
    out = np.full((n, campaign.n_fast, len(CHANNELS)), fill, dtype=per_channel[CHANNELS[0]].dtype)
    out[:, :, 0] = per_channel[CHANNELS[0]]
    for j, c in enumerate(CHANNELS[1:], start=1):
        out[:, campaign.slow_index, j] = per_channel[c]
    return out


def cusum(z, mask, kappa, scale, threshold):
    """Two-sided CUSUMs of ``z`` ``(n_t, C)`` where ``mask``; returns per time the indicator
    ``G``, whether it alarmed (then all restart) and the leading excursion's start index."""

    def step(carry, inputs):
        S, start = carry
        k, zk, mk = inputs
        grown = jnp.maximum(0.0, S + jnp.stack([zk - kappa, -zk - kappa], axis=-1))
        new = jnp.where(mk[:, None], grown, S)
        start = jnp.where(mk[:, None] & (S == 0.0) & (new > 0.0), k, start)
        g = new / scale[:, None]
        lead = jnp.argmax(g)
        G = g.reshape(-1)[lead]
        alarm = G > threshold
        return (jnp.where(alarm, 0.0, new), start), (G, alarm, start.reshape(-1)[lead])

    n_t, C = z.shape
    init = (jnp.zeros((C, 2)), jnp.zeros((C, 2), dtype=jnp.int64))
    return jax.lax.scan(step, init, (jnp.arange(n_t), z, mask))[1]


_cusum_batch = jax.jit(jax.vmap(cusum, in_axes=(0, None, None, None, None)))


def indicator(
    campaign: Campaign, detector: Detector, measured, *, scale=None, threshold=np.inf
) -> dict[str, np.ndarray]:
    """``G(t)``, alarms and change-point estimates ``(n, n_fast)`` of measured runs."""
    r = referenced(measured, detector.mean, detector.baseline)
    z = {c: r[c] / detector.sd[c] for c in CHANNELS}
    mask = _on_fast_grid(campaign, {c: detector.monitored[c][None] for c in CHANNELS}, False)[0]
    Z = _on_fast_grid(campaign, z)
    scale = jnp.asarray(detector.scale if scale is None else scale)
    n = len(Z)
    # In blocks of INDICATOR_BLOCK runs (the last one padded): one compilation for any batch.
    Z = np.concatenate([Z, np.zeros((-n % INDICATOR_BLOCK, *Z.shape[1:]))])
    parts = [
        _cusum_batch(Z[i : i + INDICATOR_BLOCK], mask, detector.kappa, scale, threshold)
        for i in range(0, len(Z), INDICATOR_BLOCK)
    ]
    G, alarm, start = (np.concatenate([np.asarray(p[k]) for p in parts])[:n] for k in range(3))
    return {"G": G, "alarm": alarm, "start": start}


def pac_threshold(stats: np.ndarray, alpha: float, confidence: float) -> float:
    """The smallest order statistic of ``N`` healthy run statistics that keeps the false-alarm
    rate at most ``alpha`` with probability ``confidence``.

    For exchangeable runs the rate left above the ``k``-th smallest, ``1 - F(s_(k))``, is
    Beta(N + 1 - k, k) distributed whatever the statistic's distribution ``F``.
    """
    n = len(stats)
    k = np.arange(1, n + 1)
    ok = scipy.stats.beta.cdf(1.0 - alpha, k, n + 1 - k) <= 1.0 - confidence
    if not ok.any():
        raise InputError(
            f"{n} calibration runs cannot bound a false-alarm rate of {alpha:g} with "
            f"confidence {confidence:g}"
        )
    return float(np.sort(stats)[k[ok][0] - 1])


def _reference(campaign: Campaign, clean, measured, rows) -> Detector:
    """A detector (no scale, no threshold yet) referenced to the calibration runs ``rows``:
    the predictive mean of their clean channels, the spread of their referenced residuals."""
    baseline, monitored = _masks(campaign)
    mean = {c: clean[c][rows].mean(axis=0) for c in CHANNELS}
    r = referenced({c: measured[c][rows] for c in CHANNELS}, mean, baseline)
    sd = {c: np.maximum(r[c].std(axis=0, ddof=1), 1e-300) for c in CHANNELS}
    return Detector(mean, sd, baseline, monitored, campaign.cusum_drift, np.ones(len(CHANNELS)),
                    np.inf)  # fmt: skip


def fit_detector(campaign: Campaign, clean, measured) -> Detector:
    """The detector of the calibration runs: references from all of them; channel scales and
    threshold (a false-alarm rate per run of ``false_alarm_rate``, :func:`pac_threshold`) from
    statistics cross-fitted over two folds, each fold's runs scored against the other fold's
    references. Scored against references that include it, a run would look too healthy (its
    own noise is in the spread) and the threshold would come out low."""
    n, C = campaign.n_calibration, len(CHANNELS)
    folds = [np.arange(n) % 2 == k for k in range(2)]
    cross = [_reference(campaign, clean, measured, ~fold) for fold in folds]

    def scored(scale):
        out = np.empty(n)
        for fold, detector in zip(folds, cross, strict=True):
            rows = {c: measured[c][fold] for c in CHANNELS}
            out[fold] = indicator(campaign, detector, rows, scale=scale)["G"].max(axis=1)
        return out

    alone = [scored(np.where(np.arange(C) == j, 1.0, np.inf)) for j in range(C)]
    scale = np.median(np.stack(alone, axis=1), axis=0)
    threshold = pac_threshold(scored(scale), campaign.false_alarm_rate, campaign.confidence)
    full = _reference(campaign, clean, measured, np.ones(n, dtype=bool))
    return dataclasses.replace(full, scale=scale, threshold=threshold)


# --------------------------------------------------------------------------- isolation


@dataclasses.dataclass(frozen=True)
class Isolator:
    """Fault signatures of the nominal model and the healthy calibration residuals."""

    kinds: tuple[str, ...]
    magnitudes: np.ndarray  # (K, J) grid marginalised over
    response: Mapping[str, np.ndarray]  # channel -> (K, J, n_samples): faulted - healthy
    onset: float  # s, onset of the signature runs
    calibration: Mapping[str, np.ndarray]  # channel -> (N_cal, n_samples) referenced residuals


def magnitude_grid(spec: FaultSpec) -> np.ndarray:
    """Log-spaced magnitudes from a quarter of the smallest to twice the largest (in range:
    at most :data:`SIGNATURE_BOUND_FRACTION` of a bounded fault's bound)."""
    kind = faults.KINDS[spec.kind]
    high = 2.0 * max(spec.magnitudes)
    if math.isfinite(kind.max_magnitude):
        high = min(high, max(max(spec.magnitudes), SIGNATURE_BOUND_FRACTION * kind.max_magnitude))
    return np.geomspace(min(spec.magnitudes) / 4.0, high, N_SIGNATURE_MAGNITUDES)


def signature_faults(campaign: Campaign) -> tuple[np.ndarray, list[faults.Fault]]:
    """The magnitude grids ``(K, J)`` and the runs that give the signatures: healthy first,
    then every hypothesis on its grid, onset at the end of the baseline window."""
    onset = campaign.baseline_s[1]
    grids = np.stack([magnitude_grid(s) for s in campaign.faults])
    runs = [faults.healthy()] + [
        spec.fault(m, onset)
        for spec, grid in zip(campaign.faults, grids, strict=True)
        for m in grid
    ]
    return grids, runs


def fit_isolator(campaign: Campaign, grids: np.ndarray, clean, calibration) -> Isolator:
    """The isolator from the nominal model's (posterior means, nominal inputs) clean channels
    of the :func:`signature_faults` runs and the calibration runs' referenced residuals."""
    K, J = grids.shape
    response = {c: (clean[c][1:] - clean[c][:1]).reshape(K, J, -1) for c in CHANNELS}
    kinds = tuple(s.kind for s in campaign.faults)
    return Isolator(kinds, grids, response, campaign.baseline_s[1], calibration)


def _cumsum(x: np.ndarray) -> np.ndarray:
    """Cumulative sums along the last axis with a leading 0: window sums are differences."""
    return np.concatenate([np.zeros((*x.shape[:-1], 1)), np.cumsum(x, axis=-1)], axis=-1)


def isolate(campaign: Campaign, isolator: Isolator, residuals, alarm_s) -> np.ndarray:
    """Posterior probabilities ``(n, K)`` of the fault hypotheses of runs that alarmed at
    ``alarm_s``, from their referenced ``residuals`` up to ``isolation_window_s`` after it.

    The data are each channel's residual means over :data:`N_ISOLATION_WINDOWS` equal windows
    from the end of the baseline to the decision time. Hypothesis ``k`` with magnitude ``m``
    and onset ``tau`` (any battery sample time before the alarm) predicts the signature run's
    response shifted to ``tau``; the covariance is the calibration runs' over the same windows.
    Magnitude and onset are marginalised with uniform weights.
    """
    K, J = isolator.magnitudes.shape
    start = campaign.baseline_s[1]
    period = 1.0 / campaign.battery_hz
    response = {c: _cumsum(isolator.response[c]) for c in CHANNELS}
    calibration = {c: _cumsum(isolator.calibration[c]) for c in CHANNELS}
    probs = np.zeros((len(alarm_s), K))
    for i, alarm in enumerate(alarm_s):
        decision = min(alarm + campaign.isolation_window_s, campaign.horizon_s)
        edges = np.linspace(start, decision, N_ISOLATION_WINDOWS + 1)
        onsets = np.arange(start, alarm + 1e-9, period)
        data, cal, mean = [], [], []
        for c in CHANNELS:
            times = campaign.times(c)
            lo = np.searchsorted(times, edges[:-1] + 1e-9)
            hi = np.searchsorted(times, edges[1:] + 1e-9)
            count = np.maximum(hi - lo, 1)
            run = _cumsum(residuals[c][i])
            data.append((run[hi] - run[lo]) / count)
            cal.append((calibration[c][:, hi] - calibration[c][:, lo]) / count)
            # Sample shift of each hypothesised onset against the signature runs' onset.
            shift = np.round((onsets - isolator.onset) / (times[1] - times[0])).astype(int)
            hi_s = np.maximum(hi[None, :] - shift[:, None], 0)
            lo_s = np.maximum(lo[None, :] - shift[:, None], 0)
            r = response[c]  # (K, J, n + 1)
            mean.append((r[:, :, hi_s] - r[:, :, lo_s]) / count)  # (K, J, onsets, windows)
        data = np.concatenate(data)
        cal = np.concatenate(cal, axis=1)
        mean = np.concatenate(mean, axis=-1).reshape(-1, len(data))
        cov = np.cov(cal, rowvar=False)
        ridge = 1e-9 * np.trace(cov) / len(cov) + 1e-300  # windows without samples
        chol = np.linalg.cholesky(cov + ridge * np.eye(len(cov)))
        white = scipy.linalg.solve_triangular(chol, (data[None, :] - mean).T, lower=True)
        log_lik = -0.5 * np.sum(white**2, axis=0).reshape(K, -1)
        log_post = scipy.special.logsumexp(log_lik, axis=1)
        probs[i] = np.exp(log_post - scipy.special.logsumexp(log_post))
    return probs


# --------------------------------------------------------------------------- campaign


def clopper_pearson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Exact binomial confidence interval of a rate ``k / n``."""
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=level, method="exact")
    return float(ci.low), float(ci.high)


def _first(mask: np.ndarray) -> np.ndarray:
    """Index of the first True per row, -1 where none."""
    return np.where(mask.any(axis=1), mask.argmax(axis=1), -1)


def _detections(campaign: Campaign, ind, free, watch: np.ndarray) -> dict[str, np.ndarray]:
    """Per run, watching from ``watch`` (s; the onset, 0 for healthy runs): any alarm before,
    the first at or after it, its change point, and the indicator's maximum from ``watch`` on
    in the run without restarts (``free``, the ROC's statistic)."""
    ts = campaign.ts
    after = ts[None, :] >= watch[:, None]
    first = _first(ind["alarm"] & after)
    alarmed = first >= 0
    at = np.where(alarmed, first, 0)
    return {
        "alarm_before": (ind["alarm"] & ~after).any(axis=1),
        "alarmed": alarmed,
        "alarm_s": np.where(alarmed, ts[at], np.nan),
        "delay_s": np.where(alarmed, ts[at] - watch, np.nan),
        "change_s": np.where(alarmed, ts[ind["start"][np.arange(len(at)), at]], np.nan),
        "statistic": np.where(after, free["G"], -np.inf).max(axis=1),
    }


def budget_replications(model, campaign, key) -> list[Replications]:
    """Healthy ensembles with one random category active each, then the nominal model twice
    (for the campaign's and a tight solver tolerance)."""
    healthy = [faults.healthy()] * campaign.budget_replications
    groups = [
        sample_replications(model, campaign, jax.random.fold_in(key, i), healthy, active=(c,))
        for i, c in enumerate(RANDOM_CATEGORIES)
    ]
    return groups + [sample_replications(model, campaign, key, [faults.healthy()] * 2, active=())]


def _budget(campaign, detector, reps, clean) -> tuple[pd.DataFrame, dict]:
    """Spread of the healthy residuals and of the indicator with one uncertainty category at a
    time, each ensemble referenced to its own mean; the solver's as the deviation of the nominal
    run from a tight solve."""
    rows, indicator_rows = [], {}
    monitored = detector.monitored
    for category, r_, c_ in zip(RANDOM_CATEGORIES, reps, clean, strict=False):
        measured = measure(c_, r_)
        mean = {c: c_[c].mean(axis=0) for c in CHANNELS}
        r = referenced(measured, mean, detector.baseline)
        for c in CHANNELS:
            sd = r[c][:, monitored[c]].std(axis=0, ddof=1)
            rows.append((category, c, float(np.sqrt(np.mean(sd**2)))))
        stats = indicator(campaign, dataclasses.replace(detector, mean=mean), measured)["G"].max(
            axis=1
        )
        indicator_rows[category.value] = {
            "alarm_rate_alone": float(np.mean(stats > detector.threshold)),
            "max_G_q99_over_threshold": float(np.quantile(stats, 0.99) / detector.threshold),
        }
    nominal = clean[-1]
    loose = {c: nominal[c][:1] for c in CHANNELS}
    tight = {c: nominal[c][1:].mean(axis=0) for c in CHANNELS}
    deviation = referenced(loose, tight, detector.baseline)
    for c in CHANNELS:
        rms = float(np.sqrt(np.mean(deviation[c][0, monitored[c]] ** 2)))
        rows.append((Category.METHOD_NUMERICAL, c, rms))
    frame = pd.DataFrame(rows, columns=["category", "channel", "residual_sd"])
    frame["variance_share"] = frame["residual_sd"] ** 2 / frame.groupby("channel")[
        "residual_sd"
    ].transform(lambda x: np.sum(x**2))
    frame.insert(1, "macro", [c.macro for c in frame["category"]])
    frame["category"] = [c.value for c in frame["category"]]
    total = {c: float(np.sqrt(np.mean(detector.sd[c][monitored[c]] ** 2))) for c in CHANNELS}
    dominant = {
        c: frame.loc[frame[frame["channel"] == c]["residual_sd"].idxmax(), "category"]
        for c in CHANNELS
    }
    dominant_G = max(indicator_rows, key=lambda k: indicator_rows[k]["max_G_q99_over_threshold"])
    return frame, {
        "indicator": indicator_rows,
        "all_sources_residual_sd": total,
        "dominant_by_channel": dominant,
        "dominant_for_indicator": dominant_G,
    }


def _roc(labels, magnitudes, stat_after, healthy_stats, threshold) -> pd.DataFrame:
    grid = np.unique(np.concatenate([healthy_stats, [threshold]]))
    grid = np.concatenate([grid, [np.inf]])
    far = (healthy_stats[None, :] > grid[:, None]).mean(axis=1)
    frames = []
    for kind in dict.fromkeys(labels):
        for m in sorted(set(magnitudes[labels == kind])):
            sel = (labels == kind) & (magnitudes == m)
            pd_ = (stat_after[sel][None, :] > grid[:, None]).mean(axis=1)
            frames.append(pd.DataFrame({"fault": kind, "magnitude": m,
                                        "threshold_over_operating": grid / threshold,
                                        "false_alarm_rate": far, "detection_rate": pd_}))  # fmt: skip
    return pd.concat(frames, ignore_index=True)


def run_campaign(
    campaign: Campaign,
    model: HealthyModel,
    seed: int = 0,
    log: Callable[[str], None] = lambda message: None,
) -> dict[str, Any]:
    """Run the campaign; return its tables, per-run dataset, figures' data and summary."""
    check_coverage(campaign, model)
    t_start = time.perf_counter()
    key = jax.random.PRNGKey(seed)
    k_cal, k_test, k_sig, k_budget = jax.random.split(key, 4)

    log(f"calibration: {campaign.n_calibration} healthy runs")
    reps = sample_replications(model, campaign, k_cal, [faults.healthy()] * campaign.n_calibration)
    t0 = time.perf_counter()
    cal_clean = simulate(campaign, reps)
    cal_measured = measure(cal_clean, reps)
    detector = fit_detector(campaign, cal_clean, cal_measured)
    cal_r = referenced(cal_measured, detector.mean, detector.baseline)
    n_simulated, sim_s = campaign.n_calibration, time.perf_counter() - t0

    labels, mags, onsets, fault_list = [], [], [], []
    for _ in range(campaign.n_test):
        labels.append("none"), mags.append(0.0), onsets.append(np.inf)
        fault_list.append(faults.healthy())
    for onset in campaign.onsets_s:  # grouped by onset: a chunk's segments then match in length
        for spec in campaign.faults:
            for m in spec.magnitudes:
                for _ in range(campaign.replications):
                    labels.append(spec.kind), mags.append(m), onsets.append(onset)
                    fault_list.append(spec.fault(m, onset))
    labels, mags, onsets = np.array(labels), np.array(mags), np.array(onsets)
    reps = sample_replications(model, campaign, k_test, fault_list)
    grids, signature_runs = signature_faults(campaign)
    groups = [reps, sample_replications(model, campaign, k_sig, signature_runs, active=()),
              *budget_replications(model, campaign, k_budget)]  # fmt: skip
    sizes = [g.jitter_amplitude.shape[0] for g in groups]
    rtol = np.full(sum(sizes), campaign.rtol)
    rtol[-1] = TIGHT_TOLERANCE  # the budget's nominal run against a tight solve
    log(
        f"test: {campaign.n_test} healthy and {len(labels) - campaign.n_test} faulted runs, "
        f"{sizes[1]} signature and {sum(sizes[2:])} uncertainty-budget runs"
    )
    t0 = time.perf_counter()
    clean = simulate(campaign, jax.tree.map(lambda *x: jnp.concatenate(x), *groups), rtol)
    sim_s += time.perf_counter() - t0
    n_simulated += len(rtol)
    edges = np.cumsum([0, *sizes])
    parts = [
        {c: clean[c][a:b] for c in CHANNELS} for a, b in zip(edges[:-1], edges[1:], strict=True)
    ]
    measured = measure(parts[0], reps)

    ind = indicator(campaign, detector, measured, threshold=detector.threshold)
    free = indicator(campaign, detector, measured)  # no restarts: the statistics for the ROC
    healthy = labels == "none"
    det = _detections(campaign, ind, free, np.where(healthy, 0.0, onsets))
    false_alarm = np.where(healthy, det["alarmed"], det["alarm_before"])
    detected = det["alarmed"] & ~healthy

    log("isolation")
    isolator = fit_isolator(campaign, grids, parts[1], cal_r)
    r = referenced(measured, detector.mean, detector.baseline)
    # Healthy runs' false alarms are isolated too: the confusion matrix shows what they mimic.
    alarmed = det["alarmed"]
    probs = np.full((len(labels), len(isolator.kinds)), np.nan)
    probs[alarmed] = isolate(
        campaign, isolator, {c: r[c][alarmed] for c in CHANNELS}, det["alarm_s"][alarmed]
    )
    isolated = np.where(
        alarmed, np.array(isolator.kinds)[np.nan_to_num(probs).argmax(axis=1)], "none"
    )

    budget, budget_summary = _budget(campaign, detector, groups[2:], parts[2:])

    n_fa = int(false_alarm[healthy].sum())
    far_ci = clopper_pearson(n_fa, campaign.n_test)
    rows = [{
        "fault": "none", "magnitude": 0.0, "replications": campaign.n_test,
        "false_alarm_rate": n_fa / campaign.n_test, "missed_detection_rate": np.nan,
        "detection_delay_mean_s": np.nan, "detection_delay_p95_s": np.nan,
        "isolation_accuracy": np.nan,
    }]  # fmt: skip
    for spec in campaign.faults:
        for m in spec.magnitudes:
            sel = (labels == spec.kind) & (mags == m)
            hit = sel & detected
            delays = det["delay_s"][hit]
            rows.append({
                "fault": spec.kind, "magnitude": m, "replications": int(sel.sum()),
                "false_alarm_rate": float(false_alarm[sel].mean()),
                "missed_detection_rate": float(1.0 - detected[sel].mean()),
                "detection_delay_mean_s": float(delays.mean()) if hit.any() else np.nan,
                "detection_delay_p95_s": float(np.quantile(delays, 0.95)) if hit.any() else np.nan,
                "isolation_accuracy": float((isolated[hit] == spec.kind).mean()) if hit.any() else np.nan,
            })  # fmt: skip
    detection = pd.DataFrame(rows)

    names = ["none", *isolator.kinds]
    truth = np.where(healthy, "none", labels)
    predicted = np.where(detected | healthy, isolated, "none")
    confusion = pd.crosstab(
        pd.Categorical(truth, categories=names), pd.Categorical(predicted, categories=names),
        rownames=["true"], colnames=["isolated"], dropna=False,
    )  # fmt: skip
    roc = _roc(labels[~healthy], mags[~healthy], det["statistic"][~healthy],
               det["statistic"][healthy], detector.threshold)  # fmt: skip

    runs = xr.Dataset(
        {
            "fault": ("run", labels),
            "magnitude": ("run", mags),
            "onset_s": ("run", onsets),
            "false_alarm": ("run", false_alarm),
            "detected": ("run", detected),
            "alarm_s": ("run", det["alarm_s"]),
            "delay_s": ("run", np.where(detected, det["delay_s"], np.nan)),
            "change_s": ("run", det["change_s"]),
            "max_indicator_after_onset": ("run", det["statistic"]),
            "isolated": ("run", isolated),
            "hypothesis_probability": (("run", "hypothesis"), probs),
            **{f"healthy_mean_{c}": (f"time_{c}", detector.mean[c]) for c in CHANNELS},
            **{f"healthy_sd_{c}": (f"time_{c}", detector.sd[c]) for c in CHANNELS},
        },
        coords={
            "hypothesis": list(isolator.kinds),
            **{f"time_{c}": campaign.times(c) for c in CHANNELS},
        },
        attrs={
            "threshold": detector.threshold,
            "false_alarm_rate_target": campaign.false_alarm_rate,
        },
    )
    wall = time.perf_counter() - t_start
    summary = {
        "false_alarm_rate": {
            "target_per_run": campaign.false_alarm_rate,
            "measured_on_test": n_fa / campaign.n_test,
            "ci95": far_ci,
            "test_runs": campaign.n_test,
            "calibration_runs": campaign.n_calibration,
            "within_target": bool(far_ci[0] <= campaign.false_alarm_rate),
        },
        "threshold": detector.threshold,
        "channel_scale": dict(zip(CHANNELS, detector.scale.tolist(), strict=True)),
        "largest_magnitude_detected_95": _largest_detected(detection),
        "uncertainty_budget": budget_summary,
        "sources": _sources(model),
        "isolation": "posterior probabilities of the fault hypotheses given the window after "
        "the alarm (physics signatures, healthy predictive covariance, magnitudes marginalised)",
        "not_observable": {
            "pwm_frequency_drop": "f acts only in open-loop commutation; the ESC is self-commutated",
            "switch_open row 3": "changes v_ca only, which the motor model does not use",
        },
        "wall_s": wall,
        "simulation_s": sim_s,
        "replications_simulated": n_simulated,
        "replications_per_s": n_simulated / sim_s,
    }
    # Indicator bounds: the healthy test runs' G quantiles and one faulted run per kind.
    examples = {
        kind: int(np.nonzero((labels == kind) & (mags == max(mags[labels == kind])))[0][0])
        for kind in isolator.kinds
    }
    bounds = {
        "ts": campaign.ts,
        "G_healthy_q": np.quantile(free["G"][healthy], [0.5, 0.95, 0.99], axis=0),
        "G_examples": {k: free["G"][i] for k, i in examples.items()},
        "residual_q": {
            c: np.quantile(r[c][healthy], [0.005, 0.025, 0.975, 0.995], axis=0) for c in CHANNELS
        },
        "residual_examples": {k: {c: r[c][i] for c in CHANNELS} for k, i in examples.items()},
        "times": {c: campaign.times(c) for c in CHANNELS},
        "onsets": {k: onsets[i] for k, i in examples.items()},
        "threshold": detector.threshold,
    }
    return {
        "detection": detection,
        "roc": roc,
        "confusion": confusion,
        "budget": budget,
        "runs": runs,
        "summary": summary,
        "bounds": bounds,
        "delays": pd.DataFrame({"fault": labels, "magnitude": mags, "delay_s": det["delay_s"]})[
            detected
        ],
    }


def _largest_detected(detection: pd.DataFrame) -> dict:
    out = {}
    for kind, rows in detection[detection["fault"] != "none"].groupby("fault", sort=False):
        top = rows.loc[rows["magnitude"].idxmax()]
        out[kind] = {
            "magnitude": float(top["magnitude"]),
            "detection_rate": float(1.0 - top["missed_detection_rate"]),
            "at_least_95_percent": bool(top["missed_detection_rate"] <= 0.05),
            "delay_mean_s": float(top["detection_delay_mean_s"]),
            "delay_p95_s": float(top["detection_delay_p95_s"]),
        }
    return out


def _sources(model: HealthyModel) -> dict:
    names = (*BATTERY_PARAMETERS, *MOTOR_PARAMETERS, *NOISE.values(), "C_q_multiplier", "soc_0")
    out = {n: {"category": get(n).category.value, "from": model.source(n)} for n in names}
    out[JITTER] = {
        "category": Category.INPUT_OPERATIONAL.value,
        "from": "campaign inputs.duty_jitter",
    }
    out["solver_tolerance"] = {"category": Category.METHOD_NUMERICAL.value,
                               "from": f"deviation from a solve at rtol {TIGHT_TOLERANCE:g}"}  # fmt: skip
    return out


# --------------------------------------------------------------------------- outputs


def _csv_writer(frame: pd.DataFrame, **kw):
    return lambda tmp: frame.to_csv(tmp, float_format="%.6g", **kw)


def write_results(
    result: Mapping[str, Any], out_dir: str | Path, force: bool = False
) -> list[Path]:
    """Write :data:`OUTPUT_FILES` of a :func:`run_campaign` result into ``out_dir``."""
    from uavuq_bayes.report import figures_diagnosis as fig

    out_dir = Path(out_dir)
    summary = result["summary"]
    far = summary["false_alarm_rate"]
    writers = {
        "detection.csv": _csv_writer(result["detection"], index=False),
        "roc.csv": _csv_writer(result["roc"], index=False),
        "confusion.csv": _csv_writer(result["confusion"]),
        "uncertainty_budget.csv": _csv_writer(result["budget"], index=False),
        "runs.nc": lambda tmp: result["runs"].to_netcdf(tmp, engine="h5netcdf"),
        "summary.json": lambda tmp: tmp.write_text(json.dumps(summary, indent=2, default=_json) + "\n"),
        "roc.png": lambda tmp: fig.plot_roc(result["roc"], tmp, false_alarm_rate=far["target_per_run"],
                                            n_healthy=far["test_runs"]),
        "confusion.png": lambda tmp: fig.plot_confusion(result["confusion"], tmp),
        "delays.png": lambda tmp: fig.plot_delays(result["delays"], result["detection"], tmp),
        "indicator_bounds.png": lambda tmp: fig.plot_indicator_bounds(result["bounds"], tmp),
    }  # fmt: skip
    return [io.atomic_write(out_dir / name, writers[name], force) for name in OUTPUT_FILES]


def _json(obj):
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def assess_faults(
    posteriors: Sequence[str | Path],
    out_dir: str | Path,
    *,
    config: str | Path | None = None,
    seed: int = 0,
    force: bool = False,
    log: Callable[[str], None] = lambda message: None,
) -> dict[str, Any]:
    """``uavuq assess faults``: check everything, run the campaign, write ``out_dir``."""
    campaign = load_campaign(config)
    model = read_posteriors(posteriors)
    check_coverage(campaign, model)
    for name in OUTPUT_FILES:
        io.check_writable(Path(out_dir) / name, force)
    result = run_campaign(campaign, model, seed, log)
    write_results(result, out_dir, force)
    return result
