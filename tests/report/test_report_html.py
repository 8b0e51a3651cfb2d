"""report.html of a small run: the shipped notebooks, found in the installed package, execute
on it, and its first screen prints the run's own forecast, assessment and posterior numbers
above every diagnostic section."""

import html as html_lib
import json
import re

import pandas as pd
import pytest

from uavuq_bayes.report import format as fmt
from uavuq_bayes.report import notebooks, summary


@pytest.fixture(scope="module")
def report(small_run):
    path = notebooks.build_report(small_run)
    text = path.read_text()
    first = text.index('id="Calibration"')  # the first notebook's heading
    # The first screen as a reader sees it: cells and items apart, inline markup gone.
    blocks = re.sub(r"</?(td|th|tr|li|p|h\d|ul|table|div)\b[^>]*>", " ", text[:first])
    plain = html_lib.unescape(re.sub(r"<[^>]+>", "", blocks))
    return small_run, text, " ".join(plain.split())


def test_the_shipped_notebooks_are_found_in_the_package_and_all_run(report):
    run, _, _ = report
    assert [nb.name for nb in notebooks.applicable(run)] == ["calibration", "forecast", "diagnosis"]
    for nb in notebooks.NOTEBOOKS:
        with notebooks.notebook_source(nb.name) as source:
            assert source.is_file() and source.parent.name == "notebooks"
        assert (run / "notebooks" / f"{nb.name}.ipynb").is_file()


def test_the_first_screen_prints_the_forecast_csv_numbers(report):
    run, _, first = report
    rows = pd.read_csv(run / "forecast.csv").set_index("quantity")
    eod = rows.loc["eod_s"]
    assert f"P(mission completed) = {fmt.percent(rows.loc['p_complete', 'mean'])}" in first
    assert (
        f"End of discharge: {fmt.number(eod['median'])} s "
        f"(90 %: {fmt.number(eod['q05'])}–{fmt.number(eod['q95'])} s)"
    ) in first
    charge = rows.loc["charge_left_c"]
    assert f"Charge left at the profile's end: {fmt.number(charge['median'])} C" in first


def test_the_first_screen_prints_the_assessment_numbers(report):
    run, _, first = report
    far = json.loads((run / "assessment" / "summary.json").read_text())["false_alarm_rate"]
    assert f"False-alarm rate per healthy run: {fmt.percent(far['measured_on_test'])}" in first
    lo, hi = far["ci95"]
    assert (
        f"95 %: {fmt.percent(lo)}–{fmt.percent(hi)}, {far['test_runs']} healthy test runs" in first
    )
    detection = pd.read_csv(run / "assessment" / "detection.csv")
    for _, row in detection[detection["fault"] != "none"].iterrows():
        cells = [row["fault"].replace("_", " "), fmt.number(row["magnitude"]),
                 fmt.percent(1 - row["missed_detection_rate"]),
                 fmt.number(row["detection_delay_mean_s"]), fmt.percent(row["isolation_accuracy"])]  # fmt: skip
        assert all(cell in first for cell in cells), cells


def test_the_first_screen_gives_the_posteriors_own_gate_and_what_each_parameter_learned(report):
    run, _, first = report
    screen = summary.read(run)
    assert "Diagnostics gate FAILED" in first  # from the file; gate.json says passed
    assert "R_s: r_hat 1.05 > 1.01" in first
    for p in screen.fits[0].parameters:
        assert f"{p.name} {fmt.number(p.posterior_mean)} ± {fmt.number(p.posterior_sd)}" in first
        assert p.informed.value in first
    assert "NOT RUN: step assess (assess) — fit motor failed its diagnostics gate" in first
    assert "RUN ON A FAILED GATE: step forecast (forecast) used fit motor" in first


def test_every_first_screen_link_lands_on_a_section_and_no_machine_path_is_printed(report):
    _, text, _ = report
    head = text[: text.index('id="Calibration"')]
    links = set(re.findall(r'href="#([^"]+)"', head))
    assert {"Calibration", "End-of-discharge-forecast", "Fault-diagnosis", "Motor-model"} <= links
    for anchor in links:
        assert f'id="{anchor}"' in text, anchor
    assert "/machine/that/made/it" not in text
    assert "mission_survey.csv" in text and "spinup_d030.csv (checksum not recorded" in text
