"""The joint powertrain model's log density on a short slice of the shipped steps file: finite,
and its derivative (forward mode through the block scan, the spin-ups and the steady-speed
solve's implicit-function rule) agrees with central finite differences along a direction."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pandas as pd
from numpyro.infer.util import log_density

from uavuq_bayes.inference import problems
from uavuq_bayes.probabilistic import powertrain as ppt

DATA = Path(__file__).resolve().parents[2] / "data"


def test_powertrain_log_density_derivative_matches_finite_differences(tmp_path):
    part = tmp_path / "steps_slice.csv"
    pd.read_csv(DATA / "powertrain_stand_steps.csv").head(451).to_csv(part, index=False)
    spec = problems.powertrain([part], DATA / "battery_params.yaml")
    base = spec.data["base"]
    names = ppt.CALIBRATED + ppt.NOISE
    centre = {n: ppt.preset_value(base, n) for n in ppt.CALIBRATED}
    centre |= {"sigma_v": 0.01, "sigma_i": 0.02, "sigma_omega": 0.5, "sigma_thrust": 0.02}

    def density(z):
        values = {n: centre[n] * jnp.exp(z[k]) for k, n in enumerate(names)}
        values["current_offset"] = 0.1
        kwargs = {**spec.data, **spec.observed}
        return log_density(spec.model, (), kwargs, values)[0]

    z0 = jnp.zeros(len(names))
    direction = jnp.asarray(np.random.default_rng(0).normal(size=len(names)))
    # One compiled program: the finite differences from the same jvp's primal values.
    along = jax.jit(lambda z: jax.jvp(density, (z,), (direction,)))
    value, slope = along(z0)
    assert np.isfinite(float(value))
    eps = 1e-5
    finite = (float(along(z0 + eps * direction)[0]) - float(along(z0 - eps * direction)[0])) / (
        2 * eps
    )
    assert abs(float(slope) - finite) <= 1e-4 * max(1.0, abs(finite)), (float(slope), finite)
