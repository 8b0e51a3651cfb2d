"""The report's first screen: the answers a run's own files give, before any diagnostics.

Three questions, each read from the files the run wrote (nothing is recomputed differently):

* **Will the mission complete?** ``forecast.csv`` (:func:`uavuq_bayes.health.prognosis.summary`):
  ``P(complete)``, the EOD median and 5-95 % interval, and every other quantity it holds at the
  profile's end (charge left, state of charge), with ``forecast.nc``'s attributes for the
  profile and its end time.
* **What does the fault monitor catch, at what false-alarm rate?** ``assessment/summary.json``
  (the healthy false-alarm rate, its 95 % interval and target) and ``assessment/detection.csv``
  (per fault and magnitude: detection rate ``1 - missed_detection_rate``, delays, isolation
  accuracy).
* **Can the calibration be trusted, and what did it learn?** Each ``*_posterior.nc``'s own
  ``gate_passed``/``gate_failures`` attributes (noting where ``gate.json`` records another
  verdict), and per parameter the contraction ``1 - var_post / var_prior`` of its prior and
  posterior draws in the same file (Betancourt 2018, "Calibrating model-based inferences").

``manifest.json``'s ``blocked_by`` / ``ran_on_failed_gate`` records say which steps did not run,
or ran anyway, because a fit failed its gate. :func:`read` gathers all of it; :func:`markdown`
writes the first screen, each answer linking to its section of the report.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from uavuq_bayes.report import format as fmt
from uavuq_bayes.report.calibration import Informed, contraction, parameter_names

# Headings of the report notebooks, as nbconvert turns them into anchors.
SECTION = {
    "calibration": "Calibration",
    "forecast": "End-of-discharge-forecast",
    "diagnosis": "Fault-diagnosis",
}


@dataclass(frozen=True)
class Quantity:
    """One row of ``forecast.csv``: ``name`` (unit-suffixed), mean, median and 5-95 %."""

    name: str
    mean: float
    median: float
    q05: float
    q95: float


@dataclass(frozen=True)
class Mission:
    profile: str
    mission_end_s: float
    t_pred_s: float
    samples: int
    p_complete: float
    eod: Quantity
    others: tuple[Quantity, ...]  # e.g. charge_left_c, soc_at_end, remaining_s


@dataclass(frozen=True)
class FaultCase:
    """One faulted row of ``detection.csv``; rates are fractions of ``replications``."""

    fault: str
    magnitude: float
    replications: int
    detection_rate: float
    delay_mean_s: float
    delay_p95_s: float
    isolation_accuracy: float


@dataclass(frozen=True)
class Monitor:
    false_alarm_target: float
    false_alarm_measured: float
    false_alarm_ci95: tuple[float, float]
    test_runs: int
    within_target: bool
    cases: tuple[FaultCase, ...]


@dataclass(frozen=True)
class Parameter:
    name: str
    unit: str
    prior_sd: float
    posterior_mean: float
    posterior_sd: float
    contraction: float

    @property
    def informed(self) -> Informed:
        return Informed.of(self.contraction)


@dataclass(frozen=True)
class Fit:
    """The gate and what was learned, of one posterior file."""

    file: str
    component: str
    gate_passed: bool | None  # None: the file records no gate
    failures: tuple[str, ...]
    gate_json_disagrees: bool
    parameters: tuple[Parameter, ...]


@dataclass(frozen=True)
class StepNote:
    """A step that did not run (``blocked_by``) or ran on a failed gate, and the fit's id."""

    id: str
    step: str
    blocked_by: str | None
    ran_on_failed_gate: str | None


@dataclass(frozen=True)
class FirstScreen:
    run: str
    mission: Mission | None
    monitor: Monitor | None
    fits: tuple[Fit, ...]
    notes: tuple[StepNote, ...]


def _quantity(row: pd.Series) -> Quantity:
    return Quantity(
        str(row["quantity"]),
        float(row["mean"]),
        float(row["median"]),
        float(row["q05"]),
        float(row["q95"]),
    )


def read_mission(run_dir: Path) -> Mission | None:
    """The forecast's answer: ``forecast.csv`` as written, ``forecast.nc``'s attributes."""
    csv = run_dir / "forecast.csv"
    if not csv.is_file():
        return None
    table = pd.read_csv(csv)
    rows = {str(r["quantity"]): r for _, r in table.iterrows()}
    attrs, samples = {}, 0
    if (run_dir / "forecast.nc").is_file():
        import xarray as xr

        with xr.open_dataset(run_dir / "forecast.nc", engine="h5netcdf") as ds:
            attrs, samples = dict(ds.attrs), int(ds.sizes.get("sample", 0))
    return Mission(
        profile=Path(str(attrs.get("profile", "n/a"))).name,
        mission_end_s=float(attrs.get("mission_end_s", math.nan)),
        t_pred_s=float(attrs.get("t_pred_s", 0.0)),
        samples=samples,
        p_complete=float(rows["p_complete"]["mean"]),
        eod=_quantity(rows["eod_s"]),
        others=tuple(_quantity(r) for q, r in rows.items() if q not in ("eod_s", "p_complete")),
    )


def read_monitor(run_dir: Path) -> Monitor | None:
    """The fault campaign's measured rates: ``assessment/summary.json`` and ``detection.csv``."""
    folder = run_dir / "assessment"
    if not (folder / "summary.json").is_file() or not (folder / "detection.csv").is_file():
        return None
    far = json.loads((folder / "summary.json").read_text())["false_alarm_rate"]
    table = pd.read_csv(folder / "detection.csv")
    cases = tuple(
        FaultCase(
            fault=str(r["fault"]),
            magnitude=float(r["magnitude"]),
            replications=int(r["replications"]),
            detection_rate=1.0 - float(r["missed_detection_rate"]),
            delay_mean_s=float(r["detection_delay_mean_s"]),
            delay_p95_s=float(r["detection_delay_p95_s"]),
            isolation_accuracy=float(r["isolation_accuracy"]),
        )
        for _, r in table.iterrows()
        if r["fault"] != "none"
    )
    return Monitor(
        false_alarm_target=float(far["target_per_run"]),
        false_alarm_measured=float(far["measured_on_test"]),
        false_alarm_ci95=(float(far["ci95"][0]), float(far["ci95"][1])),
        test_runs=int(far["test_runs"]),
        within_target=bool(far["within_target"]),
        cases=cases,
    )


def _gate_failures(attrs: dict) -> tuple[str, ...]:
    failures = attrs.get("gate_failures", ())
    failures = [failures] if isinstance(failures, str) else list(failures)
    return tuple(str(f) for f in failures if str(f) != "none")


def read_fit(path: Path, gates: dict) -> Fit:
    """Gate and contraction of the posterior file at ``path``; ``gates``: ``gate.json``."""
    import arviz as az

    idata = az.from_netcdf(path)
    attrs = dict(idata.attrs)
    fit_id = path.stem.removesuffix("_posterior")
    passed = None if "gate_passed" not in attrs else bool(int(attrs["gate_passed"]))
    recorded = gates.get(fit_id)
    disagrees = recorded is not None and passed is not None and bool(recorded["passed"]) != passed
    parameters = []
    has_prior = "prior" in idata.groups()
    for name in parameter_names(idata):
        post = np.asarray(idata.posterior[name]).ravel()
        prior = np.asarray(idata.prior[name]).ravel() if has_prior and name in idata.prior else None
        parameters.append(
            Parameter(
                name=name,
                unit=fmt.unit(name),
                prior_sd=math.nan if prior is None else float(np.std(prior)),
                posterior_mean=float(np.mean(post)),
                posterior_sd=float(np.std(post)),
                contraction=math.nan if prior is None else contraction(prior, post),
            )
        )
    return Fit(
        file=path.name,
        component=str(attrs.get("component", fit_id)),
        gate_passed=passed,
        failures=_gate_failures(attrs),
        gate_json_disagrees=disagrees,
        parameters=tuple(parameters),
    )


def read_notes(run_dir: Path) -> tuple[StepNote, ...]:
    """Steps of ``manifest.json`` blocked by, or run on, a failed gate."""
    path = run_dir / "manifest.json"
    if not path.is_file():
        return ()
    steps = json.loads(path.read_text()).get("steps", [])
    return tuple(
        StepNote(s["id"], s["step"], s.get("blocked_by"), s.get("ran_on_failed_gate"))
        for s in steps
        if s.get("blocked_by") or s.get("ran_on_failed_gate")
    )


def read(run_dir: str | Path) -> FirstScreen:
    """Everything the first screen shows, read from ``run_dir``'s own files."""
    run_dir = Path(run_dir)
    gate_path = run_dir / "gate.json"
    gates = json.loads(gate_path.read_text()) if gate_path.is_file() else {}
    return FirstScreen(
        run=run_dir.name,
        mission=read_mission(run_dir),
        monitor=read_monitor(run_dir),
        fits=tuple(read_fit(p, gates) for p in sorted(run_dir.glob("*_posterior.nc"))),
        notes=read_notes(run_dir),
    )


# ------------------------------------------------------------------------------ the first screen

_GREEN, _AMBER, _RED, _GREY = "#1a7f37", "#9a6700", "#cf222e", "#57606a"


def _badge(text: str, colour: str) -> str:
    return f'<span style="color:{colour};font-weight:bold">{text}</span>'


def _interval(q: Quantity, unit: str) -> str:
    if math.isnan(q.median):
        return "none (no sample has a value)"
    if unit == "%":
        return f"{fmt.percent(q.median)} (90 %: {fmt.percent(q.q05)}–{fmt.percent(q.q95)})"
    u = f" {unit}" if unit else ""
    return f"{fmt.number(q.median)}{u} (90 %: {fmt.number(q.q05)}–{fmt.number(q.q95)}{u})"


_COMPLETING = "of the samples that complete the profile"
# Rows of forecast.csv besides eod_s and p_complete (health/prognosis.summary): label, unit
# ("%": a fraction shown as a percentage) and whose samples they summarise.
FORECAST_ROWS = {
    "remaining_s": ("remaining flight time", "s", ""),
    "time_left_at_end_s": ("flight time left at the profile's end", "s",
                           "negative: EOD before the end"),
    "charge_left_c": ("charge left at the profile's end", "C", _COMPLETING),
    "soc_at_end": ("state of charge at the profile's end", "%", _COMPLETING),
}  # fmt: skip


def _mission_md(m: Mission) -> list[str]:
    p = m.p_complete
    colour = _GREEN if p >= 0.95 else _RED if p < 0.5 else _AMBER
    lines = [
        f"### [Mission]({'#' + SECTION['forecast']}): will `{m.profile}` complete?",
        f"- **P(mission completed) = {_badge(fmt.percent(p), colour)}** (the share of "
        f"{m.samples} samples whose EOD comes after the profile's end at "
        f"{fmt.number(m.mission_end_s)} s"
        + (f"; forecast from t = {fmt.number(m.t_pred_s)} s" if m.t_pred_s > 0 else "")
        + ")",
        f"- **End of discharge:** {_interval(m.eod, 's')}",
    ]
    for q in m.others:
        label, u, whose = FORECAST_ROWS.get(q.name, (q.name.replace("_", " "), "", ""))
        label = label[:1].upper() + label[1:]
        lines.append(f"- **{label}:** {_interval(q, u)}" + (f" — {whose}" if whose else ""))
    return lines


def _monitor_md(mon: Monitor) -> list[str]:
    lo, hi = mon.false_alarm_ci95
    verdict = _badge("within target", _GREEN) if mon.within_target else _badge("above target", _RED)
    lines = [
        f"### [Fault monitor]({'#' + SECTION['diagnosis']}): what it catches, at what "
        "false-alarm rate",
        f"- **False-alarm rate per healthy run: {fmt.percent(mon.false_alarm_measured)}** "
        f"(95 %: {fmt.percent(lo)}–{fmt.percent(hi)}, {mon.test_runs} healthy test runs; "
        f"target {fmt.percent(mon.false_alarm_target)}: {verdict})",
        "",
        "| fault | magnitude m | runs | detected | mean delay (s) | 95 % delay (s) "
        "| isolated correctly |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for c in mon.cases:
        lines.append(
            f"| {c.fault.replace('_', ' ')} | {fmt.number(c.magnitude)} | {c.replications} "
            f"| {fmt.percent(c.detection_rate)} | {fmt.number(c.delay_mean_s)} "
            f"| {fmt.number(c.delay_p95_s)} | {fmt.percent(c.isolation_accuracy)} |"
        )
    return lines


def _fit_md(fit: Fit) -> list[str]:
    if fit.gate_passed is None:
        gate = _badge("gate not recorded in the file", _GREY)
    elif fit.gate_passed:
        gate = _badge("Diagnostics gate passed", _GREEN)
    else:
        gate = _badge("Diagnostics gate FAILED", _RED)
    # The calibration notebook's heading of this file: "## <Fit id> model".
    anchor = f"{fit.file.removesuffix('_posterior.nc').title()}-model"
    lines = [f"- **[{fit.component.title()}](#{anchor})** (`{fit.file}`): {gate}"]
    if fit.failures:
        shown = "; ".join(fit.failures[:4]) + (
            f"; and {len(fit.failures) - 4} more" if len(fit.failures) > 4 else ""
        )
        lines.append(f"  — {shown}")
    if fit.gate_json_disagrees:
        lines.append(
            "  — the run's gate.json records another verdict; the verdict above is the file's own"
        )
    return lines


def _parameters_md(fits: tuple[Fit, ...]) -> list[str]:
    rows = [
        "| fit | parameter | posterior mean ± sd | prior sd | contraction | the data |",
        "|---|---|---:|---:|---:|---|",
    ]
    for fit in fits:
        for p in fit.parameters:
            u = f" {p.unit}" if p.unit else ""
            if math.isnan(p.contraction):
                said = _badge("no prior draws in the file", _GREY)
            else:
                colour = {Informed.LEARNED: _GREEN, Informed.WEAKLY: _AMBER}.get(p.informed, _RED)
                said = _badge(p.informed.value, colour)
            rows.append(
                f"| {fit.component} | `{p.name}` | {fmt.number(p.posterior_mean)} ± "
                f"{fmt.number(p.posterior_sd)}{u} | {fmt.number(p.prior_sd)}{u} "
                f"| {fmt.number(p.contraction, 2)} | {said} |"
            )
    return rows


def _notes_md(notes: tuple[StepNote, ...]) -> list[str]:
    lines = []
    for n in notes:
        if n.blocked_by:
            lines.append(
                f"- {_badge('NOT RUN', _RED)}: step `{n.id}` ({n.step}) — fit `{n.blocked_by}` "
                "failed its diagnostics gate, so its results would rest on an untrusted posterior."
            )
        if n.ran_on_failed_gate:
            lines.append(
                f"- {_badge('RUN ON A FAILED GATE', _RED)}: step `{n.id}` ({n.step}) used fit "
                f"`{n.ran_on_failed_gate}`, whose diagnostics gate failed "
                "(`allow_failed_gate: true`); read its numbers with that in mind."
            )
    return lines


def markdown(screen: FirstScreen) -> str:
    """The first screen of the report, as Markdown (HTML spans for the verdict colours)."""
    parts = [f"# uavuq_bayes report — `{screen.run}`", ""]
    notes = _notes_md(screen.notes)
    if notes:
        parts += ["**Steps held back or run on a failed gate:**", *notes, ""]
    if screen.mission is not None:
        parts += [*_mission_md(screen.mission), ""]
    else:
        parts += ["### Mission", "No forecast in this run.", ""]
    if screen.monitor is not None:
        parts += [*_monitor_md(screen.monitor), ""]
    else:
        parts += ["### Fault monitor", "No fault-assessment campaign in this run.", ""]
    parts.append(
        f"### [Calibration]({'#' + SECTION['calibration']}): can it be trusted, what did it learn?"
    )
    if screen.fits:
        for fit in screen.fits:
            parts += _fit_md(fit)
        parts += [
            "",
            "Contraction `1 - var_post / var_prior` of each parameter's posterior against its "
            "prior draws: ≥ 0.5 learned, below 0.1 not informed by these tests.",
            "",
            *_parameters_md(screen.fits),
        ]
    else:
        parts.append("No posterior in this run (no NUTS calibration).")
    return "\n".join(parts) + "\n"
