"""Motor calibration model: spin-up tests explained by the rotor-frame powertrain (App. B).

Generative story, top to bottom in :func:`motor_model`:

1. Motor parameters ``B, J, R_s, L_M, k_e`` from their registry priors, log-normal (Eq. 4);
   pole pairs and the propeller's ``C_q`` are known (fixed, not calibrated).
2. For every spin-up test (fixed supply ``V``, duty stepped at ``t = 0`` from rest) the
   ``"dq"`` model of the powertrain (:func:`~uavuq_bayes.physics.motor.dq_derivatives`, the
   ESC's positive-sequence voltage, load ``C_q omega^2``) gives the mean speed and the mean DC
   supply current ``P_in / V`` over every sample period (:func:`spin_up_means`), which is what
   an averaging acquisition records (:mod:`uavuq_bayes.datagen.motor`).
3. Observations ``speed_rad_s`` and ``current_a``: those means plus sensor noise.

One likelihood covers all tests of one motor; samples outside ``tests.fit`` (the held-out
ones) are masked out of it. The same function is the prior predictive (no observations), the
NUTS target and the posterior predictive.

**Numerics of the dq trajectory.** The electrical time constant ``L_M / R_s`` is about 1 ms and
the rotor settles within some 20-60 ms (full duty on 4S the slowest), after which the
rotor-frame model sits at its equilibrium for the rest of the test. The trajectory is integrated in two parts: classical
RK4 at steps of at most :data:`RK4_MAX_STEP_S` over the first :data:`TRANSIENT_S`, then the
exact flow of the model linearised about its equilibrium (found by Newton from the state at
:data:`TRANSIENT_S`), whose window means are a matrix recursion. The linearisation error is
second order in the distance from the equilibrium (tests/probabilistic/test_motor_model.py
bounds the whole scheme against diffrax). The derivatives of the RK4 part are forward
sensitivities carried with the state, not reverse mode through the scan: with five
parameters that is faster and compiles faster.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import numpyro
import numpyro.distributions as dist
from jax.custom_derivatives import SymbolicZero

from uavuq_bayes.datasets import uniform_step
from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import motor as mot
from uavuq_bayes.physics import powertrain as pt
from uavuq_bayes.physics import propeller as prop
from uavuq_bayes.physics.integrators import rk4_step
from uavuq_bayes.probabilistic.sites import sample

if TYPE_CHECKING:
    import pandas as pd

PARAMETER_NAMES = ("B", "J", "R_s", "L_M", "k_e")
TRANSIENT_S = 0.06  # s, integrated by RK4; the linearised flow about the equilibrium after it
RK4_MAX_STEP_S = 1.6e-4  # s, longest RK4 step (7 per 1 ms sample period)
NEWTON_ITERATIONS = 4  # from the state at TRANSIENT_S, already close to the equilibrium
_SPEED, _ANGLE, _CHARGE = 2, 3, 4  # y = [i_q, i_d, omega_m, theta_e, Q]


class _Grid(NamedTuple):
    """What a trajectory needs besides parameters and inputs (static under jit)."""

    n_transient: int  # sample periods integrated by RK4
    n_sub: int  # RK4 steps per sample period
    n_tail: int  # sample periods on the linearised flow
    sample_period: float  # s
    pole_pairs: int
    propeller: prop.PropellerParams


def _phase_voltage(duty, voltage) -> jax.Array:
    """``(v_q, v_d)`` (V): the ESC's positive-sequence phase voltage, rotor commutation."""
    params = pt.PowertrainParams()
    return pt.applied_voltage(params, 0.0, pt.initial_state(params), duty, voltage, "dq")


def _motor(theta, pole_pairs: int) -> mot.MotorParams:
    return mot.MotorParams(*(theta[i] for i in range(len(PARAMETER_NAMES))), pole_pairs=pole_pairs)


def _rates(theta, duty, voltage, grid: _Grid):
    """``f(y)``, ``y = [i_q, i_d, omega_m, theta_e, Q]``: dq motor, propeller, charge drawn."""
    motor = _motor(theta, grid.pole_pairs)
    u = _phase_voltage(duty, voltage)

    def f(y):
        x = y[:4]
        t_load = prop.load_torque(grid.propeller, x[mot.OMEGA_M])
        dx = mot.dq_derivatives(motor, x, u[0], u[1], t_load)
        return jnp.concatenate([dx, (mot.dq_input_power(x, u[0], u[1]) / voltage)[None]])

    return f


def _transient_plain(theta, duty, voltage, grid: _Grid) -> jax.Array:
    """States ``y`` at the ends of the first ``n_transient`` sample periods, by RK4."""
    f = _rates(theta, duty, voltage, grid)
    h = grid.sample_period / grid.n_sub

    def rk4(y, _):
        return rk4_step(f, y, h), None

    def period(y, _):
        # Not unrolled: unrolling the n_sub steps makes the fit's gradient slower both to
        # compile and to run (benchmarks/HISTORY.md, "Fit").
        y = jax.lax.scan(rk4, y, None, length=grid.n_sub)[0]
        return y, y

    y0 = jnp.zeros(5, dtype=jnp.result_type(theta, float))
    return jax.lax.scan(period, y0, None, length=grid.n_transient)[1]


@functools.partial(jax.custom_jvp, nondiff_argnums=(3,))
def _transient(theta, duty, voltage, grid: _Grid) -> jax.Array:
    return _transient_plain(theta, duty, voltage, grid)


@functools.partial(_transient.defjvp, symbolic_zeros=True)
def _transient_jvp(grid, primals, tangents):
    # The Jacobian in the five parameter directions at once (a vmap of JVPs); its product with
    # the tangent is linear in it, so reverse mode transposes that product, not the scan.
    theta, duty, voltage = primals
    d_theta, d_duty, d_voltage = tangents
    basis = jnp.eye(theta.shape[0], dtype=theta.dtype)
    ys, jac = jax.vmap(
        lambda v: jax.jvp(lambda th: _transient_plain(th, duty, voltage, grid), (theta,), (v,)),
        out_axes=(None, -1),
    )(basis)
    tangent = jnp.zeros_like(ys) if isinstance(d_theta, SymbolicZero) else jac @ d_theta
    if not (isinstance(d_duty, SymbolicZero) and isinstance(d_voltage, SymbolicZero)):
        # Inputs are data in a calibration; their tangents take the plain route.
        d_duty = jnp.zeros_like(duty) if isinstance(d_duty, SymbolicZero) else d_duty
        d_voltage = jnp.zeros_like(voltage) if isinstance(d_voltage, SymbolicZero) else d_voltage
        tangent = (
            tangent
            + jax.jvp(
                lambda d, v: _transient_plain(theta, d, v, grid),
                (duty, voltage),
                (d_duty, d_voltage),
            )[1]
        )
    return ys, tangent


def _tail_means(theta, duty, voltage, grid: _Grid, y_end: jax.Array):
    """Window means ``(speed, current)`` of the ``n_tail`` periods after the transient.

    On the model linearised about its equilibrium ``x*`` (``x = [i_q, i_d, omega_m]``), the
    deviation after ``k`` periods is ``Phi^k d0`` with ``Phi = expm(A dt)``, and its mean over
    the next period ``A^-1 (Phi - I) / dt`` times it; speed and supply current are linear in
    ``x`` (``P_in = 3/2 (v_q i_q + v_d i_d)`` at a fixed voltage).
    """
    f = _rates(theta, duty, voltage, grid)

    def f3(x):
        return f(jnp.concatenate([x, jnp.zeros(2, dtype=x.dtype)]))[:3]

    x = y_end[:3]
    for _ in range(NEWTON_ITERATIONS):
        x = x - jnp.linalg.solve(jax.jacfwd(f3)(x), f3(x))
    A = jax.jacfwd(f3)(x)
    dt = grid.sample_period
    phi = jax.scipy.linalg.expm(A * dt)
    window = jnp.linalg.solve(A, phi - jnp.eye(3, dtype=A.dtype)) / dt

    def step(d, _):
        return phi @ d, window @ d

    means = x + jax.lax.scan(step, y_end[:3] - x, None, length=grid.n_tail)[1]
    u = _phase_voltage(duty, voltage)
    current_row = 1.5 * jnp.stack([u[0], u[1], jnp.zeros_like(u[0])]) / voltage
    return means[:, _SPEED], means @ current_row


def spin_up_means(
    motor: mot.MotorParams,
    duty,
    supply_voltage,
    *,
    n_samples: int,
    sample_period: float,
    propeller: prop.PropellerParams | None = None,
) -> tuple[jax.Array, jax.Array]:
    """Mean speed (rad/s) and DC supply current (A) of the dq model over each sample period.

    The motor is at rest at ``t = 0`` and ``duty`` applies from then on, at a fixed supply
    ``supply_voltage`` (V). Element ``k`` (``0 <= k < n_samples``) is the mean over
    ``((k - 1) dt, k dt]``; element 0 is the rest state (zeros). Traceable in ``motor``'s
    fields, ``duty`` and ``supply_voltage`` (jit, vmap, grad).
    """
    propeller = prop.PropellerParams() if propeller is None else propeller
    # ceil, tolerant of a sample period given as 0.001 that is not exactly representable
    n_sub = max(1, math.ceil(sample_period / RK4_MAX_STEP_S - 1e-9))
    n_transient = min(n_samples - 1, math.ceil(TRANSIENT_S / sample_period - 1e-9))
    grid = _Grid(
        n_transient, n_sub, n_samples - 1 - n_transient, float(sample_period),
        motor.pole_pairs, propeller,
    )  # fmt: skip
    theta = jnp.stack([jnp.asarray(getattr(motor, n), dtype=float) for n in PARAMETER_NAMES])
    duty = jnp.asarray(duty, dtype=float)
    voltage = jnp.asarray(supply_voltage, dtype=float)
    ys = _transient(theta, duty, voltage, grid)
    zero = jnp.zeros((1,), dtype=ys.dtype)
    speed = jnp.diff(ys[:, _ANGLE], prepend=0.0) / (motor.pole_pairs * sample_period)
    current = jnp.diff(ys[:, _CHARGE], prepend=0.0) / sample_period
    parts_speed, parts_current = [zero, speed], [zero, current]
    if grid.n_tail > 0:
        tail_speed, tail_current = _tail_means(theta, duty, voltage, grid, ys[-1])
        parts_speed.append(tail_speed)
        parts_current.append(tail_current)
    return jnp.concatenate(parts_speed), jnp.concatenate(parts_current)


HOLDOUT_EVERY = 5  # samples k with k % 5 == 4 are held out of the likelihood
SETTLE_REVOLUTIONS = 2.0  # electrical revolutions before a sample enters the likelihood
MAX_VOLTAGE_SPREAD = 0.01  # relative: the model takes one fixed supply voltage per test
OBSERVED = ("speed_rad_s", "current_a")


class SpinUpTests(eqx.Module):
    """The design of one motor's spin-up tests: inputs, sample period, which samples count.

    Sample ``k`` of a test is the mean over ``((k - 1) dt, k dt]`` after a duty step at
    ``t = 0`` from rest. Tests are padded to a common length: ``valid`` marks the real
    samples, ``speed_fit``/``current_fit`` those in the likelihood (``current_fit`` is
    ``None`` when no test measured the current).
    """

    duty: jax.Array  # (test,) -
    supply_voltage: jax.Array  # (test,) V
    valid: jax.Array  # (test, sample) bool
    settled: jax.Array  # (test, sample) bool: after the first SETTLE_REVOLUTIONS
    speed_fit: jax.Array  # (test, sample) bool
    current_fit: jax.Array | None  # (test, sample) bool
    sample_period: float = eqx.field(static=True)  # s
    names: tuple[str, ...] = eqx.field(static=True)

    @property
    def n_samples(self) -> int:
        return self.valid.shape[1]

    @property
    def times(self) -> np.ndarray:
        return np.arange(self.n_samples) * self.sample_period

    @property
    def held_out(self) -> jax.Array:
        """Samples in the model's domain (settled) that the likelihood does not see."""
        return self.valid & self.settled & ~self.speed_fit


def spin_up_tests(
    frames: Sequence[pd.DataFrame],
    names: Sequence[str],
    holdout_every: int = HOLDOUT_EVERY,
    pole_pairs: int = mot.MotorParams.pole_pairs,
    settle_revolutions: float = SETTLE_REVOLUTIONS,
) -> tuple[SpinUpTests, dict[str, jax.Array | None]]:
    """Design and observations ``{"speed_rad_s": ..., "current_a": ...}`` (``(test,
    sample)``, zero-padded; ``current_a`` ``None`` if never measured) from validated frames
    (:func:`uavuq_bayes.datasets.load_motor`), one per spin-up test; ``names`` label errors.

    Every ``holdout_every``-th sample (0: none) is left out of the likelihood. Raises
    :class:`~uavuq_bayes.errors.InputError` for a test the model cannot represent: time not
    starting at 0 or not uniform, sample periods that differ between tests, a duty that
    changes within a test, a supply voltage that varies by more than 1 %.
    """
    if not frames:
        raise InputError("no spin-up tests given")
    period = None
    rows = []
    for frame, name in zip(frames, names, strict=True):
        t = frame["time_s"].to_numpy(dtype=float)
        if len(t) < 2:
            raise InputError(f"{name}: a spin-up test needs at least two samples")
        dt = uniform_step(t, name, "the duty step")
        if period is None:
            period = dt
        elif abs(dt - period) > 1e-6 * period:
            raise InputError(f"{name}: sample period {dt:g} s differs from {period:g} s")
        duty = frame["duty"].to_numpy(dtype=float)
        changed = np.flatnonzero(duty != duty[0])
        if changed.size:
            raise InputError(f"{name}: row {changed[0] + 1}: duty changes within a spin-up test")
        if not duty[0] > 0.0:
            raise InputError(f"{name}: duty must be positive for a spin-up, got {duty[0]:g}")
        volts = frame["supply_voltage_v"].to_numpy(dtype=float)
        v = float(volts.mean())
        if not v > 0.0 or np.ptp(volts) > MAX_VOLTAGE_SPREAD * v:
            raise InputError(
                f"{name}: supply_voltage_v must be positive and constant within "
                f"{MAX_VOLTAGE_SPREAD:.0%} (the model takes one fixed supply per test)"
            )
        current = frame["current_a"].to_numpy(dtype=float) if "current_a" in frame else None
        rows.append((duty[0], v, frame["speed_rad_s"].to_numpy(dtype=float), current))
    n = max(len(r[2]) for r in rows)
    valid = np.zeros((len(rows), n), dtype=bool)
    measured = np.zeros((len(rows), n), dtype=bool)
    speed, current = np.zeros((len(rows), n)), np.zeros((len(rows), n))
    for j, (_, _, w, i) in enumerate(rows):
        valid[j, : len(w)] = True
        speed[j, : len(w)] = w
        if i is not None:
            current[j, : len(i)] = i
            measured[j, : len(i)] = True
    held_out = np.zeros(n, dtype=bool)
    if holdout_every:
        held_out[holdout_every - 1 :: holdout_every] = True
    # Electrical revolutions turned by the end of each sample, from the measured speed.
    revolutions = np.cumsum(speed, axis=1) * period * pole_pairs / (2.0 * np.pi)
    settled = revolutions >= settle_revolutions
    fit = valid & ~held_out & settled
    tests = SpinUpTests(
        duty=jnp.asarray([r[0] for r in rows]),
        supply_voltage=jnp.asarray([r[1] for r in rows]),
        valid=jnp.asarray(valid),
        settled=jnp.asarray(settled),
        speed_fit=jnp.asarray(fit),
        current_fit=jnp.asarray(fit & measured) if measured.any() else None,
        sample_period=period,
        names=tuple(str(name) for name in names),
    )
    observed = {
        "speed_rad_s": jnp.asarray(speed),
        "current_a": jnp.asarray(current) if measured.any() else None,
    }
    return tests, observed


# Compiled as a unit (inlined under an outer jit): numpyro runs the model eagerly to find
# its sites and starting point, which op by op would compile hundreds of one-op kernels.
@eqx.filter_jit
def tests_means(motor: mot.MotorParams, tests: SpinUpTests, propeller=None):
    """:func:`spin_up_means` of every test: ``(speed, current)``, each ``(test, sample)``."""
    return jax.vmap(
        lambda d, v: spin_up_means(
            motor, d, v, n_samples=tests.n_samples, sample_period=tests.sample_period,
            propeller=propeller,
        )
    )(tests.duty, tests.supply_voltage)  # fmt: skip


def motor_model(
    tests: SpinUpTests,
    propeller: prop.PropellerParams | None = None,
    pole_pairs: int = mot.MotorParams.pole_pairs,
    speed_rad_s=None,
    current_a=None,
):
    """Spin-up tests of one motor: priors (Eq. 4), dq powertrain, discrepancy, sensor noise."""
    motor = mot.MotorParams(
        **{name: sample(name) for name in PARAMETER_NAMES}, pole_pairs=pole_pairs
    )
    speed, current = tests_means(motor, tests, propeller)
    sigma_omega = sample("sigma_omega")
    with numpyro.plate("test", len(tests.names), dim=-2):
        with numpyro.plate("time", tests.n_samples, dim=-1):
            with numpyro.handlers.mask(mask=tests.speed_fit):
                numpyro.sample("speed_rad_s", dist.Normal(speed, sigma_omega), obs=speed_rad_s)
    if tests.current_fit is None:
        return
    current_offset = sample("current_offset")
    sigma_current = sample("sigma_current")
    with numpyro.plate("test", len(tests.names), dim=-2):
        with numpyro.plate("time", tests.n_samples, dim=-1):
            with numpyro.handlers.mask(mask=tests.current_fit):
                numpyro.sample(
                    "current_a", dist.Normal(current + current_offset, sigma_current), obs=current_a
                )


def motor_params_from_posterior(
    idata, pole_pairs: int = mot.MotorParams.pole_pairs
) -> mot.MotorParams:
    """Posterior draws as one batched :class:`MotorParams` (each field ``(chain x draw,)``).

    ``jax.vmap`` over it (every field on axis 0) to run the physics per draw, e.g.
    :func:`spin_up_means` or :func:`~uavuq_bayes.physics.powertrain.simulate_powertrain`
    with ``PowertrainParams(motor=...)``.
    """
    draws = {k: jnp.asarray(idata.posterior[k].values.reshape(-1)) for k in PARAMETER_NAMES}
    return mot.MotorParams(**draws, pole_pairs=pole_pairs)
