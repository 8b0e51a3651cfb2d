"""``uavuq fit``: from data files to a gated posterior on disk.

:mod:`uavuq_bayes.inference.problems` builds the calibration problem of a component from its
data files and the user's parameter file; :func:`calibrate` runs NUTS on it, gates the result
(:mod:`.diagnostics`) and writes the InferenceData atomically.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import arviz as az

from uavuq_bayes import io
from uavuq_bayes.errors import InputError
from uavuq_bayes.inference import diagnostics, nuts
from uavuq_bayes.inference.problems import BUILDERS, CalibrationProblem

COMPONENTS = tuple(BUILDERS)


def problem(
    component: str,
    paths: Sequence[str | Path],
    params: str | Path | None = None,
    priors: Sequence[str | Path] = (),
    *,
    ocv: bool = False,
) -> CalibrationProblem:
    """The calibration problem of ``component`` (a key of ``BUILDERS``) on ``paths``;
    ``priors``: component posteriors, for the powertrain only; ``ocv``: the battery's OCV
    parameters asked for (a new cell: its low-rate test needed)."""
    if component not in BUILDERS:
        raise InputError(f"unknown component {component!r} (calibratable: {', '.join(BUILDERS)})")
    if not paths:
        raise InputError(f"fit {component}: give at least one --data file")
    if ocv and component != "battery":
        raise InputError(f"fit {component}: --ocv applies to the battery only")
    if priors and component != "powertrain":
        raise InputError(f"fit {component}: --prior is for the powertrain fit only")
    extra = {"ocv": True} if ocv else {}
    if priors:
        return BUILDERS[component]([Path(p) for p in paths], params, [Path(p) for p in priors])
    return BUILDERS[component]([Path(p) for p in paths], params, **extra)


def calibrate(
    component: str,
    paths: Sequence[str | Path],
    out: str | Path,
    *,
    params: Path | None = None,
    priors: Sequence[str | Path] = (),
    chains: int = 4,
    warmup: int = 1000,
    draws: int = 1000,
    seed: int = 0,
    force: bool = False,
    ocv: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[az.InferenceData, diagnostics.GateResult]:
    """Fit ``component`` to ``paths`` by NUTS, write ``out`` (NetCDF) and return the gate.

    ``params``: a YAML parameter file whose values the fit holds fixed (section
    ``battery:``/``motor:`` or top level); ``priors``: component posteriors as priors of the
    powertrain fit; ``ocv``: calibrate the battery's open-circuit voltage too (a new cell;
    without a low-rate test among ``paths`` that is bad input: one among them makes it a new
    cell anyway); ``progress(phase, done, total)`` or ``None``.
    """
    for name, value in (("chains", chains), ("warmup", warmup), ("draws", draws)):
        if value < 1:
            raise InputError(f"--{name} must be at least 1, got {value}")
    io.check_writable(out, force)
    spec = problem(component, paths, params, priors, ocv=ocv)
    idata = nuts.fit(
        spec.model,
        spec.data,
        spec.observed,
        spec.sampler,
        chains=chains,
        warmup=warmup,
        draws=draws,
        seed=seed,
        labels=spec.labels,
        attrs={"component": component, "data_files": [str(p) for p in paths], **spec.attrs},
        progress=progress,
    )
    result = diagnostics.gate(idata, list(spec.var_names))
    idata.attrs["gate_passed"] = result.passed
    idata.attrs["gate_failures"] = [f"{f['variable']}: {f['reason']}" for f in result.failures] or [
        "none"
    ]
    nuts.write(idata, out, force)
    return idata, result
