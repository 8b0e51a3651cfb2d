"""The first screen of the report gives the run's own numbers: forecast, monitor, calibration."""

import json
import re

import arviz as az
import numpy as np
import pandas as pd
import pytest

from tests.report.conftest import write_posterior
from uavuq_bayes.report import format as fmt
from uavuq_bayes.report import summary
from uavuq_bayes.report.calibration import Informed


@pytest.fixture(scope="module")
def screen(small_run):
    return summary.read(small_run)


def test_the_mission_verdict_is_forecast_csv_as_written(small_run, screen):
    rows = pd.read_csv(small_run / "forecast.csv").set_index("quantity")
    m = screen.mission
    assert m.p_complete == rows.loc["p_complete", "mean"]
    assert (m.eod.median, m.eod.q05, m.eod.q95) == tuple(
        rows.loc["eod_s", ["median", "q05", "q95"]]
    )
    assert m.profile == "mission_survey.csv"  # the file name, not the machine's path
    assert m.mission_end_s == 2000.0
    others = {q.name: q for q in m.others}
    assert others["charge_left_c"].median == rows.loc["charge_left_c", "median"]


def test_the_monitor_rates_are_the_assessment_files_as_written(small_run, screen):
    far = json.loads((small_run / "assessment" / "summary.json").read_text())["false_alarm_rate"]
    detection = pd.read_csv(small_run / "assessment" / "detection.csv")
    mon = screen.monitor
    assert mon.false_alarm_measured == far["measured_on_test"]
    assert list(mon.false_alarm_ci95) == far["ci95"]
    assert mon.within_target is True
    faulted = detection[detection["fault"] != "none"]
    assert [c.fault for c in mon.cases] == faulted["fault"].tolist()
    np.testing.assert_array_equal(
        [c.detection_rate for c in mon.cases], 1.0 - faulted["missed_detection_rate"]
    )
    np.testing.assert_array_equal(
        [c.isolation_accuracy for c in mon.cases], faulted["isolation_accuracy"]
    )
    np.testing.assert_array_equal(
        [c.delay_mean_s for c in mon.cases], faulted["detection_delay_mean_s"]
    )


def test_the_gate_is_read_from_the_posterior_file_not_only_from_gate_json(screen):
    (fit,) = screen.fits
    assert fit.gate_passed is False  # gate.json says passed; the file it shows says failed
    assert fit.gate_json_disagrees
    assert fit.failures == ("R_s: r_hat 1.05 > 1.01", "(sampler): 3 divergent transitions")


def test_a_posterior_that_passed_its_gate_reads_passed_without_gate_json(tmp_path):
    write_posterior(tmp_path / "motor_posterior.nc", gate_passed=True)
    (fit,) = summary.read(tmp_path).fits
    assert fit.gate_passed is True and fit.failures == ()
    assert "Diagnostics gate passed" in summary.markdown(summary.read(tmp_path))


def test_contraction_says_what_the_data_pinned_down_and_what_they_left_at_the_prior(
    small_run, screen
):
    idata = az.from_netcdf(small_run / "motor_posterior.nc")
    params = {p.name: p for p in screen.fits[0].parameters}
    assert list(params) == ["k_e", "R_s"]  # the file's `calibrated` order
    for name, p in params.items():
        expected = 1 - np.var(idata.posterior[name].values) / np.var(idata.prior[name].values)
        assert p.contraction == pytest.approx(expected, rel=1e-12)
    assert params["k_e"].informed is Informed.LEARNED
    assert params["R_s"].informed is Informed.NOT_INFORMED  # posterior drawn from the prior
    assert params["k_e"].unit == "V s/rad"


def test_blocked_and_run_on_a_failed_gate_steps_are_named(screen):
    notes = {n.id: n for n in screen.notes}
    assert notes["assess"].blocked_by == "motor"
    assert notes["forecast"].ran_on_failed_gate == "motor"


def test_the_first_screen_prints_those_numbers_and_links_each_answer(screen):
    text = summary.markdown(screen)
    m, mon = screen.mission, screen.monitor
    verdict = rf"P\(mission completed\) = <span[^>]*>{re.escape(fmt.percent(m.p_complete))}</span>"
    assert re.search(verdict, text)
    assert (
        f"{fmt.number(m.eod.median)} s (90 %: {fmt.number(m.eod.q05)}–{fmt.number(m.eod.q95)} s)"
        in text
    )
    charge = {q.name: q for q in m.others}["charge_left_c"]
    assert f"Charge left at the profile's end:** {fmt.number(charge.median)} C" in text
    soc = {q.name: q for q in m.others}["soc_at_end"]
    assert (
        f"State of charge at the profile's end:** {fmt.percent(soc.median)} "
        f"(90 %: {fmt.percent(soc.q05)}–{fmt.percent(soc.q95)}) — of the samples that complete"
    ) in text
    assert fmt.percent(mon.false_alarm_measured) in text
    lo, hi = mon.false_alarm_ci95
    assert f"95 %: {fmt.percent(lo)}–{fmt.percent(hi)}" in text
    assert "| switch open | 0.300 | 6 | 83.3 % | 0.0421 | 0.0713 | 80.0 % |" in text
    assert "not informed by these tests" in text and "learned" in text
    assert "NOT RUN" in text and "RUN ON A FAILED GATE" in text
    assert "Diagnostics gate FAILED" in text
    for anchor in summary.SECTION.values():
        assert f"(#{anchor})" in text
    assert not re.search(r"/machine/that/made/it", text)
