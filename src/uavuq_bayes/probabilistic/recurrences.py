"""First-order recurrences along a long axis, in two short sequential scans.

A ``lax.scan`` over ``n`` steps costs its loop's overhead ``n`` times, and its reverse-mode
gradient as much again: for a few flops per step (a scalar Kalman filter over a thousand
blocks) the overhead is nearly all of the cost. A recurrence whose steps compose associatively
(an affine map, a linear-fractional map) is computed instead as the prefix of its steps, in
chunks of about ``sqrt(n)``: a scan within the chunks, vectorised over the chunks, then a scan
over the chunks' totals, then one vectorised composition: ``2 sqrt(n)`` sequential steps, not
``n`` (:func:`prefix`; ``jax.lax.associative_scan`` takes ``log n`` steps but compiles far
longer and, here, runs slower).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import jax
import jax.numpy as jnp


def prefix(compose: Callable, elems, identity, chunk: int | None = None):
    """Inclusive prefix ``e_0, compose(e_0, e_1), ...`` along axis 0 of the pytree ``elems``;
    ``compose(earlier, later)`` associative and elementwise over any leading axes,
    ``identity`` its identity element (a pytree of scalars like ``elems``)."""
    n = jax.tree.leaves(elems)[0].shape[0]
    chunk = chunk or max(1, math.isqrt(n - 1) + 1)
    count = -(-n // chunk)

    def chunked(a, e):
        pad = jnp.broadcast_to(jnp.asarray(e, a.dtype), (count * chunk - n, *a.shape[1:]))
        a = jnp.concatenate([a, pad]).reshape((count, chunk, *a.shape[1:]))
        return jnp.swapaxes(a, 0, 1)  # (chunk, count, ...)

    steps = jax.tree.map(chunked, elems, identity)

    def within(carry, x):
        carry = compose(carry, x)
        return carry, carry

    first = jax.tree.map(lambda a: a[0], steps)
    _, rest = jax.lax.scan(within, first, jax.tree.map(lambda a: a[1:], steps))
    local = jax.tree.map(lambda f, r: jnp.concatenate([f[None], r]), first, rest)

    def across(carry, x):
        return compose(carry, x), carry

    start = jax.tree.map(lambda e, a: jnp.full(a.shape[2:], e, a.dtype), identity, steps)
    _, before = jax.lax.scan(across, start, jax.tree.map(lambda a: a[-1], local))
    out = compose(jax.tree.map(lambda a: a[None], before), local)
    return jax.tree.map(
        lambda a: jnp.swapaxes(a, 0, 1).reshape((count * chunk, *a.shape[2:]))[:n], out
    )


def _affine(x, y):
    return y[0] * x[0], y[0] * x[1] + y[1]


def affine(a: jax.Array, b: jax.Array) -> jax.Array:
    """``x_k = a_k x_(k-1) + b_k`` along axis 0, from ``x_(-1) = 0``."""
    return prefix(_affine, (a, b), (1.0, 0.0))[1]


def _linear_fractional(x, y):
    # 2 x 2 matrices (m00, m01, m10, m11), ``y @ x``; scaled to unit sum, which leaves the map
    # unchanged and its entries (all positive here) bounded.
    m00, m01 = y[0] * x[0] + y[1] * x[2], y[0] * x[1] + y[1] * x[3]
    m10, m11 = y[2] * x[0] + y[3] * x[2], y[2] * x[1] + y[3] * x[3]
    total = m00 + m01 + m10 + m11
    return m00 / total, m01 / total, m10 / total, m11 / total


def filtered_variance(a: jax.Array, q: jax.Array, r: jax.Array, p0) -> jax.Array:
    """The filtered variances ``p_k`` of a scalar Kalman filter with transition ``a_k``,
    process variance ``q_k`` and observation variance ``r_k`` along axis 0, from ``p_(-1) =
    p0``: ``p_k = r_k s_k / (s_k + r_k)``, ``s_k = a_k^2 p_(k-1) + q_k``, a linear-fractional
    map of ``p_(k-1)`` (matrix ``[[r a^2, r q], [a^2, q + r]]``), so its prefix composes."""
    a2 = a * a
    m00, m01, m10, m11 = prefix(_linear_fractional, (r * a2, r * q, a2, q + r),
                                (1.0, 0.0, 0.0, 1.0))  # fmt: skip
    return (m00 * p0 + m01) / (m10 * p0 + m11)


def _affine_system(k: int):
    def compose(x, y):
        # (k*k matrix entries row-major, then k offsets) of ``y after x``, in scalar entries:
        # XLA fuses these into a few loops, where k x k matrix kernels would be a dozen each.
        mx, bx, my, by = x[: k * k], x[k * k :], y[: k * k], y[k * k :]
        m = [sum(my[i * k + j] * mx[j * k + c] for j in range(k)) for i in range(k)
             for c in range(k)]  # fmt: skip
        b = [sum(my[i * k + j] * bx[j] for j in range(k)) + by[i] for i in range(k)]
        return (*m, *b)

    return compose


def affine_system(m, b) -> tuple[jax.Array, ...]:
    """``x_t = M_t x_(t-1) + b_t`` for a state of ``k`` scalars along axis 0, from ``x_(-1) =
    0``; ``m`` the ``k x k`` entries (row-major nested sequences of arrays), ``b`` the ``k``
    offsets. Returns the ``k`` state components."""
    k = len(b)
    entries = tuple(e for row in m for e in row) + tuple(b)
    identity = tuple(float(i == j) for i in range(k) for j in range(k)) + (0.0,) * k
    return prefix(_affine_system(k), entries, identity)[k * k :]
