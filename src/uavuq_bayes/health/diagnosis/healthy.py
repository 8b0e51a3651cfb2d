"""The healthy model: posterior draws of the battery and motor fits (``uavuq fit``), the
registry's priors for what no posterior gives."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import xarray as xr

from uavuq_bayes.errors import InputError
from uavuq_bayes.health import faults
from uavuq_bayes.health.diagnosis.settings import Campaign
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import battery as battery_model
from uavuq_bayes.probabilistic import motor as motor_model

BATTERY_PARAMETERS = battery_model.CALIBRATED  # q_mobile, R_o
MOTOR_PARAMETERS = motor_model.PARAMETER_NAMES  # B, J, R_s, L_M, k_e
POSTERIOR_VARIABLES = {
    "battery": (*BATTERY_PARAMETERS, "sigma_v"),
    "motor": (*MOTOR_PARAMETERS, "sigma_omega"),
}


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
        component = faults.KINDS[spec.type].component
        needed = "battery" if component == "battery" else "motor"
        if needed not in model.draws:
            raise InputError(
                f"{campaign.source}: fault {spec.type} needs the {needed} posterior "
                f"(--posterior {needed.upper()}.nc from uavuq fit {needed})"
            )
