"""The classification of Figures 1-2 and the registry every model reads its priors from."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavuq_bayes.physics.battery import BatteryParams
from uavuq_bayes.physics.motor import MotorParams
from uavuq_bayes.uncertainty import taxonomy
from uavuq_bayes.uncertainty.taxonomy import REGISTRY, Category, Space

# The registry contract (what the probabilistic models and reports code against).
CONTRACT = {
    "q_mobile": Category.MODEL_PARAMETER,
    "R_o": Category.MODEL_PARAMETER,
    "sigma_v": Category.MEASURE_EQUIPMENT,
    "sigma_i": Category.MEASURE_EQUIPMENT,
    "sigma_q_sp": Category.MODEL_ABSTRACTION,
    "sigma_q_bp": Category.MODEL_ABSTRACTION,
    "soc_0": Category.INPUT_INITIAL_CONDITION,
    "B": Category.MODEL_PARAMETER,
    "J": Category.MODEL_PARAMETER,
    "R_s": Category.MODEL_PARAMETER,
    "L_M": Category.MODEL_PARAMETER,
    "k_e": Category.MODEL_PARAMETER,
    "sigma_omega": Category.MEASURE_EQUIPMENT,
    "sigma_current": Category.MEASURE_EQUIPMENT,
    "f": Category.MODEL_PARAMETER,
    "lambda_switch": Category.MODEL_PARAMETER,
    "C_q_multiplier": Category.INPUT_EXTERNAL,
    "load_multiplier": Category.INPUT_OPERATIONAL,
    "solver_error": Category.METHOD_NUMERICAL,
}


def test_figure1_has_four_branches_of_the_papers_leaves():
    assert tuple(taxonomy.TAXONOMY) == ("model", "method", "measure", "input")
    assert [len(v) for v in taxonomy.TAXONOMY.values()] == [2, 2, 3, 3]
    assert Category.INPUT_INITIAL_CONDITION.macro == "input"
    assert Category.METHOD_NUMERICAL.macro == "method"
    assert all(c.value.startswith(c.macro + "_") for c in Category)


def test_each_category_is_introduced_in_its_figure2_space():
    assert Category.MEASURE_EQUIPMENT.space is Space.MEASURE
    assert Category.INPUT_EXTERNAL.space is Space.INPUT
    assert Category.MODEL_ABSTRACTION.space is Space.REPRESENTATION
    assert Category.METHOD_ALGORITHM.space is Space.COMPUTING
    assert {c.space for c in Category} == set(Space)


@pytest.mark.parametrize("name, category", CONTRACT.items())
def test_registry_declares_the_contracted_quantity_with_its_category(name, category):
    q = taxonomy.get(name)
    assert q.name == name and q.category is category
    assert q.component in taxonomy.COMPONENTS and q.unit and q.enters and q.description


def test_unknown_name_raises_key_error_naming_it_and_the_known_ones():
    with pytest.raises(KeyError, match="'R_x' is not a registered.*q_mobile"):
        taxonomy.get("R_x")


@pytest.mark.parametrize("name", list(REGISTRY))
def test_every_prior_samples_finite_values_of_positive_density(name):
    prior = taxonomy.get(name).prior()
    x = prior.sample(jax.random.key(0), (200,))
    assert np.all(np.isfinite(np.asarray(x)))
    assert np.all(np.isfinite(np.asarray(prior.log_prob(x))))


@pytest.mark.parametrize(
    "name", [n for n, q in REGISTRY.items() if q.unit not in ("-",) and n != "solver_error"]
)
def test_priors_of_physical_magnitudes_never_sample_zero_or_negative_values(name):
    x = taxonomy.get(name).prior().sample(jax.random.key(1), (5000,))
    assert float(jnp.min(x)) > 0.0


def test_prior_medians_are_the_physics_defaults_not_restated_numbers():
    battery, motor = BatteryParams(), MotorParams()
    for name, value in [("q_mobile", battery.q_mobile), ("R_o", battery.R_o), ("B", motor.B),
                        ("J", motor.J), ("R_s", motor.R_s), ("L_M", motor.L_M), ("k_e", motor.k_e)]:  # fmt: skip
        assert math.exp(float(taxonomy.get(name).prior().loc)) == pytest.approx(value, rel=1e-12)


def test_eq3_eta_prior_has_unit_mean_factor():
    eta = taxonomy.get("eta_f").prior()
    sigma = float(eta.scale)
    assert float(eta.loc) == pytest.approx(-0.5 * sigma**2)  # E[exp(eta)] = 1


def test_table_lists_every_quantity_grouped_by_branch_and_names_the_empty_leaves():
    text = taxonomy.table()
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= taxonomy.TABLE_WIDTH
    names = [line.split()[0] for line in lines[2:] if line and not line.startswith(" ")
             and not line.endswith(" space)") and not line.startswith("not represented")]  # fmt: skip
    assert sorted(names) == sorted(REGISTRY)
    macros = [taxonomy.get(n).category.macro for n in names]
    assert macros == sorted(macros, key=taxonomy.MACROS.index)  # model, method, measure, input
    assert "LogNormal(median=7600, sigma_ln=0.05)" in text
    assert "not represented: method_algorithm" in text


def test_select_filters_by_component_and_category():
    motor = taxonomy.select(component="motor")
    assert [q.name for q in motor] == ["B", "J", "R_s", "L_M", "k_e", "J_rotor"]
    sensors = taxonomy.select(category=Category.MEASURE_EQUIPMENT)
    assert {q.name for q in sensors} == {
        "sigma_v",
        "sigma_i",
        "sigma_omega",
        "sigma_thrust",
        "sigma_current",
    }
