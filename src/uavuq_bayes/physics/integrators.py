"""The fixed-step integrator the package's hand-written solvers share: pure JAX."""

from __future__ import annotations

from collections.abc import Callable

import jax


def rk4_step(f: Callable[[jax.Array], jax.Array], y: jax.Array, h) -> jax.Array:
    """One classical Runge-Kutta step of ``y' = f(y)`` over ``h``."""
    k1 = f(y)
    k2 = f(y + 0.5 * h * k1)
    k3 = f(y + 0.5 * h * k2)
    k4 = f(y + h * k3)
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
