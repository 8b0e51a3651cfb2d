"""The coupled powertrain on a thrust stand as one generative model (issue 19).

Generative story, top to bottom in :func:`powertrain_model`:

1. Cell ``q_mobile, R_o`` (registry priors); motor ``B, J_rotor, R_s, L_M, k_e`` (log-normal,
   Eq. (4)); propeller ``c_t, c_q``. The motor's and propeller's priors are log-normal about
   the multirotor preset (:func:`~uavuq_bayes.physics.vehicle.multirotor`) with the registry's
   log-space spreads (:func:`prior_about`): the registry's ``B, R_s, L_M, k_e`` are centred on
   the reference motor, a different machine. The ESC's losses (``R_on``, ``t_sw``), the pole
   pairs, the propeller's inertia, diameter and air density, the pack's layout and every other
   cell parameter are fixed (the preset, or the user's parameter file): with the motor's
   ``R_s`` and ``B`` calibrated, the ESC's conduction and switching losses are not separable
   from them on a stand that measures only the bus side.
   ``component`` (:class:`ComponentPrior`): another fit's posterior in place of the registry
   priors of the variables it shares, a multivariate normal on their logs.
2. Every stand test (:class:`StandTest`), from a full rested pack: the quasi-static stand on
   its block grid (:func:`~uavuq_bayes.physics.stand_blocks.simulate_blocks`): the pack
   voltage sags under the motor's draw and the motor's speed follows the sagging bus, both
   ways in one solution.
3. Observations, per block of samples and channel: pack voltage, pack current (plus
   ``current_offset``, the draw the rotor-frame fundamental omits), rotor speed and thrust,
   each the block mean of its samples with Gaussian sensor noise ``sigma / sqrt(n)``
   (``sigma_v``, ``sigma_i``, ``sigma_omega``, ``sigma_thrust``). The block holding a throttle
   change (one sample) is not in the likelihood: where in its period the ESC acted is unknown.

The cell's Eq. (2) process noise is not modelled here (the battery fit's filter has it): its
slow voltage wander reaches the voltage channel as unmodelled error (benchmarks/RESULTS.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist

from uavuq_bayes.datasets import uniform_step
from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.physics import stand_blocks as sb
from uavuq_bayes.probabilistic.sites import sample
from uavuq_bayes.uncertainty.taxonomy import get

CELL = ("q_mobile", "R_o")
MOTOR = ("B", "J_rotor", "R_s", "L_M", "k_e")
PROPELLER = ("c_t", "c_q")
CALIBRATED = CELL + MOTOR + PROPELLER
NOISE = ("sigma_v", "sigma_i", "sigma_omega", "sigma_thrust")
PARAMETER_NAMES = CALIBRATED + ("current_offset",) + NOISE
OBSERVED = ("voltage_v", "current_a", "speed_rad_s", "thrust_n")
SIGMA_OF = dict(zip(OBSERVED, NOISE, strict=True))
BLOCK = 10  # samples per block
_PRESET_NAME = {"J_rotor": "J"}  # the preset's field of a calibrated name


def preset_value(params: pt.PowertrainParams, name: str) -> float:
    """The value of calibrated parameter ``name`` in ``params``."""
    if name in CELL:
        return float(getattr(params.battery, name))
    if name in MOTOR:
        return float(getattr(params.motor, _PRESET_NAME.get(name, name)))
    return float(getattr(params.propeller, name))


def prior_about(name: str, median: float) -> dist.Distribution:
    """Log-normal about ``median`` with the registry's log-space spread of ``name`` (Eq. 4)."""
    return dist.LogNormal(math.log(median), float(get(name).prior().scale))


class ComponentPrior(eqx.Module):
    """A multivariate normal on ``log theta`` of ``names``: another fit's posterior (the
    component's) used as the prior of the variables it shares with this model."""

    names: tuple[str, ...] = eqx.field(static=True)
    loc: jax.Array  # (k,)
    scale_tril: jax.Array  # (k, k)
    source: str = eqx.field(static=True)


class StandTest(eqx.Module):
    """One stand test on its block grid, the observed blocks and their sample counts."""

    design: sb.Blocks
    fitted: jax.Array  # (n_blocks,) bool: in the likelihood
    name: str = eqx.field(static=True)


def stand_tests(
    frames: Sequence, names: Sequence[str], block: int = BLOCK
) -> tuple[list[StandTest], dict[str, jax.Array]]:
    """Blocks and observations (block means, concatenated over the tests in order, per channel)
    of validated stand frames (:func:`uavuq_bayes.datasets.load_powertrain`). Raises
    :class:`~uavuq_bayes.errors.InputError` for time not starting at 0 or not uniform."""
    if not frames:
        raise InputError("no stand tests given")
    tests, observed = [], {k: [] for k in OBSERVED}
    for frame, name in zip(frames, names, strict=True):
        dt = uniform_step(frame["time_s"].to_numpy(dtype=float), name, "the stand at rest")
        design = sb.blocks(frame["throttle"].to_numpy(dtype=float), dt, block)
        fitted = np.ones(design.count.shape, dtype=bool)
        fitted[np.asarray(design.seg_first_block)] = False
        tests.append(StandTest(design, jnp.asarray(fitted), str(name)))
        for k in OBSERVED:
            observed[k].append(sb.block_means(frame[k].to_numpy(dtype=float), design))
    return tests, {k: jnp.asarray(np.concatenate(v)) for k, v in observed.items()}


def _with(base: pt.PowertrainParams, theta: dict) -> pt.PowertrainParams:
    cell = dataclasses.replace(base.battery, q_mobile=theta["q_mobile"], R_o=theta["R_o"])
    motor = dataclasses.replace(base.motor, **{_PRESET_NAME.get(n, n): theta[n] for n in MOTOR})
    prop = dataclasses.replace(base.propeller, c_t=theta["c_t"], c_q=theta["c_q"])
    return dataclasses.replace(base, battery=cell, motor=motor, propeller=prop)


@eqx.filter_jit
def tests_means(params: pt.PowertrainParams, tests: Sequence[StandTest]) -> dict:
    """Block means of every test, each channel concatenated over the tests."""
    outs = [sb.simulate_blocks(params, t.design) for t in tests]
    return {k: jnp.concatenate([o[k] for o in outs]) for k in OBSERVED}


def _parameters(base: pt.PowertrainParams, component: ComponentPrior | None) -> dict:
    theta = {}
    shared = () if component is None else component.names
    if shared:
        z = numpyro.sample(
            "component_prior_log",
            dist.MultivariateNormal(component.loc, scale_tril=component.scale_tril),
        )
        for k, name in enumerate(shared):
            theta[name] = numpyro.deterministic(name, jnp.exp(z[k]))
    for name in CALIBRATED:
        if name in theta:
            continue
        prior = None if name in CELL else prior_about(name, preset_value(base, name))
        theta[name] = sample(name, prior)
    return theta


def powertrain_model(
    tests: Sequence[StandTest],
    base: pt.PowertrainParams,
    component: ComponentPrior | None = None,
    voltage_v=None,
    current_a=None,
    speed_rad_s=None,
    thrust_n=None,
):
    """Priors, the coupled stand, block-mean sensor noise; see the module docstring."""
    theta = _parameters(base, component)
    means = tests_means(_with(base, theta), tests)
    means["current_a"] = means["current_a"] + sample("current_offset")
    fitted = jnp.concatenate([t.fitted for t in tests])
    count = jnp.concatenate([t.design.count for t in tests])
    observed = {"voltage_v": voltage_v, "current_a": current_a, "speed_rad_s": speed_rad_s,
                "thrust_n": thrust_n}  # fmt: skip
    sigmas = {k: sample(SIGMA_OF[k]) for k in OBSERVED}
    with numpyro.plate("block", count.shape[0]), numpyro.handlers.mask(mask=fitted):
        for k in OBSERVED:
            numpyro.sample(k, dist.Normal(means[k], sigmas[k] / jnp.sqrt(count)), obs=observed[k])
