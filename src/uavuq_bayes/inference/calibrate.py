"""``uavuq fit``: from data files to a gated posterior on disk.

Each calibratable component has a module in :mod:`uavuq_bayes.probabilistic` exposing
``calibration_problem(paths) -> CalibrationProblem``: its generative model, the model's data
and observation arguments built from the validated data files, and the attributes to record
(data files, fixed parameters, true values where the data come with them). :func:`calibrate`
runs NUTS on it, gates the result and writes the InferenceData atomically.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import arviz as az

from uavuq_bayes import io
from uavuq_bayes.errors import InputError
from uavuq_bayes.inference import diagnostics, nuts

COMPONENTS = {
    "battery": "uavuq_bayes.probabilistic.battery",
    "motor": "uavuq_bayes.probabilistic.motor",
}


@dataclass(frozen=True)
class CalibrationProblem:
    """A model with its data: ``model(**data, **observed)`` is the NUTS target."""

    model: Callable
    data: Mapping
    observed: Mapping
    var_names: Sequence[str]
    attrs: Mapping = field(default_factory=dict)
    dims: Mapping = field(default_factory=dict)
    coords: Mapping = field(default_factory=dict)
    nuts_options: Mapping = field(default_factory=dict)


def problem(component: str, paths: Sequence[str | Path]) -> CalibrationProblem:
    """The calibration problem of ``component`` ("battery" or "motor") on ``paths``."""
    if component not in COMPONENTS:
        raise InputError(f"unknown component {component!r} (calibratable: {', '.join(COMPONENTS)})")
    if not paths:
        raise InputError(f"fit {component}: give at least one --data file")
    module = importlib.import_module(COMPONENTS[component])
    return module.calibration_problem([Path(p) for p in paths])


def calibrate(
    component: str,
    paths: Sequence[str | Path],
    out: str | Path,
    *,
    chains: int = 4,
    warmup: int = 1000,
    draws: int = 1000,
    seed: int = 0,
    force: bool = False,
    progress: bool = True,
) -> tuple[az.InferenceData, diagnostics.GateResult]:
    """Fit ``component`` to ``paths`` by NUTS, write ``out`` (NetCDF) and return the gate."""
    for name, value in (("chains", chains), ("warmup", warmup), ("draws", draws)):
        if value < 1:
            raise InputError(f"--{name} must be at least 1, got {value}")
    io.check_writable(out, force)
    spec = problem(component, paths)
    idata = nuts.fit(
        spec.model,
        spec.data,
        spec.observed,
        chains=chains,
        warmup=warmup,
        draws=draws,
        seed=seed,
        progress=progress,
        dims=spec.dims,
        coords=spec.coords,
        attrs={"component": component, "data_files": [str(p) for p in paths], **spec.attrs},
        **spec.nuts_options,
    )
    result = diagnostics.gate(idata, list(spec.var_names))
    idata.attrs["gate_passed"] = result.passed
    idata.attrs["gate_failures"] = [f"{f['variable']}: {f['reason']}" for f in result.failures] or [
        "none"
    ]
    nuts.write(idata, out, force)
    return idata, result
