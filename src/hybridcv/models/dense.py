"""Clipped dense layers (Keras ``Dense`` with ``clip(-1, 1)`` kernel and bias constraints)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

CLIP = 1.0


def glorot_uniform(key: jax.Array, fan_in: int, fan_out: int, dtype=jnp.float32) -> jax.Array:
    """Keras' default kernel initialiser: U(-l, l) with ``l = sqrt(6 / (fan_in + fan_out))``."""
    lim = jnp.sqrt(6.0 / (fan_in + fan_out)).astype(dtype)
    return jax.random.uniform(key, (fan_in, fan_out), dtype, -lim, lim)


def init_dense(key: jax.Array, fan_in: int, fan_out: int, dtype=jnp.float32) -> dict:
    """``{"kernel": (fan_in, fan_out) Glorot-uniform, "bias": zeros}``."""
    return {"kernel": glorot_uniform(key, fan_in, fan_out, dtype),
            "bias": jnp.zeros((fan_out,), dtype)}


def dense(p: dict, x: jax.Array) -> jax.Array:
    """``x @ kernel + bias``."""
    return x @ p["kernel"] + p["bias"]


def clip_dense(p: dict) -> dict:
    """Project kernel and bias onto [-1, 1] (applied after every optimiser update, as Keras
    constraints are)."""
    return jax.tree_util.tree_map(lambda a: jnp.clip(a, -CLIP, CLIP), p)
