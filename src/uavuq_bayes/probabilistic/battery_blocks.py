"""Discharges on the block grid of the battery likelihood (:mod:`.battery`).

The 1 Hz samples of each discharge are averaged in blocks of :data:`BLOCK`; what the block
filter needs and does not depend on the calibrated parameters is computed here, once, in
numpy: the block means of the noise-free charge changes and of the Ohmic-lagged current
(exact solutions of (A.1)-(A.3) and (A.8) under the held current), and the exact block
transitions and covariances of the filter's two noise sources:

* Eq. (2) process noise on ``(q_s_p, q_b_p)``: a linear SDE with constant coefficients,
  discretised over every sample step by Van Loan's integral (:func:`_discretise`), composed
  over the block into the transition of the block-end deviation, the block-mean row of
  ``dq_s_p`` and the covariance of (end, mean) per unit ``sigma_q_sp^2`` and ``sigma_q_bp^2``;
* the current sensor's error ``e_k ~ N(0, sigma_i^2)``, one per sample, held over
  ``(t_{k-1}, t_k]`` as the recorded current is: the filter's mean path lags the recorded
  current, the cell the true one, so the voltage carries ``-R_o u`` with ``u = lag(e)`` the
  Ohmic drop's first-order lag (``t_o``) of the error, an AR(1) over the samples
  (``u_k = phi_k u_{k-1} + (1 - phi_k) e_k``, ``phi_k = exp(-h_k / t_o)``); its block
  transition, mean row and the covariance of (end, mean) are the exact AR(1) sums, scaled by
  ``sigma_i^2`` (a setting of the sensor, :data:`SIGMA_I` by default). It is independent of
  the Eq. (2) shocks. The same error, integrated, moves the charges too: a random walk of
  ``sigma_i h`` per step of ``h`` on ``q_s_p`` (and ``q_s_n``), of intensity ``sigma_i^2 h``:
  at the default and 1 Hz that of an Eq. (2) ``sigma_q_sp`` of 0.01 C/s^0.5, 0.04 % of the
  variance of the shipped files' 0.5 and 1 % at 0.1, so that path is left out.
"""

from __future__ import annotations

from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import scipy.linalg

from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import battery as bat

BLOCK = 10  # samples per block (10 s at 1 Hz)
CHARGE_FRACTION = 0.75  # of the datasheet q_mobile: charge delivered up to the last block used
SIGMA_I = 0.010  # A, current-sensor noise per sample by default (the shipped files' sensor)


class BatteryData(eqx.Module):
    """Discharges prepared for the block filter: per experiment (rows) and block (columns).

    Charge changes and the Ohmic-lagged current are block means of their exact 1 Hz
    solutions (they do not depend on the calibrated parameters); ``Phi, g, K_sp, K_bp`` are
    the exact block transition of the charge deviations, the block-mean row and the
    covariances per unit ``sigma_q_sp^2``, ``sigma_q_bp^2``; ``Phi_i, g_i, K_i`` the same for
    the lagged current-sensor error, ``K_i`` in A^2 (``sigma_i^2`` included). Observations are
    the flat vector of real blocks, ``index`` their place in the padded grid.
    """

    dq_s_p: jax.Array  # C, change of q_s_p from its initial value
    dq_s_n: jax.Array  # C
    moved: jax.Array  # C, charge moved from the negative to the positive electrode
    i_o: jax.Array  # A, current lagged by t_o (V_o = R_o i_o)
    current: jax.Array  # A, block-mean current
    dt: jax.Array  # s, time from the previous block's centre
    lead: jax.Array  # s, of which the part since this block's current started
    count: jax.Array  # samples in the block
    mask: jax.Array  # real (not padding) block
    Phi: jax.Array  # (E, M, 2, 2)
    g: jax.Array  # (E, M, 2)
    K_sp: jax.Array  # (E, M, 3, 3), covariance of (d_end, d_mean) per unit sigma_q_sp^2
    K_bp: jax.Array
    Phi_i: jax.Array  # (E, M), block transition of the lagged current error u
    g_i: jax.Array  # (E, M), its block-mean row
    K_i: jax.Array  # (E, M, 2, 2) A^2, covariance of (u_end, u_mean) at the data's sigma_i
    index: jax.Array  # (2, n): experiment and block of each observation
    time_s: jax.Array  # (n,) block-centre times
    names: tuple[str, ...] = eqx.field(static=True)

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape


def _lag(tau: float, h: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Exact first-order lag ``y' = (u - y) / tau`` of a held input, from rest; ``(n + 1,)``."""
    phi = np.exp(-h / tau)
    y = np.zeros(h.size + 1)
    for k in range(h.size):
        y[k + 1] = phi[k] * y[k] + (1.0 - phi[k]) * u[k]
    return y


def charge_matrix(params: bat.BatteryParams) -> np.ndarray:
    """``A`` of ``d(q_s_p, q_b_p)/dt = A (q_s_p, q_b_p) + (i, 0)``, (A.1)-(A.3) (1/s)."""
    a_s = 1.0 / (float(params.v_s) * float(params.t_diffusion))
    a_b = 1.0 / (float(params.v_b) * float(params.t_diffusion))
    return np.array([[-a_s, a_b], [a_s, -a_b]])


def _discretise(a: np.ndarray, h: float):
    """``F = expm(a h)`` and the covariance over ``h`` of unit shocks on each state (Van Loan)."""
    out = []
    for j in range(2):
        qc = np.zeros((2, 2))
        qc[j, j] = 1.0
        e = scipy.linalg.expm(np.block([[-a, qc], [np.zeros((2, 2)), a.T]]) * h)
        out.append(e[2:, 2:].T @ e[:2, 2:])
    return scipy.linalg.expm(a * h), out


def _charge_blocks(a, h, starts, ends):
    """Eq. (2) per block: ``Phi, g`` and the (end, mean) covariances per unit shock variance."""
    cache = {}
    m = starts.size
    phi, g = np.zeros((m, 2, 2)), np.zeros((m, 2))
    k_sp, k_bp = np.zeros((m, 3, 3)), np.zeros((m, 3, 3))
    for b, (s, e) in enumerate(zip(starts, ends, strict=True)):
        # (eps_k, S_k): the deviation since the block start and its running sum, per source.
        cov = [np.zeros((4, 4)), np.zeros((4, 4))]
        power, row_sum = np.eye(2), np.zeros(2)
        for k in range(s, e):
            step = round(float(h[k - 1]), 9)
            if step not in cache:
                cache[step] = _discretise(a, step)
            f, q = cache[step]
            big = np.block([[f, np.zeros((2, 2))], [f, np.eye(2)]])
            for j in range(2):
                cov[j] = big @ cov[j] @ big.T + np.block([[q[j], q[j]], [q[j], q[j]]])
            power = f @ power
            row_sum += power[0]
        pick = np.zeros((3, 4))
        pick[0, 0] = pick[1, 1] = 1.0
        pick[2, 2] = 1.0 / (e - s)
        phi[b], g[b] = power, row_sum / (e - s)
        k_sp[b], k_bp[b] = pick @ cov[0] @ pick.T, pick @ cov[1] @ pick.T
    return phi, g, k_sp, k_bp


def _current_error_blocks(t_o, h, starts, ends):
    """The lagged current error ``u`` per block: transition, mean row and the covariance of
    (u_end, u_mean) per unit ``sigma_i^2``, by the exact AR(1) sums over the samples."""
    m = starts.size
    phi, g, cov = np.zeros(m), np.zeros(m), np.zeros((m, 2, 2))
    for b, (s, e) in enumerate(zip(starts, ends, strict=True)):
        c = np.zeros((2, 2))  # of (eps_k, S_k), as for the charges
        power, row_sum = 1.0, 0.0
        for k in range(s, e):
            f = np.exp(-h[k - 1] / t_o)
            big = np.array([[f, 0.0], [f, 1.0]])
            c = big @ c @ big.T + (1.0 - f) ** 2
            power *= f
            row_sum += power
        pick = np.diag([1.0, 1.0 / (e - s)])
        phi[b], g[b], cov[b] = power, row_sum / (e - s), pick @ c @ pick
    return phi, g, cov


def _prepare_one(params, time, current, voltage, block, charge_fraction, process_noise, sigma_i):
    h = np.diff(time)
    i = current[1:]
    lam = (1.0 / float(params.v_s) + 1.0 / float(params.v_b)) / float(params.t_diffusion)
    f_s = float(params.v_s) / (float(params.v_s) + float(params.v_b))
    moved = np.concatenate([[0.0], np.cumsum(i * h)])
    # Concentration difference bulk - surface, D' = -lam D - i / v_s (positive electrode).
    diff = _lag(1.0 / lam, h, -i / (float(params.v_s) * lam))
    dq_s_p = (moved - float(params.v_b) * diff) * f_s
    i_o = _lag(float(params.t_o), h, i)

    n = time.size - 1
    starts = np.arange(1, n + 1, block)
    ends = np.minimum(starts + block, n + 1)
    ybar = np.array([voltage[s:e].mean() for s, e in zip(starts, ends, strict=True)])
    late = np.flatnonzero(moved[ends - 1] > charge_fraction * float(params.q_mobile))
    keep = late[0] if late.size else ybar.size
    starts, ends, ybar = starts[:keep], ends[:keep], ybar[:keep]

    def means(a):
        return np.array([a[s:e].mean() for s, e in zip(starts, ends, strict=True)])

    if process_noise:
        phi, g, k_sp, k_bp = _charge_blocks(charge_matrix(params), h, starts, ends)
    else:
        m = starts.size
        phi, g = np.broadcast_to(np.eye(2), (m, 2, 2)), np.zeros((m, 2))
        k_sp = k_bp = np.zeros((m, 3, 3))
    phi_i, g_i, k_i = _current_error_blocks(float(params.t_o), h, starts, ends)
    centres = means(time)
    return {
        "dq_s_p": means(dq_s_p),
        "dq_s_n": -means(dq_s_p),
        "moved": means(moved),
        "i_o": means(i_o),
        "current": means(current),
        "dt": np.diff(np.concatenate([[time[0]], centres])),
        "lead": centres - time[starts - 1],
        "count": (ends - starts).astype(float),
        "Phi": phi,
        "g": g,
        "K_sp": k_sp,
        "K_bp": k_bp,
        "Phi_i": phi_i,
        "g_i": g_i,
        "K_i": sigma_i**2 * k_i,
        "time_s": centres,
        "voltage_v": ybar,
    }


def prepare(
    frames: Sequence,
    fixed: bat.BatteryParams,
    names: Sequence[str] | None = None,
    *,
    block: int = BLOCK,
    charge_fraction: float = CHARGE_FRACTION,
    process_noise: bool = True,
    sigma_i: float = SIGMA_I,
) -> tuple[BatteryData, jax.Array]:
    """Block statistics of validated discharge frames; returns ``(data, voltage_v)``.

    ``process_noise=False`` leaves the Eq. (2) block transition and covariances out (identity
    and zeros), for a model without that noise. ``sigma_i`` (A): the current sensor's noise
    per sample, from its datasheet; 0 leaves the current error out.

    ``frames`` have ``time_s, current_a, voltage_v`` (:func:`uavuq_bayes.datasets.load_battery`);
    the cell of ``fixed`` starts each at rest, fully charged, at ``time_s[0]``.
    """
    names = tuple(names or (f"experiment_{k}" for k in range(len(frames))))
    parts = []
    for name, frame in zip(names, frames, strict=True):
        part = _prepare_one(
            fixed,
            frame["time_s"].to_numpy(float),
            frame["current_a"].to_numpy(float),
            frame["voltage_v"].to_numpy(float),
            block,
            charge_fraction,
            process_noise,
            sigma_i,
        )
        if part["voltage_v"].size < 2:
            raise InputError(f"{name}: fewer than two blocks of {block} samples to fit")
        parts.append(part)
    m = max(p["voltage_v"].size for p in parts)

    def padded(key, fill=0.0):
        rows = []
        for p in parts:
            a = p[key]
            pad = np.broadcast_to(fill, (m - a.shape[0],) + a.shape[1:])
            rows.append(np.concatenate([a, pad]))
        return jnp.asarray(np.stack(rows))

    index = np.concatenate(
        [
            np.stack([np.full(p["voltage_v"].size, e), np.arange(p["voltage_v"].size)])
            for e, p in enumerate(parts)
        ],
        axis=1,
    )
    data = BatteryData(
        dq_s_p=padded("dq_s_p"),
        dq_s_n=padded("dq_s_n"),
        moved=padded("moved"),
        i_o=padded("i_o"),
        current=padded("current"),
        dt=padded("dt", 1.0),
        lead=padded("lead", 1.0),
        count=padded("count", 1.0),
        mask=jnp.asarray(np.stack([np.arange(m) < p["voltage_v"].size for p in parts])),
        Phi=padded("Phi", np.eye(2)),
        g=padded("g"),
        K_sp=padded("K_sp"),
        K_bp=padded("K_bp"),
        Phi_i=padded("Phi_i", 1.0),
        g_i=padded("g_i"),
        K_i=padded("K_i"),
        index=jnp.asarray(index),
        time_s=jnp.asarray(np.concatenate([p["time_s"] for p in parts])),
        names=names,
    )
    return data, jnp.asarray(np.concatenate([p["voltage_v"] for p in parts]))
