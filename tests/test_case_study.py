"""The shipped paper case-study workflow, run with reduced sample counts: every figure is
written, and the numbers behind each show the property the paper states."""

import json
import math

import numpy as np
import pytest
import yaml

from uavuq_bayes import sensitivity_study, workflow
from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.steps.paper_figures import PaperFigures
from uavuq_bayes.steps.sensitivity import SensitivitySettings
from uavuq_bayes.uncertainty import taxonomy

FIGURE_DEFAULTS = PaperFigures(step="paper_figures").model_dump(exclude={"step", "id", "seed"})
SENSITIVITY_DEFAULTS = SensitivitySettings(step="sensitivity").model_dump()

SHIPPED = "workflows/paper_case_study.yaml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
FIGURES = (
    "fig4a_battery_paths", "fig4b_voltage_kde", "fig5_pwm_and_line_voltages",
    "fig5_eq3_frequency_degradation", "fig6_switch_failure", "fig7_lognormal_B_J", "fig8_spin_up",
    "sobol_eod_time", "sobol_steady_speed", "variance_by_category_eod_time",
    "variance_by_category_voltage",
)  # fmt: skip

# Reduced counts and horizons: same code paths, a fraction of the cost.
OVERRIDES = {
    "paper_figures": {
        "fig4": {"n_samples": 200, "t_end": 20.0},
        "fig5": {"degradation_paths": 50, "n_points": 2001},
        "fig6": {"failure_samples": 20_000, "n_points": 2001},
        "fig7": {"n_samples": 4000, "corr_lnB_lnJ": 0.5},
        "fig8": {"n_samples": 10},
    },
    "sensitivity": {
        "eod": {"n_base": 16},
        "speed": {"n_base": 4, "t_end": 0.4, "average_s": 0.1},
        "by_category": {"n_base": 16},
        "voltage_by_category": {"n_base": 32, "t_end": 5.0},
    },
}


def test_shipped_workflow_uses_the_papers_numbers():
    shipped = workflow.load_workflow(SHIPPED)
    figures = {s.kind.name: s.options() for s in shipped.steps}["paper_figures"]
    fig4 = figures["fig4"]
    assert (fig4["n_samples"], fig4["dt"], fig4["t_end"], fig4["power_w"]) == (
        1000,
        0.1,
        100.0,
        8.0,
    )
    assert fig4["sigma2_q_sp"] == fig4["sigma2_q_bp"] == 10.0 and fig4["kde_bandwidth"] == 0.125
    fig5 = figures["fig5"]
    assert (fig5["f"], fig5["f_st"], fig5["f_ratio"], fig5["voltage"]) == (1.0, 20.0, 0.95, 4.0)
    assert figures["fig6"]["failed_element"] == [2, 3]
    assert figures["fig8"]["omega_n_rpm"] == 675.0


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    base = tmp_path_factory.mktemp("case_study")
    content = yaml.safe_load(open(SHIPPED))
    for step in content["steps"]:
        for group, values in OVERRIDES[step["step"]].items():
            step.setdefault(group, {}).update(values)
    wf = base / "small.yaml"
    wf.write_text(yaml.safe_dump(content))
    out = base / "out"
    manifest = workflow.run_workflow(wf, out)
    summary = json.loads((out / "summary.json").read_text())
    sensitivity = json.loads((out / "sensitivity.json").read_text())
    return out, manifest, summary, sensitivity


def test_every_figure_is_a_png_and_listed_in_the_manifest(run):
    out, manifest, _, _ = run
    listed = {f for step in manifest["steps"] for f in step["outputs"]}
    for name in FIGURES:
        path = out / "figures" / f"{name}.png"
        assert path.read_bytes()[:8] == PNG_MAGIC and path.stat().st_size > 10_000
        assert f"figures/{name}.png" in listed
    assert {"summary.json", "sensitivity.json"} <= listed
    assert (out / "workflow.resolved.yaml").is_file()


def test_fig4_reports_how_the_initial_spread_was_made_and_the_spread_grows(run):
    fig4 = run[2]["fig4"]
    spread = fig4["initial_spread"]
    assert "state of charge" in spread["method"] and spread["paper_V0"] == {
        "mean": 4.6,
        "sd": 0.316,
    }
    assert spread["V0_mean"] < spread["V_full_charge"] < 4.6
    assert spread["V0_sd"] > 0
    sd = np.array(fig4["voltage"]["sd"])
    assert sd[-1] > sd[0]  # the Eq. (2) noise adds to the initial spread
    end = fig4["at_t_end"]
    assert end["kde_kernel_sd_v"] == pytest.approx(0.125 * end["sd"])
    assert 0 < end["l1_distance_kde_gaussian"] < 2


def test_fig5_degraded_signal_differs_and_eq3_paths_never_increase(run):
    fig5 = run[2]["fig5"]
    assert fig5["f_star_hz"] == pytest.approx(0.95)
    assert 0 < fig5["F1_time_fraction_differing"] < 0.5
    eq3 = fig5["eq3_degradation"]
    assert eq3["never_increases"] and eq3["final_f_max"] <= 1.0
    # E[exp(eta)] = 1: the mean path ends at f* within 4 standard errors of 50 paths.
    assert abs(eq3["final_f_mean"] - 0.95) < 4 * eq3["final_f_sd"] / math.sqrt(50)


def test_fig6_failed_switch_breaks_the_zero_sum_of_line_voltages(run):
    fig6 = run[2]["fig6"]
    assert fig6["original_value"] == -1.0
    mean_sum = fig6["mean_v_ab_plus_v_bc_plus_v_ca"]
    assert abs(mean_sum["healthy"]) < 1e-12 and mean_sum["failed"] > 0.1
    rel = fig6["reliability"]
    p, n = rel["p_any_failure_exact"], rel["samples"]
    assert abs(rel["p_any_failure_monte_carlo"] - p) < 4 * math.sqrt(p * (1 - p) / n)


def test_fig7_lognormal_samples_are_positive_with_the_set_moments(run):
    fig7 = run[2]["fig7"]
    for name in ("B", "J"):
        q = fig7[name]
        assert q["all_positive"] and q["min"] > 0
        assert q["sigma_ln_sampled"] == pytest.approx(q["sigma_ln_set"], rel=0.05)
    assert fig7["corr_lnB_lnJ_sampled"] == pytest.approx(0.5, abs=0.05)


def test_fig8_spin_up_time_constant_is_inertia_over_friction(run):
    fig8 = run[2]["fig8"]
    nominal = mot.MotorParams()
    assert fig8["time_constant_s"]["min"] < nominal.J / nominal.B * 3
    assert fig8["t95_s"]["median"] == pytest.approx(
        fig8["time_constant_s"]["median"] * math.log(20)
    )
    assert fig8["speed_at_t_end_rpm"]["max"] <= 675.0


def test_sensitivity_indices_are_reported_for_each_input_and_category(run):
    sens = run[3]
    assert set(sens["eod_time"]["eod_s"]) == set(SENSITIVITY_DEFAULTS["eod"]["inputs"])
    assert set(sens["steady_speed"]["steady_speed_rad_s"]) == set(
        SENSITIVITY_DEFAULTS["speed"]["inputs"]
    )
    cats = sens["eod_time_by_category"]["eod_s"]
    assert set(cats) == {
        "model_parameter",
        "input_initial_condition",
        "input_operational",
        "method_numerical",
    }
    assert cats["method_numerical"]["ST"] < 0.01  # a 1e-6 relative solver error is negligible
    assert set(sens["voltage_by_category"]["voltage_v"]) == {
        "input_initial_condition",
        "model_abstraction",
    }


@pytest.mark.parametrize(
    "step, message",
    [
        ({"fig4": {"n_sample": 10}}, r"unknown key 'steps\[0\].fig4.n_sample'"),
        ({"fig4": {"dt": 0.3}}, r"steps\[0\].fig4.t_end: .*whole number"),
        ({"fig5": {"degradation_dt": 7000.0}}, r"fig5.degradation_horizon_s: .*whole number"),
        ({"fig6": {"failed_element": [1, 3]}}, r"fig6.failed_element: SM\(1,3\) is 0"),
        ({"fig6": {"failed_element": [2, 4]}}, r"fig6.failed_element\[1\]: input should be less"),
        ({"fig6": {"failed_element": [2]}}, r"fig6.failed_element: list should have at least 2"),
        ({"fig5": {"f_ratio": 1.2}}, r"fig5.f_ratio: input should be less than or equal to 1"),
        ({"fig7": {"corr_lnB_lnJ": 1.0}}, r"fig7.corr_lnB_lnJ: input should be less than 1"),
        ({"fig4": {"n_samples": "many"}}, r"fig4.n_samples: input should be a valid integer"),
        ({"fig4": {"n_samples": 10.0}}, r"fig4.n_samples: input should be a valid integer"),
        ({"fig4": {"power_w": float("nan")}}, r"fig4.power_w: input should be a finite number"),
        ({"fig8": {"t_end": -2.0}}, r"fig8.t_end: input should be greater than 0"),
    ],
)
def test_bad_figure_settings_are_named_before_anything_runs(tmp_path, step, message):
    wf = tmp_path / "bad.yaml"
    wf.write_text(yaml.safe_dump({"name": "bad", "steps": [{"step": "paper_figures", **step}]}))
    with pytest.raises(InputError, match=message):
        workflow.load_workflow(wf)


@pytest.mark.parametrize(
    "step, message",
    [
        ({"eod": {"inputs": ["B"]}}, r"steps\[0\].eod.inputs\[0\]: input should be 'q_mobile'"),
        ({"speed": {"inputs": ["soc_0"]}}, r"speed.inputs\[0\]: input should be 'B'"),
        (
            {"by_category": {"eod_inputs": []}},
            r"by_category.eod_inputs: list should have at least 1",
        ),
        ({"voltage_by_category": {"t_end": 5.05}}, r"voltage_by_category.t_end: .*whole number"),
    ],
)
def test_bad_sensitivity_settings_are_named_before_anything_runs(tmp_path, step, message):
    wf = tmp_path / "bad.yaml"
    wf.write_text(yaml.safe_dump({"name": "bad", "steps": [{"step": "sensitivity", **step}]}))
    with pytest.raises(InputError, match=message):
        workflow.load_workflow(wf)


def test_the_inputs_the_sensitivity_models_take_are_registered_quantities():
    for name in sensitivity_study.EOD_INPUTS + sensitivity_study.SPEED_INPUTS:
        assert name in taxonomy.REGISTRY


def test_defaults_cover_every_figure():
    assert set(FIGURE_DEFAULTS) == {"fig4", "fig5", "fig6", "fig7", "fig8"}
