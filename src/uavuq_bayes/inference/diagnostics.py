"""The diagnostics gate: is a NUTS posterior fit to use?

R-hat <= 1.01 (rank-normalised, split), bulk and tail ESS >= 400 (Vehtari et al. 2021, the
ArviZ defaults), no divergent transitions, E-BFMI >= 0.3 in every chain (Betancourt 2016: the
momentum resampling explores the energy distribution) and at most 1 % of draws whose tree
reached ``max_tree_depth`` (truncated trajectories: the sampler moves as a random walk). A
failing posterior is still written — the user decides — but the tools say which variables
failed and exit with code 3.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import arviz as az
import numpy as np

RHAT_MAX = 1.01
ESS_MIN = 400
BFMI_MIN = 0.3
SATURATION_MAX = 0.01  # share of draws whose tree hit max_tree_depth


@dataclass(frozen=True)
class GateResult:
    """Verdict of :func:`gate`; ``failures`` are ``{"variable", "reason"}`` records."""

    passed: bool
    failures: list[dict] = field(default_factory=list)
    rhat: dict[str, float] = field(default_factory=dict)
    ess_bulk: dict[str, float] = field(default_factory=dict)
    ess_tail: dict[str, float] = field(default_factory=dict)
    divergences: int = 0
    bfmi: list[float] = field(default_factory=list)  # E-BFMI per chain
    saturation: float = 0.0  # share of draws whose tree hit max_tree_depth

    def as_dict(self) -> dict:
        return {
            "passed": self.passed,
            "failures": self.failures,
            "rhat": self.rhat,
            "ess_bulk": self.ess_bulk,
            "ess_tail": self.ess_tail,
            "divergences": self.divergences,
            "bfmi": self.bfmi,
            "saturation": self.saturation,
        }

    def message(self) -> str:
        if self.passed:
            return "diagnostics gate passed"
        return "diagnostics gate failed: " + "; ".join(
            f"{f['variable']}: {f['reason']}" for f in self.failures
        )


def scalar_variables(idata: az.InferenceData) -> list[str]:
    """Posterior variables with no dimension besides chain and draw."""
    return [
        name
        for name, var in idata.posterior.data_vars.items()
        if set(var.dims) <= {"chain", "draw"}
    ]


def gate(
    idata: az.InferenceData,
    var_names: list[str] | None = None,
    rhat_max: float = RHAT_MAX,
    ess_min: float = ESS_MIN,
    bfmi_min: float = BFMI_MIN,
    saturation_max: float = SATURATION_MAX,
) -> GateResult:
    """Check R-hat, bulk/tail ESS of ``var_names`` (default: scalar variables), divergences,
    E-BFMI per chain and tree-depth saturation (``max_tree_depth`` from the root attributes,
    where :func:`~uavuq_bayes.inference.nuts.fit` records it)."""
    names = var_names or scalar_variables(idata)
    rhat = az.rhat(idata, var_names=names)
    bulk = az.ess(idata, var_names=names, method="bulk")
    tail = az.ess(idata, var_names=names, method="tail")
    failures = []
    values = {"rhat": {}, "bulk": {}, "tail": {}}
    for name in names:
        r, b, t = (float(np.max(rhat[name])), float(np.min(bulk[name])), float(np.min(tail[name])))
        values["rhat"][name], values["bulk"][name], values["tail"][name] = r, b, t
        if not r <= rhat_max:
            failures.append({"variable": name, "reason": f"r_hat {r:.3f} > {rhat_max}"})
        if not b >= ess_min:
            failures.append({"variable": name, "reason": f"bulk ESS {b:.0f} < {ess_min:.0f}"})
        if not t >= ess_min:
            failures.append({"variable": name, "reason": f"tail ESS {t:.0f} < {ess_min:.0f}"})
    divergences, bfmi, saturation = 0, [], 0.0
    stats = idata.sample_stats if "sample_stats" in idata.groups() else {}
    if "diverging" in stats:
        divergences = int(stats["diverging"].values.sum())
    if divergences:
        failures.append({"variable": "(sampler)", "reason": f"{divergences} divergent transitions"})
    if "energy" in stats:
        bfmi = [float(b) for b in az.bfmi(idata)]
        low = [(c, b) for c, b in enumerate(bfmi) if not b >= bfmi_min]
        if low:
            where = ", ".join(f"chain {c}: {b:.2f}" for c, b in low)
            failures.append({"variable": "(sampler)", "reason": f"E-BFMI < {bfmi_min} ({where})"})
    depth = idata.attrs.get("max_tree_depth")
    if depth is not None and "n_steps" in stats:
        saturation = float(np.mean(stats["n_steps"].values >= 2 ** int(depth) - 1))
        if saturation > saturation_max:
            failures.append({"variable": "(sampler)", "reason": f"{saturation:.1%} of draws hit "
                             f"the maximum tree depth {int(depth)} (> {saturation_max:.0%})"})  # fmt: skip
    return GateResult(
        passed=not failures,
        failures=failures,
        rhat=values["rhat"],
        ess_bulk=values["bulk"],
        ess_tail=values["tail"],
        divergences=divergences,
        bfmi=bfmi,
        saturation=saturation,
    )
