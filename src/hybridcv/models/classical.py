"""The parameter-matched classical network (docs/method.md §3).

Widths ``8 -> 5M -> h0 -> ... -> 4`` from the authors' layer-matching rule; every layer's kernel
and bias clipped to [-1, 1]; ReLU on the hidden layers (and on the input layer unless
``input_activation="linear"``, A13); softmax output. Parameters: ``{"dense": [layer, ...]}``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hybridcv.models.dense import dense, init_dense
from hybridcv.models.hybrid import Forward
from hybridcv.models.spec import ClassicalSpec


def init_classical(spec: ClassicalSpec, key: jax.Array) -> dict:
    """Glorot-uniform kernels and zero biases for every layer of ``spec.widths``."""
    w = spec.widths
    keys = jax.random.split(key, len(w) - 1)
    return {"dense": [init_dense(k, a, b) for k, a, b in zip(keys, w[:-1], w[1:], strict=True)]}


def classical_forward(spec: ClassicalSpec, params: dict, x: jax.Array) -> Forward:
    """Forward pass; ``xq`` holds the last hidden activations, ``trace`` is all ones."""
    layers = params["dense"]
    h = x
    for i, p in enumerate(layers[:-1]):
        h = dense(p, h)
        if i > 0 or spec.input_activation == "relu":
            h = jax.nn.relu(h)
    logits = dense(layers[-1], h)
    return Forward(jax.nn.softmax(logits, axis=-1), h, jnp.ones(x.shape[0], x.dtype))
