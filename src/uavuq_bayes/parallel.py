"""Sample batches spread over the machine's cores.

A vmapped solve runs on one JAX device, and XLA's CPU backend gives one device little more than
one core. When the process exposes several CPU devices (:func:`use_host_devices`, which the
CLI calls before JAX starts), :func:`shard_rows` lays the leading
(sample) axis of a batch across them, and a ``jax.jit``-compiled computation over that batch is
partitioned by XLA's SPMD partitioner: each device integrates its own rows, the while loop of an
adaptive solve stopping when the slowest row of any device is done. The results are the same
numbers as on one device. ``jax.shard_map`` would say the same explicitly, but diffrax's
closure-converted vector fields reject the sharded avals it produces (diffrax issue #765).

Only as many devices as there are cores are used: more shards than cores only add overhead.
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

AXIS = "sample"


def use_host_devices(n: int | None = None) -> None:
    """Expose ``n`` (default: one per core) CPU devices to JAX: NUTS chains then run in
    parallel, and :func:`shard_rows` spreads batches over the cores.

    Must run before JAX's first computation; afterwards it has no effect.
    """
    import numpyro

    numpyro.set_host_device_count(n or os.cpu_count() or 1)


def n_shards() -> int:
    """How many devices a batch is spread over: the local devices, at most one per core."""
    return max(1, min(jax.local_device_count(), os.cpu_count() or 1))


def shard_rows(tree):
    """``(tree, n)``: every leaf's leading axis (``n`` rows) spread over :func:`n_shards` devices.

    Rows are padded, by repeating the last, to a multiple of the device count; slice results
    back to ``[:n]``. With one device the tree is returned as it is.
    """
    leaves = jax.tree.leaves(tree)
    if not leaves:
        raise ValueError("shard_rows: empty batch")
    n = int(leaves[0].shape[0])
    if any(leaf.shape[:1] != (n,) for leaf in leaves):
        raise ValueError("shard_rows: every leaf needs the same leading axis")
    d = n_shards()
    if d == 1:
        return tree, n
    pad = -n % d
    if pad:
        tree = jax.tree.map(lambda a: jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)]), tree)
    mesh = Mesh(np.asarray(jax.local_devices()[:d]), (AXIS,))
    return jax.device_put(tree, NamedSharding(mesh, PartitionSpec(AXIS))), n
