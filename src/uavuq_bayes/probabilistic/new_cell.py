"""Dynamic stage of a new-cell fit: the cell's bench tests explained by the electrochemistry
cell (App. A), the OCV stage's posterior as the prior of its open-circuit voltage.

Generative story, top to bottom in :func:`new_cell_model`:

1. The open-circuit voltage: ``theta = (U_0p, A_p / F)`` (V) is ``mean + L ocv_z``,
   ``ocv_z ~ N(0, I)``, where ``N(mean, L L')`` is the conjugate posterior of the OCV stage
   (:mod:`uavuq_bayes.probabilistic.ocv`, its ``eta`` marginalised out, widened for its
   correlated residuals): the earlier stage's uncertainty is the prior here, not a point
   estimate, and the bench tests of this stage move the curve where they disagree with it.
2. The usable charge ``q_mobile`` (the OCV stage's window spans it; log-normal about the
   low-rate test's charge), the state of charge ``soc_0`` each test starts from, ``R_o``, the
   bulk-surface diffusion time ``t_diffusion`` and the overpotential lags ``t_sp``, ``t_sn``.
   Everything else stays fixed (:class:`Priors` says where each prior is centred).
   ``t_sp`` is integrated out, not sampled: at bench currents the positive overpotential it
   delays is about a millivolt (the Butler-Volmer constants are fixed), and on 30 s blocks
   the tests tell only that its lag is not near a block's length: the likelihood is flat
   below a few seconds and above a few hundred, a few nats lower between. Sampled, that makes
   two wings either side of the prior's centre that NUTS crosses rarely. Its log-normal prior
   is taken as :data:`T_SP_NODES` Gauss-Hermite nodes (:func:`lag_nodes`), the likelihood
   summed over them exactly (:class:`OverLag`), and ``t_sp`` drawn given the rest from its
   conditional weights (the deterministic image of a standard-normal score ``t_sp_z``).
3. The noise-free block-mean voltage of every test (the block grid of
   :mod:`uavuq_bayes.probabilistic.battery`; the surface charge computed here from the 1 Hz
   current for the calibrated ``t_diffusion``, exactly for a held current).
4. A model discrepancy ``delta(t)``, an Ornstein-Uhlenbeck process in time of size
   ``sigma_d`` and correlation time ``ell_d``, one path per test, plus sensor noise
   ``sigma_v`` (``sigma_v^2 / n`` on a block mean of ``n`` samples): the observed block means
   are :class:`Discrepancy`, whose density is the scalar Kalman filter's marginal likelihood,
   one term per block (pointwise for LOO); its standardised innovations
   (:func:`standardised_innovations`) are the predictive check that can fail. A Daigle–Kulkarni cell is not a real cell: the
   discrepancy's size is inferred so that the residual structure the physics cannot explain
   widens the posterior instead of being read as information.

No Eq. (2) process noise here: over a bench test's few hours the discrepancy term is what
carries the model's misfit; forecasts draw ``delta`` from the same process.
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

from uavuq_bayes.errors import InputError
from uavuq_bayes.physics import battery as bat
from uavuq_bayes.probabilistic import battery as pb
from uavuq_bayes.probabilistic import recurrences
from uavuq_bayes.probabilistic.sites import sample
from uavuq_bayes.uncertainty import taxonomy

CALIBRATED = ("q_mobile", "R_o", "t_diffusion", "t_sp", "t_sn")
NOISE = ("sigma_v", "sigma_d", "ell_d")
OCV = ("U_0p", "A_p")  # deterministic images of ``ocv_z``
PARAMETER_NAMES = CALIBRATED + NOISE
VAR_NAMES = (*PARAMETER_NAMES, "t_sp_z", "ocv_z", "soc_0")  # what the diagnostics gate checks
BLOCK = 30  # samples per block (30 s at 1 Hz)
SOC_SD = 0.01  # prior sd of each test's initial state of charge about 1 (rested, full)
Q_MOBILE_SD = 0.02  # log-normal sigma of q_mobile about the low-rate test's charge
R_O_SD = 1.0  # log-normal sigma of R_o about the datasheet value scaled to the capacity
T_SP_NODES = 7  # Gauss-Hermite nodes of t_sp's prior that its lag is integrated out over
T_SP_CATEGORY = taxonomy.get("t_sp").category.value


class CellData(eqx.Module):
    """Bench tests on the block grid (:class:`~uavuq_bayes.probabilistic.battery.BatteryData`)
    and, per block, its samples' currents ``i`` (A, ``(E, M, B)``, right-aligned: zero-padded
    in front) and its constant sampling step ``h`` (s), what the surface charge needs for a
    calibrated ``t_diffusion``."""

    blocks: pb.BatteryData
    i: jax.Array
    h: jax.Array  # (E, M)


def _per_block(frame, block: int, m: int, name: str):
    t = frame["time_s"].to_numpy(float)
    current = frame["current_a"].to_numpy(float)
    i, h = np.zeros((m, block)), np.ones(m)
    for b, first in enumerate(range(1, min(t.size, 1 + m * block), block)):
        rows = slice(first, min(first + block, t.size))
        steps = t[rows] - t[first - 1 : rows.stop - 1]
        if not np.allclose(steps, steps[0], rtol=1e-6):
            raise InputError(f"{name}: the sampling step changes within rows {first}-"
                             f"{rows.stop - 1}; the new-cell fit needs it constant")  # fmt: skip
        i[b, block - steps.size :], h[b] = current[rows], steps[0]
    return i, h


def prepare(
    frames: Sequence, fixed: bat.BatteryParams, names: Sequence[str], *, block: int = BLOCK
) -> tuple[CellData, jax.Array]:
    """Block statistics of validated bench-test frames; returns ``(data, voltage_v)``; every
    block is used, to each test's cut-off."""
    blocks, voltage = pb.prepare(frames, fixed, names, block=block, charge_fraction=math.inf,
                                 process_noise=False)  # fmt: skip
    m = blocks.shape[1]
    parts = [_per_block(f, block, m, name) for f, name in zip(frames, names, strict=True)]
    i, h = (jnp.asarray(np.stack(p)) for p in zip(*parts, strict=True))
    return CellData(blocks, i, h), voltage


def _surface_change(params: bat.BatteryParams, d: CellData, moved, count):
    """Block means of the change of ``q_s_p`` (C) of one test: the charge moved, less the
    bulk-surface imbalance ``y``, the exact first-order lag of rate ``lam`` (A.2, A.3) of a
    current held over each sample, ``y' = lam (u - y)``, ``u = -i / (v_s lam)``. Over a
    block of ``n`` samples of step ``h``, with ``p = exp(-lam h)`` and ``H = sum_j p^(n-1-j)
    u_j`` (Horner's rule over the right-aligned samples)::

        y_end  = p^n y_0 + (1 - p) H
        y_mean = y_0 p (1 - p^n) / (n (1 - p)) + (sum_j u_j - p H) / n

    and from block to block a linear recurrence in ``y_0``.
    """
    v_s, v_b = params.v_s, params.v_b
    lam = (1.0 / v_s + 1.0 / v_b) / params.t_diffusion
    p = jnp.exp(-lam * d.h)
    horner = jnp.zeros_like(p)
    for j in range(d.i.shape[-1]):
        horner = horner * p + d.i[..., j]
    scale = -1.0 / (v_s * lam)  # u = scale i
    c_end = (1.0 - p) * scale * horner
    c_mean = scale * (jnp.sum(d.i, axis=-1) - p * horner) / count
    a_mean = p * -jnp.expm1(-lam * d.h * count) / (count * -jnp.expm1(-lam * d.h))
    y_end = recurrences.affine(jnp.exp(-lam * d.h * count), c_end)
    y_start = jnp.concatenate([jnp.zeros(1, y_end.dtype), y_end[:-1]])
    diff = a_mean * y_start + c_mean
    return (moved - v_b * diff) * v_s / (v_s + v_b)


@jax.jit
def block_voltage(params: bat.BatteryParams, data: CellData, soc_0: jax.Array) -> jax.Array:
    """Noise-free block-mean voltage (V), ``(E, M)``, each test from rest at ``soc_0[e]``."""
    b = data.blocks
    per_test = CellData(None, data.i, data.h)
    dq = jax.vmap(lambda d, *a: _surface_change(params, d, *a))(per_test, b.moved, b.count)
    fields = {"dq_s_p": dq, "dq_s_n": -dq, "moved": b.moved, "i_o": b.i_o,
              "current": b.current, "dt": b.dt, "lead": b.lead}  # fmt: skip
    mean, _ = jax.vmap(lambda d, soc: pb._experiment_voltage(params, d, soc))(fields, soc_0)
    return mean


def _ou_innovations(y, mean, var_e, dt, sigma_d, ell_d):
    """Kalman filter of one test's block means ``y = mean + delta + e``: the one-step-ahead
    innovations ``v_b = y_b - E[y_b | y_<b]`` and their variances ``s_b``; ``delta``
    stationary OU, ``a = exp(-dt / ell_d)`` from one block to the next. Its variances and then
    its means are prefixes of composable maps
    (:mod:`~uavuq_bayes.probabilistic.recurrences`), not a sequential loop."""
    a = jnp.exp(-dt / ell_d)
    q = sigma_d**2 * -jnp.expm1(-2.0 * dt / ell_d)
    p0 = sigma_d**2 + jnp.zeros((1,), y.dtype)
    p = recurrences.filtered_variance(a, q, var_e, p0[0])
    predicted = a * a * jnp.concatenate([p0, p[:-1]]) + q
    s = predicted + var_e
    gain = predicted / s
    r = y - mean
    m = recurrences.affine(a * (1.0 - gain), gain * r)  # filtered means
    v = r - a * jnp.concatenate([jnp.zeros((1,), y.dtype), m[:-1]])
    return v, s


def _ou_filter(y, mean, var_e, dt, real, sigma_d, ell_d):
    """``log p(y_b | y_<b)`` of one test's block means (:func:`_ou_innovations`)."""
    v, s = _ou_innovations(y, mean, var_e, dt, sigma_d, ell_d)
    ll = -0.5 * (jnp.log(2.0 * jnp.pi * s) + v * v / s)
    return jnp.where(real, ll, 0.0)


def _grid(d: pb.BatteryData, value):
    return jnp.zeros(d.shape, value.dtype).at[d.index[0], d.index[1]].set(value)


@jax.jit
def _log_prob(loc, sigma_v, sigma_d, ell_d, d: pb.BatteryData, value):
    ll = jax.vmap(lambda *a: _ou_filter(*a, sigma_d, ell_d))(
        _grid(d, value), loc, sigma_v**2 / d.count, d.dt, d.mask
    )
    return ll[d.index[0], d.index[1]]


@jax.jit
def standardised_innovations(loc, sigma_v, sigma_d, ell_d, d: pb.BatteryData, value):
    """``(y_b - E[y_b | y_<b]) / sd[y_b | y_<b]`` of every real block (the flat order of
    ``value``): independent ``N(0, 1)`` where the model made the data."""
    v, s = jax.vmap(lambda *a: _ou_innovations(*a, sigma_d, ell_d))(
        _grid(d, value), loc, sigma_v**2 / d.count, d.dt
    )
    return (v / jnp.sqrt(s))[d.index[0], d.index[1]]


def _mixture(log_w, ll):
    """Per-block terms of ``log sum_k w_k prod_b p_k(y_b | y_<b)`` over the flat blocks:
    ``log p(y_<=b) - log p(y_<b)`` of the mixture, which sum to its whole log-likelihood."""
    joint = jax.nn.logsumexp(log_w[:, None] + jnp.cumsum(ll, axis=-1), axis=0)
    return jnp.diff(joint, prepend=0.0)


def ou_from_scores(z: jax.Array, dt: jax.Array, sigma_d, ell_d) -> jax.Array:
    """The stationary OU path at the steps ``dt`` (its last axis) made from standard-normal
    scores ``z`` of the same shape: the first from the stationary law, each next one the exact
    transition ``delta_k = a_k delta_(k-1) + sigma_d sqrt(1 - a_k^2) z_k``, ``a_k = exp(-dt_k /
    ell_d)``."""
    a = jnp.exp(-dt / ell_d)
    w = z * sigma_d * jnp.sqrt(1.0 - a * a)
    w = w.at[..., 0].set(sigma_d * z[..., 0])

    def compose(x, y):
        return x[0] * y[0], y[0] * x[1] + y[1]

    return jax.lax.associative_scan(compose, (a, w), axis=-1)[1]


def ou_path(key, dt: jax.Array, sigma_d, ell_d) -> jax.Array:
    """One stationary OU path at the steps ``dt`` (its last axis), from its stationary law."""
    return ou_from_scores(jax.random.normal(key, dt.shape), dt, sigma_d, ell_d)


@jax.jit
def _sample(loc, sigma_v, sigma_d, ell_d, d: pb.BatteryData, keys):
    def one(k):
        k_d, k_e = jax.random.split(k)
        delta = ou_path(k_d, d.dt, sigma_d, ell_d)
        e = sigma_v / jnp.sqrt(d.count) * jax.random.normal(k_e, d.shape)
        return (loc + delta + e)[d.index[0], d.index[1]]

    return jax.vmap(one)(keys)


class Discrepancy(dist.Distribution):
    """Block-mean voltages: noise-free ``mean`` ``(E, M)`` plus an OU discrepancy per test plus
    sensor noise (see the module docstring). The value is the flat vector of real blocks;
    ``log_prob`` gives each block's ``log p(y_b | y_<b)``."""

    arg_constraints = {}
    support = dist.constraints.real

    def __init__(self, mean, sigma_v, sigma_d, ell_d, data: pb.BatteryData):
        self.loc, self.data = mean, data
        self.sigma_v, self.sigma_d, self.ell_d = sigma_v, sigma_d, ell_d
        super().__init__(batch_shape=(data.index.shape[1],), event_shape=())

    def log_prob(self, value):
        return _log_prob(self.loc, self.sigma_v, self.sigma_d, self.ell_d, self.data, value)

    def sample(self, key, sample_shape=()):
        n = int(np.prod(sample_shape))
        out = _sample(self.loc, self.sigma_v, self.sigma_d, self.ell_d, self.data,
                      jax.random.split(key, max(n, 1)))  # fmt: skip
        return out.reshape(tuple(sample_shape) + self.batch_shape)


class OverLag(dist.Distribution):
    """Block-mean voltages with ``t_sp`` integrated out over its quadrature nodes
    (:func:`lag_nodes`): the :class:`Discrepancy` of each node's ``mean`` (``(K, E, M)``)
    mixed with prior weights ``exp(log_w)``. ``log_prob`` gives each block's ``log p(y_b |
    y_<b)`` of the mixture (summing to its log-likelihood); a sample is the component
    ``node``'s, the node of the drawn ``t_sp``."""

    arg_constraints = {}
    support = dist.constraints.real

    def __init__(self, mean, log_w, node, sigma_v, sigma_d, ell_d, data: pb.BatteryData):
        self.loc, self.log_w, self.node, self.data = mean, log_w, node, data
        self.sigma_v, self.sigma_d, self.ell_d = sigma_v, sigma_d, ell_d
        super().__init__(batch_shape=(data.index.shape[1],), event_shape=())

    def component(self, k) -> Discrepancy:
        return Discrepancy(self.loc[k], self.sigma_v, self.sigma_d, self.ell_d, self.data)

    def node_log_likelihood(self, value) -> jax.Array:
        """``log p(y | t_sp = node k)`` of every node, ``(K,)``."""
        return jnp.sum(self._per_node(value), axis=-1)

    def _per_node(self, value):
        return jax.vmap(lambda m: _log_prob(m, self.sigma_v, self.sigma_d, self.ell_d,
                                            self.data, value))(self.loc)  # fmt: skip

    def log_prob(self, value):
        return _mixture(self.log_w, self._per_node(value))

    def sample(self, key, sample_shape=()):
        return self.component(self.node).sample(key, sample_shape)


def lag_nodes(k: int = T_SP_NODES) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Hermite nodes (s) and log weights of ``t_sp``'s log-normal prior (the
    registry's), ``k`` of each: the discrete prior the likelihood is marginalised over."""
    prior = taxonomy.get("t_sp").prior()
    x, w = np.polynomial.hermite.hermgauss(k)
    return np.exp(prior.loc + math.sqrt(2.0) * prior.scale * x), np.log(w / math.sqrt(math.pi))


def _pick(log_w: jax.Array, z: jax.Array) -> jax.Array:
    """The node of cumulative weight ``Phi(z)`` under ``softmax(log_w)``: the inverse CDF."""
    cdf = jnp.cumsum(jax.nn.softmax(log_w))
    return jnp.minimum(jnp.sum(cdf < jax.scipy.stats.norm.cdf(z)), log_w.shape[0] - 1)


@dataclasses.dataclass(frozen=True)
class Priors:
    """The dynamic stage's priors: ``N(ocv_mean, ocv_root ocv_root')`` of ``(U_0p, A_p / F)``
    (V) from the OCV stage; log-normal medians of ``q_mobile`` (the low-rate test's charge)
    and ``R_o`` (the datasheet cell's, scaled to the capacity: resistance times capacity is
    about constant across sizes of a chemistry); ``t_diffusion``, ``t_sp``, ``t_sn`` and the
    noise from the registry."""

    ocv_mean: np.ndarray
    ocv_root: np.ndarray
    q_mobile: float
    R_o: float

    @classmethod
    def from_ocv(cls, fit, nominal: bat.BatteryParams | None = None) -> Priors:
        """From an :class:`~uavuq_bayes.probabilistic.ocv.OcvPosterior`: its next-stage prior,
        ``eta`` (the low-rate test's own loaded offset) marginalised out; ``nominal``: the
        datasheet cell whose ``R_o`` is scaled (default: the defaults)."""
        nominal = nominal or bat.BatteryParams()
        prior = fit.as_prior()
        keep = np.r_[0, 2 : prior.mean.size]
        cov = prior.cov[np.ix_(keep, keep)]
        root = np.linalg.cholesky(0.5 * (cov + cov.T))
        return cls(prior.mean[keep], root, float(fit.capacity_c),
                   float(nominal.R_o * nominal.q_mobile / fit.capacity_c))  # fmt: skip


def new_cell_model(data: CellData, priors: Priors, fixed: bat.BatteryParams, voltage_v=None):
    """OCV from its prior, the cell's parameters, the noise-free block means, discrepancy and
    sensor noise; see the module docstring."""
    k = priors.ocv_mean.size
    z = sample("ocv_z", dist.Normal(0.0, 1.0).expand([k]).to_event(1))
    theta = jnp.asarray(priors.ocv_mean) + jnp.asarray(priors.ocv_root) @ z
    u_0p = numpyro.deterministic("U_0p", theta[0])
    a_p = numpyro.deterministic("A_p", bat.FARADAY * theta[1:])
    q_mobile = sample("q_mobile", dist.LogNormal(math.log(priors.q_mobile), Q_MOBILE_SD))
    r_o = sample("R_o", dist.LogNormal(math.log(priors.R_o), R_O_SD))
    t_diffusion, t_sn = sample("t_diffusion"), sample("t_sn")
    experiments = data.blocks.shape[0]
    soc_0 = sample("soc_0", dist.Normal(1.0, SOC_SD).expand([experiments]).to_event(1))
    sigma_v, sigma_d, ell_d = (sample(n) for n in NOISE)
    params = dataclasses.replace(
        fixed, q_mobile=q_mobile, R_o=r_o, t_diffusion=t_diffusion, t_sn=t_sn, U_0p=u_0p, A_p=a_p
    )
    nodes, log_w = (jnp.asarray(a) for a in lag_nodes())
    mean = jax.vmap(lambda t: block_voltage(dataclasses.replace(params, t_sp=t), data, soc_0))(
        nodes
    )
    # t_sp given everything else: its node by the inverse CDF of the conditional weights at
    # the score t_sp_z (a standard normal independent of the data, so its draws mix freely);
    # in the predictive (no data) the prior's weights, or the posterior draw's node.
    score = numpyro.sample("t_sp_z", dist.Normal(0.0, 1.0), infer={"uncertainty": T_SP_CATEGORY})
    weights = OverLag(mean, log_w, 0, sigma_v, sigma_d, ell_d, data.blocks)
    log_post = log_w if voltage_v is None else log_w + weights.node_log_likelihood(voltage_v)
    t_sp = numpyro.deterministic("t_sp", nodes[_pick(log_post, score)])
    node = jnp.argmin(jnp.abs(jnp.log(nodes / t_sp)))
    numpyro.sample(
        "voltage_v", OverLag(mean, log_w, node, sigma_v, sigma_d, ell_d, data.blocks),
        obs=voltage_v,
    )  # fmt: skip
