"""What a report's first screen must print: the run's own forecast and assessment numbers, in
the report's formats (the small run of tests/report; the reduced main job can use them too)."""

import html as html_lib
import json
import re

import pandas as pd

from uavuq_bayes.report import format as fmt


def first_screen(report_html: str) -> str:
    """The text above the first notebook's heading as a reader sees it: cells and items apart,
    inline markup gone."""
    first = report_html.index('id="Calibration"')
    blocks = re.sub(r"</?(td|th|tr|li|p|h\d|ul|table|div)\b[^>]*>", " ", report_html[:first])
    return " ".join(html_lib.unescape(re.sub(r"<[^>]+>", "", blocks)).split())


def assert_prints_the_forecast(run, first: str) -> None:
    rows = pd.read_csv(run / "forecast.csv").set_index("quantity")
    eod = rows.loc["eod_s"]
    assert f"P(mission completed) = {fmt.percent(rows.loc['p_complete', 'mean'])}" in first
    assert (
        f"End of discharge: {fmt.number(eod['median'])} s "
        f"(90 %: {fmt.number(eod['q05'])}–{fmt.number(eod['q95'])} s)"
    ) in first
    charge = rows.loc["charge_left_c"]
    if pd.notna(charge["median"]):
        assert f"Charge left at the profile's end: {fmt.number(charge['median'])} C" in first


def assert_prints_the_assessment(run, first: str) -> None:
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
