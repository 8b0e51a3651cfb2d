"""The open-circuit-voltage stage of a new-cell fit: a conjugate posterior of the OCV curve.

Once the positive electrode's mole-fraction window is given, the Daigle–Kulkarni open-circuit
voltage (paper Eq. A.6, A.7) is linear in the positive electrode's reference potential and
Redlich–Kister coefficients::

    V = U_0p + RT/F ln((1-x_p)/x_p) + sum_k a_k psi_k(x_p) - V_U_n(x_n) - eta * loaded + e
    psi_k(x) = (2x-1)^(k+1) - 2 k x (1-x) (2x-1)^(k-1),      a_k = A_k / F (V),  x_n = 1 - x_p

with ``x_p`` moving linearly in the discharged charge across the window (from ``x_full`` at
full charge to ``x_empty`` at the low-rate test's cut-off), the negative electrode at the
defaults of :class:`~uavuq_bayes.physics.battery.BatteryParams`, and ``eta`` (V) the voltage
lost under the low-rate current (the Ohmic drop ``i R_o`` plus the overpotentials), which
applies to the loaded samples of the low-rate discharge and not to the relaxed ones (the
cell's rest before it, the ends of the rests of a pulse train). A Gaussian prior on ``theta =
(U_0p, eta, a_0, ..., a_{K-1})`` and an inverse-gamma prior on the residual variance make the
posterior a closed-form normal-inverse-gamma; its moments are the prior of a later, dynamic
stage. The number of terms ``K`` and the window are chosen by held-out error.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from uavuq_bayes.physics.battery import FARADAY, R_GAS, BatteryParams


@dataclass(frozen=True)
class Window:
    """The positive electrode's mole fraction at full charge and at the low-rate cut-off."""

    x_full: float = 0.4
    x_empty: float = 0.98

    def x_p(self, charge_c: np.ndarray, capacity_c: float) -> np.ndarray:
        return self.x_full + (self.x_empty - self.x_full) * np.asarray(charge_c) / capacity_c


@dataclass(frozen=True)
class OcvPoints:
    """Voltage samples at a known discharged charge (C) and temperature (K); ``loaded`` marks
    those taken under the low-rate current. ``capacity_c``: the low-rate test's charge to its
    cut-off, the span of the window."""

    charge_c: np.ndarray
    voltage_v: np.ndarray
    temperature_k: np.ndarray
    loaded: np.ndarray
    capacity_c: float

    def subset(self, keep: np.ndarray) -> OcvPoints:
        return OcvPoints(
            self.charge_c[keep], self.voltage_v[keep], self.temperature_k[keep],
            self.loaded[keep], self.capacity_c,
        )  # fmt: skip


def _coulombs(frame) -> np.ndarray:
    t, i = frame["time_s"].to_numpy(float), frame["current_a"].to_numpy(float)
    return np.concatenate([[0.0], np.cumsum(i[1:] * np.diff(t))])


def _kelvin(frame, default_k: float) -> np.ndarray:
    if "temperature_c" in frame:
        return frame["temperature_c"].to_numpy(float) + 273.15
    return np.full(len(frame), default_k)


def ocv_points(
    low_rate, pulses=None, *, min_rest_s: float = 600.0, mean_of: int = 10,
    default_temperature_k: float = 298.15,
) -> OcvPoints:  # fmt: skip
    """The points of a low-rate discharge (row 0 relaxed, the rest loaded) and, from a pulse
    train, the mean of the last ``mean_of`` samples of every rest of ``min_rest_s`` or longer
    (relaxed). Frames as :func:`uavuq_bayes.datasets.load_battery` returns them; each starts
    at rest at full charge."""
    q = _coulombs(low_rate)
    v = low_rate["voltage_v"].to_numpy(float)
    temp = _kelvin(low_rate, default_temperature_k)
    loaded = np.arange(q.size) > 0
    parts = [(q, v, temp, loaded)]
    if pulses is not None:
        qp, vp = _coulombs(pulses), pulses["voltage_v"].to_numpy(float)
        tp = _kelvin(pulses, default_temperature_k)
        t, i = pulses["time_s"].to_numpy(float), pulses["current_a"].to_numpy(float)
        resting = np.abs(i) < 0.5 * np.max(np.abs(i))
        edges = np.flatnonzero(np.diff(np.concatenate([[0], resting[1:].astype(int), [0]])))
        for start, stop in zip(edges[::2] + 1, edges[1::2] + 1, strict=True):
            if t[stop - 1] - t[start - 1] >= min_rest_s:
                last = slice(stop - mean_of, stop)
                parts.append(
                    (qp[last].mean(keepdims=True), vp[last].mean(keepdims=True),
                     tp[last].mean(keepdims=True), np.zeros(1, bool))
                )  # fmt: skip
    return OcvPoints(*(np.concatenate(p) for p in zip(*parts, strict=True)), capacity_c=q[-1])


def basis(x: np.ndarray, terms: int) -> np.ndarray:
    """``psi_k(x)``, k < ``terms``: the Redlich–Kister terms of (A.6) per unit ``A_k / F``."""
    y = 2.0 * np.asarray(x)[:, None] - 1.0
    k = np.arange(terms)[None, :]
    lower = np.where(k > 0, k * y ** np.maximum(k - 1, 0), 0.0)
    return y ** (k + 1) - 2.0 * x[:, None] * (1.0 - x[:, None]) * lower


def design(
    points: OcvPoints, window: Window, terms: int, negative: BatteryParams
) -> tuple[np.ndarray, np.ndarray]:
    """``(X, t)``: the points' design matrix in ``theta`` and the target voltage, the known
    Nernst term of the positive electrode and the negative electrode's potential moved over."""
    x_p = window.x_p(points.charge_c, points.capacity_c)
    x_n = 1.0 - x_p
    rt_f = R_GAS * points.temperature_k / FARADAY
    a_n = np.asarray(negative.A_n)
    v_un = negative.U_0n + rt_f * np.log((1.0 - x_n) / x_n) + basis(x_n, a_n.size) @ (a_n / FARADAY)
    target = points.voltage_v - rt_f * np.log((1.0 - x_p) / x_p) + v_un
    X = np.column_stack([np.ones_like(x_p), -points.loaded.astype(float), basis(x_p, terms)])
    return X, target


@dataclass(frozen=True)
class GaussianPrior:
    """``theta ~ N(mean, cov)``, ``theta = (U_0p, eta, a_0, ...)`` in V."""

    mean: np.ndarray
    cov: np.ndarray

    @classmethod
    def weak(cls, terms: int, *, u_0p=(4.0, 0.5), eta=(0.0, 0.1), coefficient_sd=10.0):
        """Independent normals: ``U_0p``, ``eta`` (mean, sd in V), every ``a_k`` ~ N(0, sd^2)
        (10 V is ``A_k`` of about 1e6 J/mol, the size of the default cell's largest)."""
        mean = np.concatenate([[u_0p[0], eta[0]], np.zeros(terms)])
        sd = np.concatenate([[u_0p[1], eta[1]], np.full(terms, coefficient_sd)])
        return cls(mean, np.diag(sd**2))


@dataclass(frozen=True)
class OcvPosterior:
    """Normal-inverse-gamma posterior: ``theta | s2 ~ N(mean, s2 * scale)``, ``s2 ~ IG(a, b)``."""

    window: Window
    terms: int
    mean: np.ndarray
    scale: np.ndarray
    a: float
    b: float
    residual_lag1: float = 0.0
    capacity_c: float | None = None
    negative: BatteryParams = field(default_factory=BatteryParams)

    @property
    def sigma_v(self) -> float:
        """Posterior mean of the residual variance, as a standard deviation (V)."""
        return float(np.sqrt(self.b / (self.a - 1.0)))

    @property
    def cov(self) -> np.ndarray:
        """Marginal covariance of ``theta`` (a Student-t's): the next stage's prior."""
        return self.b / (self.a - 1.0) * self.scale

    @property
    def correlation_inflation(self) -> float:
        """``n / n_eff = (1 + rho) / (1 - rho)`` of AR(1) residuals of lag-1 correlation ``rho``
        (1 if ``rho <= 0``): how much the iid likelihood understates the variance of ``theta``
        when the residuals are a smooth misfit rather than noise."""
        rho = min(max(self.residual_lag1, 0.0), 0.999)
        return (1.0 + rho) / (1.0 - rho)

    def as_prior(self, *, correlated_residuals: bool = True) -> GaussianPrior:
        """The next stage's prior: ``N(mean, cov)``, the covariance widened by
        :attr:`correlation_inflation` unless ``correlated_residuals`` is False."""
        factor = self.correlation_inflation if correlated_residuals else 1.0
        return GaussianPrior(self.mean, factor * self.cov)

    def predict(self, points: OcvPoints) -> np.ndarray:
        """Posterior-mean voltage (V) at ``points``."""
        X, target = design(points, self.window, self.terms, self.negative)
        return points.voltage_v - target + X @ self.mean

    def params(self, base: BatteryParams | None = None):
        """``base`` with the posterior-mean ``U_0p`` and ``A_p`` (J/mol), the window, and
        ``q_mobile`` the low-rate test's charge (the window spans it: ``q_mobile = q_max
        (x_n_max - x_n_min)`` with ``x_n = 1 - x_p``)."""
        import dataclasses

        base = base or BatteryParams()
        q_mobile = base.q_mobile if self.capacity_c is None else self.capacity_c
        return dataclasses.replace(
            base, U_0p=float(self.mean[0]), A_p=FARADAY * self.mean[2:],
            x_p_max=self.window.x_empty, x_n_max=1.0 - self.window.x_full, q_mobile=q_mobile,
        )  # fmt: skip


def posterior(
    points: OcvPoints, window: Window, terms: int, prior: GaussianPrior | None = None, *,
    sigma_prior=(2.0, 0.01), negative: BatteryParams | None = None,
) -> OcvPosterior:  # fmt: skip
    """The closed-form posterior of ``theta`` and the residual variance.

    ``sigma_prior = (a0, s)``: an inverse-gamma prior of shape ``a0`` and mean ``s^2`` on the
    variance; the prior covariance of ``theta`` is given at that variance.
    """
    negative = negative or BatteryParams()
    prior = prior or GaussianPrior.weak(terms)
    X, t = design(points, window, terms, negative)
    a0, s = sigma_prior
    s2 = s**2
    b0 = s2 * (a0 - 1.0)
    precision0 = np.linalg.inv(prior.cov / s2)
    precision = precision0 + X.T @ X
    chol = np.linalg.cholesky(precision)
    rhs = precision0 @ prior.mean + X.T @ t
    mean = np.linalg.solve(chol.T, np.linalg.solve(chol, rhs))
    scale = np.linalg.inv(precision)
    residual = t @ t + prior.mean @ precision0 @ prior.mean - mean @ precision @ mean
    a = a0 + 0.5 * t.size
    b = b0 + 0.5 * max(float(residual), 0.0)
    e = (t - X @ mean)[np.argsort(points.charge_c, kind="stable")]
    e = e - e.mean()
    lag1 = float(e[1:] @ e[:-1] / (e @ e)) if e.size > 2 and e @ e > 0 else 0.0
    return OcvPosterior(window, terms, mean, scale, a, b, lag1, points.capacity_c, negative)


def rms_mv(fit: OcvPosterior, points: OcvPoints) -> float:
    """Root-mean-square residual (mV) of the posterior-mean curve at ``points``."""
    return 1e3 * float(np.sqrt(np.mean((fit.predict(points) - points.voltage_v) ** 2)))


def heldout_rms_mv(points: OcvPoints, window: Window, terms: int, folds: int = 10, **kw) -> float:
    """Held-out rms (mV): the charge range cut into ``folds`` contiguous pieces; each interior
    piece (not the two ends: no extrapolation) predicted by the fit to the others."""
    order = np.argsort(points.charge_c, kind="stable")
    pieces = np.array_split(order, folds)
    errors = []
    for piece in pieces[1:-1]:
        train = np.setdiff1d(order, piece)
        fit = posterior(points.subset(train), window, terms, **kw)
        test = points.subset(piece)
        errors.append(fit.predict(test) - test.voltage_v)
    return 1e3 * float(np.sqrt(np.mean(np.concatenate(errors) ** 2)))


def select(
    points: OcvPoints, terms: tuple[int, ...], windows: tuple[Window, ...], **kw
) -> tuple[OcvPosterior, dict]:
    """The posterior at the (window, terms) of least held-out rms, and every held-out rms."""
    scores = {(w, k): heldout_rms_mv(points, w, k, **kw) for w in windows for k in terms}
    window, k = min(scores, key=scores.get)
    return posterior(points, window, k, **kw), scores
