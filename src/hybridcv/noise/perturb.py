"""Perturbing a trained parameter pytree with independent Gaussian noise (paper-spec §8).

``perturb(key, params, sigmas) = params + sigmas * z`` with ``z ~ N(0, 1)`` drawn independently
for every scalar weight (one subkey per leaf, split from ``key`` in leaf order). Nothing is
clipped afterwards: the dense layers' [-1, 1] clip is a training constraint, while the noise
models the hardware's error on the programmed value (as the authors' code does).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp


def standard_normal_like(key: jax.Array, params: Any) -> Any:
    """A pytree like ``params`` of independent ``N(0, 1)`` draws (one subkey per leaf)."""
    leaves, treedef = jax.tree_util.tree_flatten(params)
    keys = jax.random.split(key, len(leaves))
    draws = [jax.random.normal(k, jnp.shape(leaf), jnp.result_type(leaf))
             for k, leaf in zip(keys, leaves, strict=True)]
    return jax.tree_util.tree_unflatten(treedef, draws)


def perturb(key: jax.Array, params: Any, sigmas: Any) -> Any:
    """``params + sigmas * N(0, 1)``: independent Gaussian noise of std ``sigma`` on every weight.

    ``sigmas`` is a pytree with the structure of ``params`` whose leaves broadcast against the
    parameter leaves (a scalar per leaf, as :func:`hybridcv.noise.sigma_tree` gives, or full
    arrays), or a single number for every leaf. Pure: the same key gives the same result, and
    ``sigma = 0`` returns the leaf unchanged (bit for bit).
    """
    z = standard_normal_like(key, params)
    if not isinstance(sigmas, (dict, list, tuple)):
        return jax.tree_util.tree_map(lambda p, n: p + jnp.asarray(sigmas, n.dtype) * n,
                                      params, z)
    return jax.tree_util.tree_map(lambda p, s, n: p + jnp.asarray(s, n.dtype) * n,
                                  params, sigmas, z)
