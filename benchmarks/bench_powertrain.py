"""Powertrain (ESC + BLDC motor + propeller): uavuq_bayes against progpy, in one run.

Work: (1) one switching-mode spin-up from rest, 12 V supply, duty 0.5, 16 kHz carrier, 0.5 s
at dt = 1 / (20 f_st) = 3.125 us (160 000 steps), by the hand-written ``lax.scan``
(zero-order hold of the exact per-step PWM mean) and by diffrax fixed-step Heun through
``solve`` (square waves sampled at the stages), both against the analytic steady speed; (2)
progpy 1.9's ``Powertrain`` (its six-step ESC and DCMotor, Euler) at its documented dt = 2e-5,
simulated steps per second; (3) 1000 spin-ups of 1 s with motor parameters drawn log-normal
(10 %) around the defaults, saved at 1 kHz, ``jax.vmap`` spread over the cores
(``parallel.shard_rows``): the ``"dq"`` mode (adaptive Tsit5, rtol = atol = 1e-6) and the
``"averaged"`` mode by fixed RK4 steps of 1e-4 s (also on one device), by diffrax's
fixed-step Tsit5 at the same step and adaptively; timed after compilation, each row's speeds
checked against a tight (1e-9) adaptive solve of the averaged model.

    .venv/bin/python benchmarks/bench_powertrain.py
"""

from __future__ import annotations

import dataclasses
import time

from uavuq_bayes import parallel

parallel.use_host_devices()  # before JAX starts: the batches use every core

import diffrax  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from _common import machine, table  # noqa: E402

from uavuq_bayes.physics import powertrain as pt  # noqa: E402
from uavuq_bayes.solve import solve  # noqa: E402

V, DUTY = 12.0, 0.5
T_SWITCHING = 0.5
N_BATCH, T_BATCH = 1000, 1.0
N_AVERAGED = 100  # the slow averaged (abc) rows run the first 100 samples, time scaled x10
N_REFERENCE = 20  # samples solved tightly to measure each row's error
T_SETTLED = 0.05  # s: errors are measured after the first 50 ms of the spin-up
PARAMS = pt.PowertrainParams()
DT = 1.0 / (pt.SWITCHING_STEPS_PER_CARRIER * PARAMS.esc.f_st)


def timed(fn, repeat: int = 3) -> tuple[float, float]:
    """Best wall and best process-CPU time (s) of ``repeat`` calls (compile first).

    The development machine's two cores are shared; CPU time shows the cost when the wall
    clock also counts other people's work (XLA may use both cores: CPU can exceed wall)."""
    walls, cpus = [], []
    for _ in range(repeat):
        wall, cpu = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return min(walls), min(cpus)


def _steady(speed) -> float:
    return float(np.mean(np.asarray(speed)[-100:]))  # last 0.1 s at 1 ms


def switching_scan():
    run = jax.jit(
        lambda: pt.simulate_powertrain(
            PARAMS, DUTY, T_SWITCHING, dt_save=1e-3, mode="switching", supply_voltage=V
        )["speed_rad_s"]
    )
    speed = run().block_until_ready()
    return timed(lambda: run().block_until_ready()), _steady(speed)


def switching_diffrax():
    n_steps = round(T_SWITCHING / DT)
    ts = jnp.arange(round(T_SWITCHING / 1e-3) + 1) * 1e-3

    @jax.jit
    def run():
        sol = solve(
            pt.VectorField("switching"),
            pt.initial_state(PARAMS),
            T_SWITCHING,
            args=(PARAMS, DUTY, V),
            saveat=ts,
            solver="heun",
            fixed_dt=DT,
            max_steps=n_steps + 10,
        )
        return sol.ys[:-1, 2]

    speed = run().block_until_ready()
    return timed(lambda: run().block_until_ready(), repeat=1), _steady(speed)


def progpy_powertrain(n_steps: int = 1000, dt: float = 2e-5):
    from progpy.models import ESC, DCMotor, Powertrain

    model = Powertrain(ESC(), DCMotor())

    def loading(t, x=None):
        return model.InputContainer({"duty": DUTY, "v": V})

    wall, cpu = timed(
        lambda: model.simulate_to(n_steps * dt, loading, dt=dt, save_freq=n_steps * dt), 1
    )
    return wall / n_steps, cpu / n_steps


def motor_samples(n: int) -> dict[str, jax.Array]:
    """The first ``n`` of 1000 log-normal (10 %) draws of B, J, R_s, L_M, k_e (seed 0)."""
    rng = np.random.default_rng(0)
    names = ("B", "J", "R_s", "L_M", "k_e")
    draws = {
        k: getattr(PARAMS.motor, k) * np.exp(0.1 * rng.standard_normal(N_BATCH)) for k in names
    }
    return {k: jnp.asarray(v[:n]) for k, v in draws.items()}


def _with_motor(sample) -> pt.PowertrainParams:
    return dataclasses.replace(PARAMS, motor=dataclasses.replace(PARAMS.motor, **sample))


def spin_up(mode: str, dt: float | None = None, tol: float = 1e-6):
    """One spin-up's speeds at 1 kHz by ``simulate_powertrain`` (``dt``: fixed RK4 steps)."""

    def one(sample):
        return pt.simulate_powertrain(
            _with_motor(sample), DUTY, T_BATCH, dt_save=1e-3, mode=mode, supply_voltage=V,
            dt=dt, rtol=tol, atol=tol,
        )["speed_rad_s"]  # fmt: skip

    return one


def spin_up_diffrax_fixed(sample, dt: float = 1e-4):
    """The same averaged spin-up by diffrax's fixed-step Tsit5 (what ``dt`` ran before)."""
    params = jax.tree_util.tree_map(
        lambda leaf: jnp.asarray(leaf, dtype=jnp.float64), _with_motor(sample)
    )
    ts = jnp.arange(round(T_BATCH / 1e-3) + 1) * 1e-3
    return diffrax.diffeqsolve(
        diffrax.ODETerm(pt.VectorField("averaged")), diffrax.Tsit5(), 0.0, T_BATCH, dt,
        pt.initial_state(params), args=(params, DUTY, V), saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.ConstantStepSize(), max_steps=round(T_BATCH / dt) + 10,
    ).ys[:, pt.mot.OMEGA_M]  # fmt: skip


def batch(one, n: int, sharded: bool = True):
    """``jax.vmap(one)`` over the first ``n`` samples: (wall, CPU) of a call after the first,
    the first call's wall time (compilation included) and the speeds ``(n, 1001)``."""
    samples = motor_samples(n)
    if sharded:
        samples, _ = parallel.shard_rows(samples)
    run = jax.jit(jax.vmap(one))
    start = time.perf_counter()
    speed = run(samples).block_until_ready()
    first = time.perf_counter() - start
    wall_cpu = timed(lambda: run(samples).block_until_ready(), repeat=1)
    return wall_cpu, first, np.asarray(speed)[:n]  # without shard_rows' padding


def main() -> None:
    print(f"machine: {machine()}, JAX {jax.__version__} on {jax.default_backend()}")
    analytic = float(pt.steady_speed(PARAMS, V, DUTY))
    n_steps = round(T_SWITCHING / DT)
    (t_scan, c_scan), w_scan = switching_scan()
    (t_dfx, c_dfx), w_dfx = switching_diffrax()
    t_progpy, c_progpy = progpy_powertrain()
    rows = [
        ["uavuq_bayes switching, lax.scan (ZOH of exact PWM mean)", f"{DT:.4g}",
         f"{n_steps / t_scan:,.0f}", f"{n_steps / c_scan:,.0f}", f"{(w_scan / analytic - 1) * 100:+.3f} %"],
        ["uavuq_bayes switching, diffrax Heun (sampled PWM)", f"{DT:.4g}",
         f"{n_steps / t_dfx:,.0f}", f"{n_steps / c_dfx:,.0f}", f"{(w_dfx / analytic - 1) * 100:+.3f} %"],
        ["progpy Powertrain (six-step ESC, Euler)", "2e-05", f"{1 / t_progpy:,.0f}",
         f"{1 / c_progpy:,.0f}", "-"],
    ]  # fmt: skip
    print(f"\nOne switching-mode trajectory: {V:g} V, duty {DUTY:g}, {T_SWITCHING:g} s "
          f"({n_steps} steps); analytic steady speed {analytic:.3f} rad/s")  # fmt: skip
    header = [
        "implementation",
        "dt (s)",
        "steps/s (wall)",
        "steps/s (CPU)",
        "steady speed vs analytic",
    ]
    print(table(header, rows))
    print(f"\nscan / progpy: {t_progpy * n_steps / t_scan:,.0f}x wall, {c_progpy * n_steps / c_scan:,.0f}x CPU; "
          f"scan / diffrax: {t_dfx / t_scan:.1f}x wall, {c_dfx / c_scan:.1f}x CPU")  # fmt: skip

    d = parallel.n_shards()
    cases = [  # name, vmapped function, trajectories run, sharded over the devices
        ("dq, adaptive Tsit5", spin_up("dq"), N_BATCH, True),
        ("averaged, fixed RK4 dt = 1e-4 s (lax.scan)", spin_up("averaged", 1e-4), N_BATCH, True),
        ("averaged, fixed RK4 dt = 1e-4 s, one device", spin_up("averaged", 1e-4), N_BATCH, False),
        ("averaged, diffrax fixed-step Tsit5 dt = 1e-4 s", spin_up_diffrax_fixed, N_AVERAGED, True),
        # One device: sharded, every adaptive step of the while loop waits for both devices
        # (12.3 s for these 100 against 6.3 s on one device, 2026-12-15).
        ("averaged, adaptive Tsit5", spin_up("averaged"), N_AVERAGED, False),
    ]  # fmt: skip
    # Reference: the averaged model solved tightly, on the first N_REFERENCE samples.
    reference = batch(spin_up("averaged", tol=1e-9), N_REFERENCE)[2]
    settled = slice(round(T_SETTLED / 1e-3), None)
    rows = []
    for name, one, n, sharded in cases:
        (t_run, c_run), t_first, speed = batch(one, n, sharded)
        scale = N_BATCH / n
        error = np.abs(speed[:N_REFERENCE, settled] / reference[:, settled] - 1).max()
        rows.append([name, n, d if sharded else 1, f"{t_run * scale:.2f}", f"{c_run * scale:.2f}",
                     f"{t_first:.1f}", f"{error:.1e}"])  # fmt: skip
    print(f"\n{N_BATCH} spin-ups of {T_BATCH:g} s (log-normal 10 % on B, J, R_s, L_M, k_e), "
          f"1 kHz output; error: max relative speed error after {T_SETTLED * 1e3:g} ms against "
          f"the averaged model at rtol = atol = 1e-9, first {N_REFERENCE} samples "
          "(for dq: the difference of the two models)")  # fmt: skip
    header = ["mode, solver", "trajectories run", "devices", f"wall for {N_BATCH} (s)",
              f"CPU for {N_BATCH} (s)", "first call incl. compile (s)", "error"]  # fmt: skip
    print(table(header, rows))


if __name__ == "__main__":
    main()
