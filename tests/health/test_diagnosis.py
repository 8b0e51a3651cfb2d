"""Fault diagnosis: campaign settings, posteriors, threshold, CUSUM, and a tiny campaign end to
end."""

import json

import arviz as az
import jax
import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

import uavuq_bayes  # noqa: F401  (float64)
from uavuq_bayes.cli import app
from uavuq_bayes.errors import InputError
from uavuq_bayes.health import diagnosis as dg
from uavuq_bayes.health import faults
from uavuq_bayes.health.diagnosis import replications
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.settings import validate

COLUMNS = [
    "fault", "magnitude", "replications", "false_alarm_rate", "missed_detection_rate",
    "detection_delay_mean_s", "detection_delay_p95_s", "isolation_accuracy",
]  # fmt: skip
# Small enough for a test: 5 s monitored after 1 s of warm-up.
TINY = {
    "warmup_s": 1.0,
    "horizon_s": 5.0,
    "baseline_s": [0.0, 2.0],
    "onsets_s": [2.5],
    "detector": {"false_alarm_rate": 0.1, "confidence": 0.9, "isolation_window_s": 2.0},
    "healthy": {"calibration": 22, "test": 24},
    "replications": 6,
    "budget_replications": 4,
    "faults": [
        {"type": "switch_open", "element": [2, 3], "magnitudes": [0.3]},
        {"type": "battery_resistance", "magnitudes": [0.5]},
    ],
    "chunk_size": 16,
}


def _lognormal(rng, median, sigma, shape=(2, 50)):
    return median * np.exp(sigma * rng.standard_normal(shape))


@pytest.fixture(scope="module")
def posteriors(tmp_path_factory):
    """Synthetic posteriors around the defaults, shaped like `uavuq fit` writes them."""
    rng = np.random.default_rng(0)
    folder = tmp_path_factory.mktemp("posteriors")
    cell, motor = bat.BatteryParams(), mot.MotorParams()
    battery = az.from_dict(posterior={
        "q_mobile": _lognormal(rng, cell.q_mobile, 0.01), "R_o": _lognormal(rng, cell.R_o, 0.02),
        "sigma_v": _lognormal(rng, 0.01, 0.05), "sigma_q_sp": _lognormal(rng, 3.0, 0.1),
        "sigma_q_bp": _lognormal(rng, 3.0, 0.1),
    })  # fmt: skip
    motor_post = az.from_dict(posterior={
        **{n: _lognormal(rng, getattr(motor, n), 0.01) for n in dg.MOTOR_PARAMETERS},
        "sigma_omega": _lognormal(rng, 1.0, 0.05), "sigma_current": _lognormal(rng, 0.05, 0.05),
    })  # fmt: skip
    paths = {"battery": folder / "battery.nc", "motor": folder / "motor.nc"}
    battery.to_netcdf(paths["battery"])
    motor_post.to_netcdf(paths["motor"])
    return paths


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("config") / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


@pytest.fixture(scope="module")
def assessment(posteriors, tiny_config, tmp_path_factory):
    """The tiny campaign through ``assess_faults`` (what ``uavuq assess faults`` runs)."""
    out = tmp_path_factory.mktemp("run") / "assessment"
    dg.assess_faults([posteriors["battery"], posteriors["motor"]], out, config=tiny_config, seed=3)
    return out


def tiny(**changes):
    return validate(dg.Campaign, {**TINY, **changes}, "TINY")


def _config_error(tmp_path, content, match):
    path = tmp_path / "campaign.yaml"
    path.write_text(yaml.safe_dump(content))
    with pytest.raises(InputError, match=match):
        dg.load_campaign(path)


def test_unknown_config_keys_are_named_with_the_file(tmp_path):
    _config_error(tmp_path, {"detectr": {}}, r"campaign.yaml: unknown key 'detectr'")
    _config_error(tmp_path, {"detector": {"drift": 1}}, r"unknown key 'detector.drift'")
    _config_error(tmp_path, {"faults": [{"type": "friction", "magnitudes": [1], "size": 2}]},
                  r"unknown key 'faults\[0\].size'")  # fmt: skip


def test_unknown_fault_type_and_nonpositive_magnitude_are_refused_with_their_key(tmp_path):
    _config_error(tmp_path, {"faults": [{"type": "stuck", "magnitudes": [0.1]}]},
                  r"faults\[0\].type: unknown fault type .*got 'stuck'")  # fmt: skip
    _config_error(tmp_path, {"faults": [{"type": "friction", "magnitudes": [0.2, 0.0]}]},
                  r"faults\[0\].magnitudes\[1\]: .*must lie in")  # fmt: skip


def test_a_fault_without_observable_effect_is_refused_rather_than_scored(tmp_path):
    _config_error(tmp_path, {"faults": [{"type": "pwm_frequency_drop", "magnitudes": [0.05]}]},
                  r"faults\[0\].type: pwm_frequency_drop has no observable effect")  # fmt: skip
    _config_error(tmp_path, {"faults": [{"type": "switch_open", "element": [3, 1],
                                         "magnitudes": [1.0]}]},
                  r"faults\[0\].element: .*no observable effect")  # fmt: skip
    _config_error(tmp_path, {"faults": [{"type": "friction", "element": [2, 3],
                                         "magnitudes": [1.0]}]},
                  r"faults\[0\].element: only switch_open")  # fmt: skip
    _config_error(tmp_path, {"faults": [{"type": "friction", "magnitudes": [1.0]},
                                        {"type": "friction", "magnitudes": [2.0]}]},
                  "faults: each fault type may appear once")  # fmt: skip


def test_rules_between_keys_are_refused_naming_the_key(tmp_path):
    _config_error(tmp_path, {"healthy": {"calibration": 100}},
                  r"campaign.yaml: healthy.calibration: .*need at least 459")  # fmt: skip
    _config_error(tmp_path, {"onsets_s": [2.0]}, "onsets_s: must lie after the baseline window")
    _config_error(tmp_path, {"baseline_s": [0.0, 40.0]}, r"baseline_s: .*< horizon_s")
    _config_error(tmp_path, {"sensors": {"battery_hz": 3.0}},
                  "sensors.speed_hz: must be a whole multiple of sensors.battery_hz")  # fmt: skip
    _config_error(tmp_path, {"detector": {"isolation_window_s": 1.0}},
                  r"detector.isolation_window_s: must span two battery samples")  # fmt: skip


def test_bounds_and_types_are_refused_naming_the_key(tmp_path):
    _config_error(tmp_path, {"detector": {"false_alarm_rate": 1.5}},
                  r"detector.false_alarm_rate: input should be less than 1, got 1.5")  # fmt: skip
    _config_error(tmp_path, {"operating_point": {"duty": True}},
                  r"operating_point.duty: input should be a valid number, got True")  # fmt: skip
    _config_error(tmp_path, {"healthy": {"test": 10.5}}, r"healthy.test: .*valid integer")
    _config_error(tmp_path, {"warmup_s": float("inf")}, r"warmup_s: .*finite number")
    _config_error(tmp_path, {"solver": {"name": "rk4"}}, r"solver.name: must be one of .*'rk4'")


def test_keys_not_given_keep_their_defaults_within_a_section():
    campaign = tiny(detector={"false_alarm_rate": 0.1, "confidence": 0.9})
    assert campaign.detector.cusum_drift == dg.Campaign().detector.cusum_drift
    assert campaign.detector.isolation_window_s == dg.Campaign().detector.isolation_window_s
    assert campaign.baseline_s == (0.0, 2.0) and isinstance(campaign.baseline_s[1], float)


def test_the_simulation_cache_key_holds_what_a_run_depends_on_and_nothing_else():
    key = replications._simulation_settings
    assert key(tiny()) == key(tiny(detector={"false_alarm_rate": 0.2, "confidence": 0.9},
                                    replications=3, onsets_s=[3.0]))  # fmt: skip
    assert hash(key(tiny())) == hash(key(tiny(healthy={"calibration": 30, "test": 5})))
    assert key(tiny()) != key(tiny(horizon_s=6.0))
    assert key(tiny()) != key(tiny(solver={"rtol": 1e-7}))
    assert key(tiny()) != key(tiny(operating_point={"duty": 0.7}))


def test_a_posterior_without_a_needed_variable_is_named(tmp_path):
    path = tmp_path / "motor.nc"
    az.from_dict(posterior={n: np.ones((1, 4)) for n in ("B", "J", "R_s", "k_e")}).to_netcdf(path)
    with pytest.raises(InputError, match=r"motor.nc: motor posterior lacks variable 'L_M'"):
        dg.read_posteriors([path])


def test_battery_faults_need_the_battery_posterior(posteriors):
    model = dg.read_posteriors([posteriors["motor"]])
    with pytest.raises(InputError, match="battery_resistance needs the battery posterior"):
        dg.check_coverage(tiny(), model)


def test_the_motor_fits_current_noise_is_the_battery_current_noise(posteriors):
    model = dg.read_posteriors([posteriors["battery"], posteriors["motor"]])
    assert model.source("sigma_i") == f"posterior {posteriors['motor']}"
    assert model.source("C_q_multiplier") == "registry prior"
    np.testing.assert_allclose(np.median(model.draws["motor"]["sigma_i"]), 0.05, rtol=0.05)


def test_pac_threshold_exceeds_alpha_in_at_most_1_minus_confidence_of_calibration_sets():
    """For exponential statistics the false-alarm rate above ``h`` is ``exp(-h)``."""
    rng = np.random.default_rng(1)
    alpha, confidence, n = 0.01, 0.95, 300
    rates = np.array([
        np.exp(-dg.pac_threshold(rng.exponential(size=n), alpha, confidence)) for _ in range(4000)
    ])  # fmt: skip
    exceeded = np.mean(rates > alpha)
    assert exceeded <= 1 - confidence + 3 * np.sqrt(0.05 * 0.95 / 4000)
    assert exceeded > 0.03  # with n = 300 the bound is nearly tight (0.99^300 = 0.049)


def test_cusum_alarms_after_a_mean_shift_estimates_its_start_and_restarts():
    rng = np.random.default_rng(2)
    z = rng.standard_normal((600, 2))
    z[300:, 1] += 1.5
    mask = np.ones_like(z, dtype=bool)
    G, alarm, start = (np.asarray(a) for a in dg.cusum(z, mask, 0.5, np.ones(2), 15.0))
    first = int(np.argmax(alarm))
    assert alarm.any() and 300 < first < 340 and not alarm[:300].any()
    assert abs(int(start[first]) - 300) <= 10
    assert G[first] > 15.0 and G[first + 1] < 3.0  # all CUSUMs restart after an alarm


def test_detection_csv_has_the_stated_columns_and_one_row_per_fault_and_magnitude(assessment):
    table = pd.read_csv(assessment / "detection.csv")
    assert list(table.columns) == COLUMNS
    assert list(table["fault"]) == ["none", "switch_open", "battery_resistance"]
    assert table.loc[0, "replications"] == TINY["healthy"]["test"]
    assert list(table["replications"][1:]) == [TINY["replications"]] * 2
    for name in dg.OUTPUT_FILES:
        assert (assessment / name).stat().st_size > 0


def test_large_faults_are_detected_after_their_onset_and_isolated(assessment):
    table = pd.read_csv(assessment / "detection.csv").set_index("fault")
    for fault in ("switch_open", "battery_resistance"):
        assert table.loc[fault, "missed_detection_rate"] == 0.0
        assert 0.0 < table.loc[fault, "detection_delay_mean_s"] < 3.0
        assert table.loc[fault, "isolation_accuracy"] >= 5 / 6


def test_healthy_false_alarm_rate_is_measured_on_runs_not_used_for_the_threshold(assessment):
    summary = json.loads((assessment / "summary.json").read_text())
    far = summary["false_alarm_rate"]
    assert far["test_runs"] == 24 and far["calibration_runs"] == 22
    low, high = far["ci95"]
    assert low <= far["measured_on_test"] <= high
    assert far["measured_on_test"] <= 0.25  # target 0.1: a 24-run test set cannot say more
    shares = pd.read_csv(assessment / "uncertainty_budget.csv")
    assert set(shares["category"]) == {c.value for c in dg.RANDOM_CATEGORIES} | {"method_numerical"}
    # Shares sum to one per channel, to the 6 significant digits the CSV keeps.
    np.testing.assert_allclose(shares.groupby("channel")["variance_share"].sum(), 1.0, rtol=1e-5)


def test_the_same_seed_gives_the_same_draws_and_noise(posteriors):
    campaign = tiny()
    model = dg.read_posteriors([posteriors["battery"], posteriors["motor"]])
    key = jax.random.PRNGKey(7)
    runs = [faults.healthy(), faults.make_fault("switch_open", 0.3, 2.5)]
    first, second = (dg.sample_replications(model, campaign, key, runs) for _ in range(2))
    for a, b in zip(jax.tree.leaves(first), jax.tree.leaves(second), strict=True):
        np.testing.assert_array_equal(a, b)
    # Simulation is a pure function of the replication; the randomness is in its draws and noise.
    clean = {c: np.zeros((2, len(campaign.times(c)))) for c in dg.CHANNELS}
    measured = [dg.measure(clean, reps) for reps in (first, second)]
    for c in dg.CHANNELS:
        np.testing.assert_array_equal(measured[0][c], measured[1][c])
    other = dg.sample_replications(model, campaign, jax.random.PRNGKey(8), runs)
    assert not np.array_equal(first.values["B"], other.values["B"])


def test_simulate_returns_each_run_in_its_place_whatever_the_grouping(posteriors):
    """simulate() regroups runs into homogeneous chunks (healthy / faulted / tolerance) and
    pads each group: every run must still come back in its own row, equal to its solo run.
    The tiny campaign's chunks (16 runs): the program the assessment fixture compiled."""
    campaign = tiny()
    model = dg.read_posteriors([posteriors["battery"], posteriors["motor"]])
    runs = [faults.make_fault("switch_open", 0.3, 2.5), faults.healthy(),
            faults.make_fault("battery_resistance", 0.5, 2.5), faults.healthy(), faults.healthy()]  # fmt: skip
    reps = dg.sample_replications(model, campaign, jax.random.PRNGKey(3), runs)
    rtol = np.array([1e-6, 1e-6, 1e-6, 1e-8, 1e-6])  # three groups of three sizes
    together = dg.simulate(campaign, reps, rtol)
    for i in range(len(runs)):
        one = jax.tree.map(lambda leaf, i=i: np.asarray(leaf)[i : i + 1], reps)
        alone = dg.simulate(campaign, one, rtol[i : i + 1])
        for c in dg.CHANNELS:
            np.testing.assert_allclose(together[c][i], alone[c][0], rtol=1e-12, atol=1e-12)
    assert not np.allclose(together[dg.CHANNELS[0]][0], together[dg.CHANNELS[0]][1])


def test_cli_exits_2_on_bad_input_and_refuses_to_overwrite(posteriors, tmp_path, assessment):
    runner = CliRunner()
    bad = tmp_path / "bad.yaml"
    bad.write_text("detector: {alpha: 0.1}\n")
    args = ["assess", "faults", "--posterior", str(posteriors["motor"]), "--out", str(tmp_path)]
    result = runner.invoke(app, [*args, "--config", str(bad)])
    assert result.exit_code == 2 and "bad.yaml: unknown key 'detector.alpha'" in result.output
    result = runner.invoke(app, args)  # default campaign has battery faults
    assert result.exit_code == 2 and "needs the battery posterior" in result.output
    both = ["--posterior", str(posteriors["battery"]), "--posterior", str(posteriors["motor"])]
    result = runner.invoke(app, ["assess", "faults", *both, "--out", str(assessment)])
    assert result.exit_code == 2 and "already exists" in result.output


def test_signature_grids_stop_short_of_a_fault_that_empties_the_cell():
    """The isolator's largest capacity fade: 90 % (a 99 % fade drained the cell within the
    horizon and one such solve held its vmapped chunk for half an hour)."""
    campaign = dg.load_campaign(None)
    grids = {s.type: dg.magnitude_grid(s) for s in campaign.faults}
    assert grids["capacity_fade"].max() == pytest.approx(0.9)
    assert grids["switch_open"].max() == pytest.approx(0.2)  # twice the largest, 0.1
    for spec in campaign.faults:
        assert grids[spec.type].max() >= max(spec.magnitudes)
