"""The stand's block solution (physics/stand_blocks.py) against the quasi-static stand stepped
sample by sample at fine RK4 steps (physics/quasistatic.py, an independent solution of the
same equations): block means of pack voltage, current, speed and thrust agree within a
block mean's sensor noise, at 100 Hz through throttle steps and at 1 Hz over a long draw; on
the long draw, the sweeps of the block currents have settled and the derivative is the fixed
point's."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from uavuq_bayes.physics import battery as bat
from uavuq_bayes.physics import quasistatic as qs
from uavuq_bayes.physics import stand_blocks as sb
from uavuq_bayes.physics.vehicle import multirotor

PARAMS = multirotor().powertrain
CHANNELS = ("voltage_v", "current_a", "speed_rad_s", "thrust_n")


def _schedule(period: float, runs) -> np.ndarray:
    """Row 0 at rest, then ``(seconds, throttle)`` runs."""
    parts = [np.zeros(1)] + [np.full(round(s / period), u) for s, u in runs]
    return np.concatenate(parts)


CASES = {
    # 100 Hz, 1.5 s runs: every block inside a spin-up window or just after it.
    "steps_100hz": (0.01, 10, [(1.5, 0.4), (1.5, 0.9), (1.5, 0.6), (1.5, 1.0), (1.5, 0.3)]),
    # 1 Hz, a repeated cycle for 20 min: the pack sags by about a volt.
    "draw_1hz": (1.0, 50, [(60.0, 0.9), (30.0, 0.7), (15.0, 1.0), (45.0, 0.8)] * 8),
}
# A block mean's sensor noise at the shipped data's noise (sigma 0.01 V, 0.02 A, 0.5 rad/s,
# 0.02 N over 10 samples), as rms: 3.2 mV, 6.3 mA, 0.16 rad/s, 6.3 mN. What the solution
# reaches is in benchmarks/RESULTS.md (its largest errors follow the throttle changes).
RMS_BOUND = {"voltage_v": 3.2e-3, "current_a": 6.3e-3, "speed_rad_s": 0.16, "thrust_n": 6.3e-3}


# One compiled solution for every call on a schedule: the parameters are traced arguments.
simulate = eqx.filter_jit(sb.simulate_blocks)


def _design(name: str) -> tuple[np.ndarray, sb.Blocks]:
    period, _, runs = CASES[name]
    throttle = _schedule(period, runs)
    return throttle, sb.blocks(throttle, period, 10)


@pytest.fixture(scope="module", params=list(CASES))
def case(request):
    period, n_sub, _ = CASES[request.param]
    throttle, d = _design(request.param)
    fine = jax.jit(qs.simulate_stand, static_argnums=(2, 3))(PARAMS, throttle, period, n_sub)
    truth = {k: sb.block_means(np.asarray(fine[k]), d) for k in CHANNELS}
    fitted = np.ones(d.count.shape, bool)
    fitted[np.asarray(d.seg_first_block)] = False
    return request.param, d, truth, fitted


def test_block_means_match_the_fine_quasi_static_stand(case):
    name, d, truth, fitted = case
    got = simulate(PARAMS, d)
    for k in CHANNELS:
        err = (np.asarray(got[k]) - truth[k])[fitted]
        rms = float(np.sqrt(np.mean(err**2)))
        assert rms <= RMS_BOUND[k], (name, k, rms)


# The settling and the derivative on the long draw, whose sweeps contract the slowest.
SETTLING = "draw_1hz"


def test_one_more_sweep_leaves_the_settled_currents_unchanged():
    _, d = _design(SETTLING)
    x0 = bat.initial_state(PARAMS.battery)

    @jax.jit
    def residual(params):
        c, s = sb.train(params), sb._steps(params, d)
        n = d.count.shape[0]
        zero = jnp.zeros(n)
        guess = jnp.broadcast_to(x0[:, None], (x0.shape[0], n))
        start = sb._steady(c, sb._pack_voltage(params, x0) + zero, d.throttle)[1]
        i = sb._solve(params, c, s, d, x0, zero, start, guess)
        after = sb._sweep(params, c, s, d, x0, zero, i.current, i.guess).current
        return jnp.max(jnp.abs(after - i.current)), jnp.max(jnp.abs(i.current - start))

    settled, moved = residual(PARAMS)
    assert float(moved) > 1e-3  # the sweeps did something: the pack sags under the draw
    assert float(settled) <= 1e-8


def test_derivative_of_the_block_means_matches_finite_differences():
    _, d = _design(SETTLING)

    def scaled(scale):
        cell = PARAMS.battery
        params = eqx.tree_at(lambda p: p.battery, PARAMS, eqx.tree_at(
            lambda b: b.R_o, cell, cell.R_o * scale))  # fmt: skip
        return eqx.tree_at(lambda p: p.motor.R_s, params, params.motor.R_s * scale)

    def mean_voltage(scale, solve):
        out = solve(scaled(scale), d)
        return jnp.mean(out["voltage_v"]) + jnp.mean(out["current_a"])

    slope = float(jax.jit(jax.grad(lambda x: mean_voltage(x, sb.simulate_blocks)))(1.0))
    eps = 1e-5
    high, low = (float(mean_voltage(1.0 + e, simulate)) for e in (eps, -eps))
    finite = (high - low) / (2.0 * eps)
    assert abs(slope - finite) <= 1e-4 * abs(finite), (SETTLING, slope, finite)
