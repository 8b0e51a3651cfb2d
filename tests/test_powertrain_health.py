"""The main job, reduced: workflows/powertrain_health.yaml's steps on slices of the shipped data
with short chains, a short forecast and a tiny fault campaign, so that every report notebook is executed
on every change (issue [G]). ``make demo`` runs the full-size workflow."""

import json
import re
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest
import yaml

from tests.health.test_diagnosis import TINY as TINY_CAMPAIGN  # 1 s warm-up, 5 s monitored
from tests.posteriors import TINY_BATTERY_FIT, TINY_MOTOR_FIT, tiny_battery_file, tiny_motor_files
from uavuq_bayes.workflow import run_workflow

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"
WORKFLOW = ROOT / "workflows" / "powertrain_health.yaml"


def reduced_workflow(folder: Path) -> Path:
    """The shipped workflow with absolute data paths, the suite's small fits in place of the
    full ones (the first 400 s of one discharge, 150 ms of two spin-ups; short chains) and the
    tiny campaign."""
    spec = yaml.safe_load(WORKFLOW.read_text())
    campaign = folder / "tiny_campaign.yaml"
    campaign.write_text(yaml.safe_dump(TINY_CAMPAIGN))
    for step in spec["steps"]:
        for key in ("data", "params", "profile", "flight"):
            if key in step:
                value = step[key]
                step[key] = (
                    [str((WORKFLOW.parent / p).resolve()) for p in value]
                    if isinstance(value, list)
                    else str((WORKFLOW.parent / value).resolve())
                )
        if step["step"] == "fit":  # the suite's small fits (tests/posteriors.py)
            step.pop("params", None)
            if step["component"] == "battery":
                step.update(data=[str(tiny_battery_file(folder / "data"))], **TINY_BATTERY_FIT)
            else:
                step.update(data=[str(p) for p in tiny_motor_files(folder / "data")],
                            **TINY_MOTOR_FIT)  # fmt: skip
        if step["step"] == "forecast":
            step["samples"] = 200
        if step["step"] == "assess":
            step["config"] = str(campaign)
        if step["step"] in ("forecast", "assess"):
            step["allow_failed_gate"] = True  # short chains fail the gate, as they should
    path = folder / "powertrain_health_reduced.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("powertrain_health")
    workflow = reduced_workflow(folder)
    lines = []
    manifest = run_workflow(workflow, folder / "run", log=lines.append)
    return folder / "run", manifest, lines


def test_the_shipped_workflow_has_every_stage_of_the_main_job():
    steps = [s["step"] for s in yaml.safe_load(WORKFLOW.read_text())["steps"]]
    assert steps == ["fit", "fit", "forecast", "assess", "report"]
    fits = [s for s in yaml.safe_load(WORKFLOW.read_text())["steps"] if s["step"] == "fit"]
    for fit in fits:
        assert (fit["chains"], fit["warmup"], fit["draws"]) == (4, 1000, 1000)
        assert all((WORKFLOW.parent / p).is_file() for p in fit["data"])


def test_reduced_run_writes_every_artefact_and_reports_progress(run):
    out, manifest, lines = run
    assert manifest["complete"]
    for name in ("battery_posterior.nc", "motor_posterior.nc", "forecast.nc", "forecast.csv",
                 "forecast_variance.csv", "assessment/detection.csv", "gate.json", "report.html"):  # fmt: skip
        assert (out / name).is_file(), name
    # Progress: every step announced with its position, NUTS settings logged.
    assert any(line.startswith("[1/5] battery") for line in lines)
    assert any("[5/5] report" in line for line in lines)
    assert any("NUTS: 2 chains x (30 + 60)" in line for line in lines)
    ran_anyway = {s["id"]: s.get("ran_on_failed_gate") for s in manifest["steps"]}
    assert ran_anyway["forecast"] == ran_anyway["assess"] == "battery"


def test_the_forecast_is_scored_on_the_shipped_flight_from_every_prediction_time(run):
    out, manifest, _ = run
    table = pd.read_csv(out / "prognostics.csv")
    eod_true = yaml.safe_load((DATA / "MANIFEST.yaml").read_text())["files"][
        "flight_survey.csv"]["eod_true_s"]  # fmt: skip
    np.testing.assert_allclose(
        table["t_pred_s"], [0.0, *np.round(eod_true * np.array([0.25, 0.5, 0.75, 0.9]))]
    )
    np.testing.assert_allclose(table["eod_true_s"], eod_true, rtol=1e-5)  # CSV: 6 digits
    assert (table["eod_q05_s"] <= table["eod_median_s"]).all()
    assert (table["eod_median_s"] <= table["eod_q95_s"]).all()
    scores = json.loads((out / "prognostics.json").read_text())
    assert set(scores["alpha_lambda"]) == {"alpha", "lambda", "beta", "met", "mass", "t_s"}
    assert 0.0 <= scores["alpha_lambda"]["mass"] <= 1.0
    assert (out / "figures" / "alpha_lambda.png").stat().st_size > 10_000
    assert "α-λ (α = 0.1" in (out / "report.html").read_text()


def test_every_report_notebook_executed_without_an_error(run):
    out, _, _ = run
    for name in ("calibration", "forecast", "diagnosis"):
        nb = nbformat.read(out / "notebooks" / f"{name}.ipynb", as_version=4)
        outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
        assert outputs, name
        assert not [o for o in outputs if o.output_type == "error"], name
        images = [o for o in outputs if "image/png" in o.get("data", {})]
        assert images, f"{name} shows no figure"


def test_report_is_self_contained_and_its_first_screen_gives_the_gate_verdict(run):
    out, _, _ = run
    html = (out / "report.html").read_text()
    gates = json.loads((out / "gate.json").read_text())
    assert set(gates) == {"battery", "motor"}
    # Short chains (60 and 100 draws per chain) cannot pass an ESS >= 400 gate: the report must say so, first.
    assert not any(g["passed"] for g in gates.values())
    first = html.find("Diagnostics gate FAILED")
    assert 0 <= first < html.find('id="Calibration"')  # the calibration notebook's heading
    for title in ("End-of-discharge forecast", "Fault diagnosis", "Trace and rank plots"):
        assert title in html
    # Figures embedded as data URIs, no reference to a file beside the report.
    assert len(re.findall(r'src="data:image/png;base64,', html)) >= 10
    assert not re.search(r'<img[^>]+src="(?!data:)', html)


def test_the_reduced_main_jobs_first_screen_gives_its_own_forecast_and_assessment(run):
    """Issue [U]: the answers come first, and they are the run's own files' numbers."""
    from tests.report.first_screen import (
        assert_prints_the_assessment,
        assert_prints_the_forecast,
        first_screen,
    )
    from uavuq_bayes.report import format as fmt
    from uavuq_bayes.report import summary

    out, _, _ = run
    html = (out / "report.html").read_text()
    first = first_screen(html)
    assert_prints_the_forecast(out, first)
    assert_prints_the_assessment(out, first)
    screen = summary.read(out)
    assert {fit.component for fit in screen.fits} == {"battery", "motor"}
    for fit in screen.fits:
        for p in fit.parameters:
            assert (
                f"{p.name} {fmt.number(p.posterior_mean)} ± {fmt.number(p.posterior_sd)}" in first
            )
            assert p.informed.value in first
    # Both steps that ran on the failed fits say so above the diagnostics.
    assert "RUN ON A FAILED GATE: step forecast" in first
    assert "RUN ON A FAILED GATE: step assess" in first
    assert str(ROOT) not in html[: html.index('id="Calibration"')]  # no machine paths up top
