"""report.html of a small run: the shipped notebooks, found in the installed package, execute
on it, and its first screen prints the run's own forecast, assessment and posterior numbers
above every diagnostic section."""

import re

import pandas as pd
import pytest

from tests.report.first_screen import (
    assert_prints_the_assessment,
    assert_prints_the_forecast,
    first_screen,
)
from uavuq_bayes.report import format as fmt
from uavuq_bayes.report import notebooks, summary


@pytest.fixture(scope="module")
def report(small_run):
    text = notebooks.build_report(small_run).read_text()
    return small_run, text, first_screen(text)


def test_the_shipped_notebooks_are_found_in_the_package_and_all_run(report):
    run, _, _ = report
    assert [nb.name for nb in notebooks.applicable(run)] == ["calibration", "forecast", "diagnosis"]
    for nb in notebooks.NOTEBOOKS:
        with notebooks.notebook_source(nb.name) as source:
            assert source.is_file() and source.parent.name == "notebooks"
        assert (run / "notebooks" / f"{nb.name}.ipynb").is_file()


def test_the_first_screen_prints_the_forecast_csv_numbers(report):
    run, _, first = report
    charge = pd.read_csv(run / "forecast.csv").set_index("quantity").loc["charge_left_c"]
    assert pd.notna(charge["median"])  # so the charge left is among what is checked
    assert_prints_the_forecast(run, first)


def test_the_first_screen_prints_the_assessment_numbers(report):
    run, _, first = report
    assert_prints_the_assessment(run, first)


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
