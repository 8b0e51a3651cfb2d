"""The battery's true generator for the SBC and the z-score study: Euler-Maruyama of Eq. (2).

A replication's data are made by the nonlinear stochastic cell, not by the likelihood's own
approximation: the full state (A.1)-(A.8) with Eq. (2) process noise on ``q_s_p`` and
``q_b_p`` (:func:`uavuq_bayes.uncertainty.distributions.stochastic_discharge`, steps of
``dt``), sampled at the 1 Hz times of a discharge file, voltage-sensor noise added. The
current the cell draws is the file's recorded one plus the current sensor's noise (the fit
sees the recorded one), held over ``(t_{k-1}, t_k]`` as in the shipped files; the samples
are then averaged into the fit's blocks by :func:`uavuq_bayes.probabilistic.battery.prepare`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

SIGMA_I = 0.010  # A, current sensor noise of the shipped files (data/MANIFEST.yaml)


def simulator(frame, fixed, *, dt: float = 0.125, charge_fraction=None):
    """``simulate(key, draw) -> {"voltage_v": block means}`` for a prior draw of the battery
    model (``q_mobile, R_o, sigma_v, sigma_q_sp, sigma_q_bp``) on ``frame``'s current."""
    import jax
    import jax.numpy as jnp

    from uavuq_bayes import inputs
    from uavuq_bayes.physics import battery as bat
    from uavuq_bayes.probabilistic import battery as pb
    from uavuq_bayes.uncertainty.distributions import stochastic_discharge

    kwargs = {} if charge_fraction is None else {"charge_fraction": charge_fraction}
    time = frame["time_s"].to_numpy(float)
    current = frame["current_a"].to_numpy(float)
    if not np.allclose(time, np.round(time)) or time[0] != 0.0:
        raise ValueError("the simulator needs 1 Hz samples from t = 0")
    # The last sample a block of the fit uses: simulate no further (a low prior draw of
    # q_mobile may reach end of discharge before the file ends).
    data, _ = pb.prepare([frame], fixed, **kwargs)
    last = int(min(time.size - 1, np.ceil(float(data.time_s[-1])) + pb.BLOCK))
    t_end = float(time[last])
    every = round(1.0 / dt)

    @jax.jit
    def path(key, q_mobile, R_o, sigma_v, sigma_q_sp, sigma_q_bp):
        k_path, k_i, k_v = jax.random.split(key, 3)
        cell = dataclasses.replace(fixed, q_mobile=q_mobile, R_o=R_o)
        true_i = jnp.asarray(current[1 : last + 1]) + SIGMA_I * jax.random.normal(k_i, (last,))
        load = inputs.Piecewise(jnp.asarray(time[:last]), true_i)
        _, xs = stochastic_discharge(
            cell, load, bat.initial_state(cell), k_path, sigma_q_sp=sigma_q_sp,
            sigma_q_bp=sigma_q_bp, dt=dt, t_end=t_end, save_every=every,
        )  # fmt: skip
        v = jax.vmap(lambda x: bat.voltage(cell, x))(xs)
        return v + sigma_v * jax.random.normal(k_v, v.shape)

    def simulate(key, draw):
        names = ("q_mobile", "R_o", "sigma_v", "sigma_q_sp", "sigma_q_bp")
        v = np.asarray(path(key, *(float(draw[n]) for n in names)))
        sim = frame.iloc[: last + 1].assign(voltage_v=v)
        return {"voltage_v": pb.prepare([sim], fixed, **kwargs)[1]}

    return simulate
