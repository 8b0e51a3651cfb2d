"""The battery model's NUTS coordinates through numpyro's ``handlers.reparam``: the same
density and the same parameter values as coordinate sites written out by hand."""

import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist
import pytest
from numpyro import handlers
from numpyro.infer.util import log_density

from uavuq_bayes.probabilistic import battery as pb
from uavuq_bayes.uncertainty.taxonomy import get


def written_out(name):
    """A coordinate site and its parameter as sample + deterministic, no reparam handler."""
    z = numpyro.sample(f"{name}_z", dist.TransformedDistribution(get(name).prior(),
                                                                 pb._to_coordinate(name)))  # fmt: skip
    if name in pb.SOFTPLUS_SCALES:
        value = pb.SOFTPLUS_SCALES[name] * jax.nn.softplus(z)
    else:
        value = pb._centre(get(name).prior()) * jnp.exp(pb.LOG_SCALES[name] * z)
    return numpyro.deterministic(name, value)


def reparameterised():
    return [pb._parameter(n) for n in pb.PARAMETER_NAMES]


def by_hand():
    return [written_out(n) for n in pb.PARAMETER_NAMES]


def test_reparam_coordinates_give_the_written_out_density_and_values():
    rng = np.random.default_rng(0)
    for _ in range(20):
        z = {f"{n}_z": jnp.asarray(rng.normal(0.0, 3.0)) for n in pb.PARAMETER_NAMES}
        lp_new, trace_new = log_density(reparameterised, (), {}, z)
        lp_old, trace_old = log_density(by_hand, (), {}, z)
        assert float(lp_new) == pytest.approx(float(lp_old), rel=1e-12, abs=1e-9)
        for n in pb.PARAMETER_NAMES:
            assert trace_new[n]["type"] == "deterministic"
            assert float(trace_new[n]["value"]) == pytest.approx(
                float(trace_old[n]["value"]), rel=1e-12
            )


def test_coordinate_sites_carry_the_parameters_uncertainty_category():
    trace = handlers.trace(handlers.seed(reparameterised, 0)).get_trace()
    assert trace["q_mobile_z"]["infer"]["uncertainty"] == "model_parameter"
    assert trace["sigma_v_z"]["infer"]["uncertainty"] == "measure_equipment"
    assert [n for n, s in trace.items() if s["type"] == "sample"] == [
        f"{n}_z" for n in pb.PARAMETER_NAMES
    ]
