"""Future-load input model: per-phase log-normal multipliers, AR(1) across phases, conditioning."""

import jax
import numpy as np
import pytest

from uavuq_bayes import inputs
from uavuq_bayes.errors import InputError
from uavuq_bayes.load_models import mission_load, observed_multipliers, read_mission
from uavuq_bayes.uncertainty import taxonomy

MISSION = "data/mission_survey.csv"


@pytest.fixture(scope="module")
def mission():
    return read_mission(MISSION)


def test_shipped_mission_reads_with_named_phases(mission):
    assert mission.phases[0] == "arm" and mission.phases[-1] == "hold"
    assert mission.plan.kind == "power"
    assert mission.end_time == pytest.approx(2225.0)
    assert mission.category is taxonomy.Category.INPUT_OPERATIONAL


def test_multipliers_have_the_registry_marginal_and_ar1_correlation(mission):
    m = np.asarray(mission.sample_multipliers(jax.random.key(0), 20_000))
    z = np.log(m)
    prior = taxonomy.get("load_multiplier").prior()
    # Every phase has the registry's log-normal marginal (standard errors 0.0007 and 0.0005).
    np.testing.assert_allclose(z.mean(axis=0), float(prior.loc), atol=0.004)
    np.testing.assert_allclose(z.std(axis=0), float(prior.scale), rtol=0.03)
    # Consecutive phases correlate with rho, phases two apart with rho^2.
    lag1 = np.mean([np.corrcoef(z[:, k], z[:, k + 1])[0, 1] for k in range(z.shape[1] - 1)])
    lag2 = np.mean([np.corrcoef(z[:, k], z[:, k + 2])[0, 1] for k in range(z.shape[1] - 2)])
    assert lag1 == pytest.approx(mission.rho, abs=0.01)
    assert lag2 == pytest.approx(mission.rho**2, abs=0.01)


def test_known_phases_are_kept_and_the_next_ones_continue_the_ar1(mission):
    known = np.full(mission.n_phases, np.nan)
    known[:3] = [1.0, 1.2, 1.3]
    m = np.asarray(mission.sample_multipliers(jax.random.key(1), 20_000, known))
    np.testing.assert_allclose(m[:, :3], np.broadcast_to(known[:3], (20_000, 3)), rtol=1e-12)
    z_last = np.log(1.3) / mission.scale
    z_next = np.log(m[:, 3]) / mission.scale
    assert z_next.mean() == pytest.approx(mission.rho * z_last, abs=0.03)
    assert z_next.std() == pytest.approx(np.sqrt(1 - mission.rho**2), rel=0.03)
    # Zero innovations: the typical path, decaying from the last known phase towards the plan.
    typical = np.asarray(mission.multipliers(np.zeros((1, mission.n_phases)), known))[0]
    np.testing.assert_allclose(
        np.log(typical[3:6]) / mission.scale, z_last * mission.rho ** np.arange(1, 4)
    )


def test_zero_scale_freezes_the_plan():
    plan = inputs.piecewise([0.0, 10.0], [5.0, 8.0], "power")
    m = np.asarray(mission_load(plan, scale=0.0).sample_multipliers(jax.random.key(2), 5))
    np.testing.assert_array_equal(m, np.ones((5, 2)))


def test_observed_multipliers_measure_the_phases_flown(mission):
    true = np.asarray(mission.sample_multipliers(jax.random.key(3), 1))[0]
    t = np.arange(0.0, 700.0)
    v = 3.7 + 0.1 * np.sin(t / 50.0)
    # Sample k logs the current of the second before it: the power of then over the mean voltage.
    power = np.asarray(mission.realise(true).value_at(t - 1.0))
    current = power / np.concatenate([[v[0]], 0.5 * (v[1:] + v[:-1])])
    got = observed_multipliers(mission, t, current, v, t_pred=650.0)
    flown = np.asarray(mission.plan.times) < 650.0
    np.testing.assert_allclose(got[flown], true[flown], rtol=1e-12)
    assert np.isnan(got[~flown]).all()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("time_s,power_w\n0,5\n", "at least two rows"),
        ("time_s,power_w\n5,5\n10,6\n", "row 1: the mission must start at time_s = 0"),
        ("time_s,power_w,phase\n0,5,climb\n10,6,\n", "row 2: empty phase name"),
        ("time_s,power_w\n0,5\n10,-6\n", "row 2: power -6 is negative; loads must be non-negative"),
    ],
)
def test_bad_missions_name_the_file_and_row(tmp_path, content, message):
    path = tmp_path / "mission.csv"
    path.write_text(content)
    with pytest.raises(InputError, match=message):
        read_mission(path)
