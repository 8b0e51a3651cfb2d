"""Calibration problems built from files: a generative model, its data, how NUTS runs on it.

The models of :mod:`uavuq_bayes.probabilistic` know only their generative story; this module
reads the validated data files (:mod:`uavuq_bayes.datasets`) and the user's parameter file,
and returns a :class:`CalibrationProblem` per component (:data:`BUILDERS`). What a fit holds
fixed comes from the parameter file (``params``: YAML, section ``battery:``/``motor:`` or top
level, validated by :mod:`uavuq_bayes.settings`) or from the defaults of the physics, never
from a data manifest: the same files fitted beside their manifest or as lone copies give the
same posterior.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydantic import Field, create_model

from uavuq_bayes import datasets, physical, settings
from uavuq_bayes.errors import InputError
from uavuq_bayes.inference import nuts
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.physics import propeller as prop
from uavuq_bayes.physics import stand_blocks as sb
from uavuq_bayes.probabilistic import battery as pb
from uavuq_bayes.probabilistic import motor as pm
from uavuq_bayes.probabilistic import powertrain as ppt


@dataclass(frozen=True)
class CalibrationProblem:
    """A model with its data: ``model(**data, **observed)`` is the NUTS target.

    ``var_names``: the variables the diagnostics gate checks; ``sampler``: how NUTS runs on
    this problem; ``labels``: how the InferenceData names its arrays; ``attrs``: what the
    posterior file records about the fit (data files, fixed parameters, likelihood).
    """

    model: Callable
    data: Mapping
    observed: Mapping
    var_names: Sequence[str]
    sampler: nuts.Sampler = nuts.Sampler()
    labels: nuts.Labels = nuts.Labels()
    attrs: Mapping = field(default_factory=dict)


# --- parameter files -----------------------------------------------------------------------


def _fixed_fields_model(name: str, cls, calibrated: Sequence[str], bounds: Mapping):
    """A closed settings model of the fields of ``cls`` that a fit can hold fixed."""
    fields = {}
    for f in dataclasses.fields(cls):
        if f.name in calibrated or f.metadata.get("static"):
            continue
        kind = list[float] if f.name in ("A_p", "A_n") else float
        fields[f.name] = (kind | None, Field(None, **bounds.get(f.name, {})))
    return create_model(name, __base__=settings.Settings, **fields)


_FRACTIONS = ("x_n_max", "x_p_max", "vol_s_fraction", "alpha")
BatteryFixed = _fixed_fields_model(
    "BatteryFixed",
    bat.BatteryParams,
    pb.PARAMETER_NAMES,
    {
        **{n: {"gt": 0.0} for n in bat.POSITIVE_FIELDS},
        **{n: {"gt": 0.0, "le": 1.0} for n in _FRACTIONS},
    },
)


# A new cell's fit calibrates more of the cell (inference/new_cell.py): those fields too are
# refused in its parameter file.
NewCellFixed = _fixed_fields_model(
    "NewCellFixed",
    bat.BatteryParams,
    (*pb.PARAMETER_NAMES, "t_diffusion", "t_sp", "t_sn", "U_0p", "A_p", "x_p_max", "x_n_max"),
    {
        **{n: {"gt": 0.0} for n in bat.POSITIVE_FIELDS},
        **{n: {"gt": 0.0, "le": 1.0} for n in _FRACTIONS},
    },
)


class MotorFixed(settings.Settings):
    """What a motor fit holds fixed besides its calibrated parameters."""

    pole_pairs: int | None = Field(None, ge=1)
    c_q: float | None = Field(None, gt=0.0)  # -, propeller torque coefficient
    rho: float | None = Field(None, gt=0.0)  # kg/m^3, air density
    D: float | None = Field(None, gt=0.0)  # m, propeller diameter


def read_params(path: str | Path | None, component: str, model) -> dict:
    """The fixed values of ``component`` in parameter file ``path`` (its ``component:``
    section, or the top level of a file without sections), validated by ``model``; ``{}``
    without a file."""
    if path is None:
        return {}
    content = settings.read_yaml(path, "parameter file")
    sectioned = component in content or "sensors" in content
    section = (content.get(component) or {}) if sectioned else content
    source = f"{path}: {component}" if section is not content else str(path)
    calibrated = {"battery": pb.PARAMETER_NAMES, "motor": pm.PARAMETER_NAMES}[component]
    for key in section:
        if key in calibrated:
            raise InputError(
                f"{source}: {key!r} is calibrated by the fit; a parameter file holds only the "
                "values the fit keeps fixed"
            )
    values = settings.validate(model, section, str(path))
    return {k: v for k, v in values.model_dump().items() if v is not None}


def battery_fixed(params: str | Path | None = None) -> bat.BatteryParams:
    """Cell parameters a battery fit holds fixed: ``params`` over the defaults."""
    values = read_params(params, "battery", BatteryFixed)
    return physical.check(bat.BatteryParams(**values), str(params or "battery defaults"))


class BatterySensors(settings.Settings):
    """The bench's sensors as a battery fit models them (a parameter file's ``sensors:``
    section, beside ``battery:``): read off their datasheets, not calibrated (the data
    identify the current sensor's noise weakly)."""

    sigma_i: float = Field(pb.SIGMA_I, ge=0.0)  # A, current sensor noise per sample


def battery_sensors(params: str | Path | None = None) -> BatterySensors:
    """The ``sensors:`` section of parameter file ``params``; the defaults without one."""
    if params is None:
        return BatterySensors()
    content = settings.read_yaml(params, "parameter file")
    return settings.validate(BatterySensors, content.get("sensors"), f"{params}: sensors")


def params_json(params: bat.BatteryParams) -> str:
    """Every field of ``params`` as JSON (recorded in the posterior's attributes)."""
    return json.dumps(
        {f.name: np.asarray(getattr(params, f.name)).tolist() for f in dataclasses.fields(params)}
    )


# --- the battery ---------------------------------------------------------------------------

# In the coordinates of battery_model the posterior is near unit-scale Gaussian: at an
# acceptance target of 0.65 NUTS takes about 5 leapfrog steps per iteration (6.4 at 0.8) for
# the same ESS per draw. Forward mode: five coordinates through two long scans. Laplace start
# from 8 BFGS runs: for a cell whose R_o lies well below the prior median the posterior has a
# second, poor mode (q_mobile and sigma_q_bp far too high, log density ~120 lower) on the way
# from the prior median, where chains started there stay, with good R-hat and ESS;
# simulation-based calibration found it (benchmarks/RESULTS.md, "SBC").
BATTERY_SAMPLER = nuts.Sampler(
    target_accept=0.65, dense_mass=True, forward_mode=True, start=nuts.Laplace(starts=8)
)


def battery(
    paths: Sequence[Path], params: str | Path | None = None, *, ocv: bool = False
) -> CalibrationProblem:
    """The battery fit of ``uavuq fit battery``: every file a discharge of the same cell, fully
    charged and rested at its first row; the cell's fixed parameters from ``params``.

    With a low-rate (OCV) test among the files, or ``ocv=True``, the cell is a new one: its
    OCV curve, usable charge, initial states, ``R_o``, diffusion and overpotential time
    constants are calibrated in two stages (:mod:`uavuq_bayes.inference.new_cell`); without,
    the cell's OCV and dynamics are held fixed and ``q_mobile``, ``R_o`` calibrated."""
    from uavuq_bayes.inference import new_cell

    frames = [datasets.load_battery(p) for p in paths]
    low = new_cell.split_tests(frames, paths, ocv)
    if low is not None:
        new_cell.check_tests(frames, paths)
        fixed = read_params(params, "battery", NewCellFixed)
        spec = new_cell.problem(paths, frames, low, fixed, params)
        attrs = {"model": "new cell", "fixed_parameters": params_json(spec["data"]["fixed"])}
        return CalibrationProblem(**{**spec, "attrs": {**attrs, **spec["attrs"]}})
    fixed = battery_fixed(params)
    sensors = battery_sensors(params)
    names = [Path(p).stem for p in paths]
    data, voltage = pb.prepare(frames, fixed, names, sigma_i=sensors.sigma_i)
    index = np.asarray(data.index)
    blocks = nuts.Points(
        dim="block",
        fitted=np.ones(index.shape[1], dtype=bool),
        coords={"experiment": np.asarray(names)[index[0]], "time_s": np.asarray(data.time_s)},
    )
    labels = nuts.Labels(
        points={"voltage_v": blocks},
        coords={"experiment": names},
        constant_data=nuts.sample_series(frames, ("time_s", "current_a")),
    )
    attrs = {
        "fixed_parameters": params_json(fixed),
        "params_file": str(params) if params is not None else "none (defaults)",
        "calibrated": list(pb.CALIBRATED),
        "block_samples": pb.BLOCK,
        "charge_fraction": pb.CHARGE_FRACTION,
        "sigma_i": sensors.sigma_i,
        "likelihood": "block-mean extended Kalman filter, Eq. (2) process noise, the current "
        "sensor's noise through the Ohmic lag; voltage relinearised at each block's predicted "
        "q_s_p deviation",
    }
    return CalibrationProblem(
        model=pb.battery_model,
        data={"data": data, "fixed": fixed},
        observed={"voltage_v": voltage},
        var_names=pb.PARAMETER_NAMES,
        sampler=BATTERY_SAMPLER,
        labels=labels,
        attrs=attrs,
    )


# --- the motor -----------------------------------------------------------------------------

# The posterior sd of log k_e is about 4e-4: numpyro's shrinkage of the warm-up covariance
# towards 1e-3 I would set the step size (113-187 leapfrog steps per iteration with it, 8
# without; benchmarks/RESULTS.md). One BFGS start (the prior median): the motor's SBC (100
# fits from prior draws, each from its own single-start Laplace point) showed no sign of a
# mode that holds chains (benchmarks/RESULTS.md, "SBC of the motor fit"). Acceptance target
# 0.85: at numpyro's 0.8 a leapfrog step can be too long for the stiff dq dynamics (one
# divergent transition in 4000 draws at seed 0, in the bulk).
MOTOR_SAMPLER = nuts.Sampler(
    target_accept=0.85, dense_mass=True, regularize_mass_matrix=False,
    start=nuts.Laplace(starts=1),
)  # fmt: skip


def motor(paths: Sequence[Path], params: str | Path | None = None) -> CalibrationProblem:
    """The motor fit of ``uavuq fit motor``: every file a spin-up test of the same motor."""
    fixed = read_params(params, "motor", MotorFixed)
    pole_pairs = fixed.pop("pole_pairs", mot.MotorParams.pole_pairs)
    propeller = physical.check(prop.PropellerParams(**fixed), str(params))
    frames = [datasets.load_motor(p) for p in paths]
    names = [Path(p).stem for p in paths]
    tests, observed = pm.spin_up_tests(frames, names, pole_pairs=pole_pairs)
    var_names = (*pm.PARAMETER_NAMES, "sigma_omega")
    if tests.current_fit is not None:
        var_names += ("current_offset", "sigma_current")
    grid = {
        "test": np.broadcast_to(np.asarray(names)[:, None], tests.valid.shape),
        "time_s": np.broadcast_to(tests.times[None, :], tests.valid.shape),
    }
    held = np.asarray(tests.held_out)
    points = {"speed_rad_s": nuts.Points("point", np.asarray(tests.speed_fit), held, grid)}
    if tests.current_fit is not None:
        fit = np.asarray(tests.current_fit)
        measured = fit.any(axis=1)[:, None]  # tests with a current
        if np.array_equal(fit, points["speed_rad_s"].fitted) and measured.all():
            points["current_a"] = points["speed_rad_s"]  # the same points, one dimension
        else:
            points["current_a"] = nuts.Points(
                "current_point", fit, held & measured, {f"current_{k}": v for k, v in grid.items()}
            )
    labels = nuts.Labels(
        points=points,
        coords={"test": names},
        constant_data={
            "duty": (("test",), np.asarray(tests.duty)),
            "supply_voltage_v": (("test",), np.asarray(tests.supply_voltage)),
        },
    )
    attrs = {
        "calibrated": list(pm.PARAMETER_NAMES),
        "fixed_parameters": f"pole_pairs = {pole_pairs}, C_q = {float(propeller.C_q):.6g} N m s^2",
        "params_file": str(params) if params is not None else "none (defaults)",
        "current": "DC supply current into the ESC, mean over each sample period",
        "likelihood": "dq powertrain means per sample period + current offset, Gaussian noise; "
        f"samples after {pm.SETTLE_REVOLUTIONS:g} electrical revolutions, every "
        f"{pm.HOLDOUT_EVERY}th held out",
        "sample_period_s": tests.sample_period,
        "settle_revolutions": pm.SETTLE_REVOLUTIONS,
        "holdout_every": pm.HOLDOUT_EVERY,
    }
    return CalibrationProblem(
        model=pm.motor_model,
        data={"tests": tests, "propeller": propeller, "pole_pairs": pole_pairs},
        observed=observed,
        var_names=var_names,
        sampler=MOTOR_SAMPLER,
        labels=labels,
        attrs=attrs,
    )


# --- the powertrain ------------------------------------------------------------------------

# Dense: k_e's posterior is far narrower than the others' and correlated with them; no
# shrinkage of the warm-up covariance (as the motor's). Reverse mode: the block solution's
# sweeps are few and vectorised over the blocks, so one reverse pass costs less than the
# potential's 14 tangents (benchmarks/RESULTS.md, "Joint powertrain fit").
POWERTRAIN_SAMPLER = nuts.Sampler(
    target_accept=0.85, dense_mass=True, regularize_mass_matrix=False, forward_mode=False,
    start=nuts.Laplace(starts=1),
)  # fmt: skip


def powertrain_base(params: str | Path | None = None):
    """The multirotor preset's train (:func:`~uavuq_bayes.physics.vehicle.multirotor`) with
    the cell's fixed parameters from ``params`` (as a battery fit's, section ``battery:``)."""
    from uavuq_bayes.physics import vehicle

    base = vehicle.multirotor().powertrain
    return dataclasses.replace(base, battery=battery_fixed(params))


def powertrain(
    paths: Sequence[Path], params: str | Path | None = None, priors: Sequence[Path] = ()
) -> CalibrationProblem:
    """The joint fit of ``uavuq fit powertrain``: every file a thrust-stand test of the same
    train from a full, rested pack; ``priors``: component posteriors (``--prior``) as the
    priors of the variables they share (:mod:`uavuq_bayes.inference.component_prior`)."""
    import jax.numpy as jnp

    from uavuq_bayes.inference import component_prior

    component = None
    record = ["none (registry priors)"]
    if priors:
        names, loc, cov, record = component_prior.combine(priors)
        component = ppt.ComponentPrior(
            names, jnp.asarray(loc), jnp.asarray(np.linalg.cholesky(cov)),
            "; ".join(str(p) for p in priors),
        )  # fmt: skip
    frames = [datasets.load_powertrain(p) for p in paths]
    base = powertrain_base(params)
    names = [Path(p).stem for p in paths]
    tests, observed = ppt.stand_tests(frames, names)
    fitted = np.concatenate([np.asarray(t.fitted) for t in tests])
    period = [t.design.period for t in tests]
    coords = {
        "test": np.concatenate([np.full(t.fitted.shape[0], t.name) for t in tests]),
        "time_s": np.concatenate(
            [(np.asarray(t.design.start) - 1) * t.design.period for t in tests]
        ),  # block start
        "samples": np.concatenate([np.asarray(t.design.count) for t in tests]),
    }
    blocks = nuts.Points("block", fitted, None, coords)
    labels = nuts.Labels(
        points=dict.fromkeys(ppt.OBSERVED, blocks),
        coords={"experiment": names},
        constant_data=nuts.sample_series(frames, ("time_s", "throttle")),
    )
    attrs = {
        "calibrated": list(ppt.CALIBRATED),
        "fixed_parameters": "multirotor preset (physics/vehicle.py): ESC R_on = "
        f"{base.esc.R_on:g} ohm, t_sw = {base.esc.t_sw:g} s, f_st = {base.esc.f_st:g} Hz; "
        f"pole_pairs = {base.motor.pole_pairs}; propeller D = {base.propeller.D:g} m, rho = "
        f"{base.propeller.rho:g} kg/m^3, J = {base.propeller.J:.6g} kg m^2; pack "
        f"{base.n_series}S{base.n_parallel}P; cell: {params_json(base.battery)}",
        "params_file": str(params) if params is not None else "none (defaults)",
        "component_priors": record,
        "likelihood": "quasi-static stand on blocks (physics/stand_blocks.py), block means of "
        f"up to {ppt.BLOCK} samples in the {sb.WINDOW_S:g} s after a throttle change and of up "
        f"to {sb.HOLD_S:g} s after it, Gaussian sensor noise sigma / sqrt(n) per channel; the "
        "one-sample block of each throttle change left out",
        "sample_period_s": period,
        "block_samples": ppt.BLOCK,
    }
    return CalibrationProblem(
        model=ppt.powertrain_model,
        data={"tests": tests, "base": base, "component": component},
        observed=observed,
        var_names=ppt.PARAMETER_NAMES,
        sampler=POWERTRAIN_SAMPLER,
        labels=labels,
        attrs=attrs,
    )


BUILDERS: Mapping[str, Callable[..., CalibrationProblem]] = {
    "battery": battery, "motor": motor, "powertrain": powertrain,
}  # fmt: skip
