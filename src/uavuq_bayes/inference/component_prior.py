"""A component fit's posterior as the prior of the joint powertrain fit (``--prior FILE``).

The posterior draws of the variables a component shares with the joint model (battery:
``q_mobile, R_o``; motor: ``B, R_s, L_M, k_e``) are summarised by a multivariate normal on
their logs (the unconstrained scale of positive parameters): the draws' mean and covariance.
The motor fit's ``J`` is not shared: it is the inertia of its own test's rotor and propeller,
the joint model's ``J_rotor`` the rotor's alone.

**Check against the draws.** For every shared variable the 5, 50 and 95 % quantiles of the
draws' logs are compared with the normal's marginal; the largest gap, in marginal standard
deviations, is recorded (``max_quantile_gap_sd``), and above :data:`MAX_QUANTILE_GAP_SD` the
file is refused: its posterior is not near-normal on the log scale, and the summary would
misstate it.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from uavuq_bayes.errors import InputError

SHARED = {"battery": ("q_mobile", "R_o"), "motor": ("B", "R_s", "L_M", "k_e")}
MAX_QUANTILE_GAP_SD = 0.25
_Z = {0.05: -1.6448536269514722, 0.5: 0.0, 0.95: 1.6448536269514722}


def _component(idata, path: Path) -> str:
    component = idata.attrs.get("component") if hasattr(idata, "attrs") else None
    if component is None and hasattr(idata, "posterior"):
        component = idata.posterior.attrs.get("component")
    if component not in SHARED:
        known = ", ".join(SHARED)
        raise InputError(
            f"--prior {path}: component {component!r} cannot be a prior of the powertrain fit "
            f"(it takes a posterior of: {known})"
        )
    return str(component)


def read(path: str | Path):
    """``(component, names, loc, cov, gap)`` of one posterior file (see the module docstring)."""
    import arviz as az

    path = Path(path)
    if not path.is_file():
        raise InputError(f"--prior {path}: posterior file not found")
    try:
        idata = az.from_netcdf(str(path))
    except Exception as err:  # noqa: BLE001 - any unreadable file is bad input
        raise InputError(f"--prior {path}: not a readable InferenceData ({err})") from None
    if "posterior" not in idata.groups():
        raise InputError(f"--prior {path}: no posterior group")
    component = _component(idata, path)
    names = SHARED[component]
    missing = [n for n in names if n not in idata.posterior]
    if missing:
        raise InputError(
            f"--prior {path}: a {component} posterior without {', '.join(missing)} "
            "(not a posterior of this package's fit of that component)"
        )
    draws = np.stack([np.asarray(idata.posterior[n].values, float).reshape(-1) for n in names])
    if draws.shape[1] < 2 * len(names) + 2 or not np.all(draws > 0.0):
        raise InputError(f"--prior {path}: too few or non-positive draws of {', '.join(names)}")
    logs = np.log(draws)
    loc, cov = logs.mean(axis=1), np.atleast_2d(np.cov(logs))
    gap = quantile_gap(logs, loc, cov)
    if gap > MAX_QUANTILE_GAP_SD:
        raise InputError(
            f"--prior {path}: the {component} posterior is not near-normal on the log scale "
            f"(a 5/50/95 % quantile off its normal summary by {gap:.2f} sd, more than "
            f"{MAX_QUANTILE_GAP_SD}); refit it or leave --prior out"
        )
    return component, names, loc, cov, gap


def quantile_gap(logs: np.ndarray, loc: np.ndarray, cov: np.ndarray) -> float:
    """Largest gap between the draws' 5/50/95 % quantiles (rows of ``logs``) and the normal
    marginals', in marginal standard deviations."""
    sd = np.sqrt(np.diag(cov))
    gaps = [
        abs(np.quantile(row, q) - (m + z * s)) / s
        for row, m, s in zip(logs, loc, sd, strict=True)
        for q, z in _Z.items()
    ]
    return float(max(gaps))


def combine(paths: Sequence[str | Path]):
    """The component priors of ``paths`` joined (block diagonal): ``(names, loc, cov, record)``;
    ``record`` a text per file for the joint posterior's attributes. Two files of the same
    component are refused."""
    names, locs, covs, record, seen = [], [], [], [], {}
    for path in paths:
        component, n, loc, cov, gap = read(path)
        if component in seen:
            raise InputError(
                f"--prior {path}: a second {component} posterior (first: {seen[component]})"
            )
        seen[component] = path
        names += n
        locs.append(loc)
        covs.append(cov)
        record.append(f"{path}: {component}, {', '.join(n)}; max 5/50/95 % quantile gap "
                      f"{gap:.3f} sd")  # fmt: skip
    k = len(names)
    cov = np.zeros((k, k))
    at = 0
    for c in covs:
        cov[at : at + c.shape[0], at : at + c.shape[0]] = c
        at += c.shape[0]
    return tuple(names), np.concatenate(locs) if locs else np.zeros(0), cov, record
