"""The training objective (docs/method.md §4): categorical cross-entropy on the softmax outputs,
plus the L1 penalty on the CV-layer amplitudes (§2.6) and, under the authors' code protocol, the
L2 penalty instead (Keras ``regularizers.L2(0.1)``, docs/method.md §12).

Labels come in either form: integer class indices ``(B,)`` (how :mod:`hybridcv.data` keeps
them) or one-hot rows ``(B, C)`` (:func:`hybridcv.data.one_hot`, Keras' ``to_categorical``);
both give the same numbers.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.models.network import forward, l1_amplitudes, l2_amplitudes
from hybridcv.models.spec import Spec

#: Keras clips probabilities to [eps, 1 - eps] inside the cross-entropy
EPS_PROB = 1e-7
#: the paper's L1 weight on the CV-layer amplitudes (docs/method.md §2.6)
L1 = 0.01


def _check_labels(probs: jax.Array, labels: jax.Array) -> bool:
    """True for one-hot rows, False for integer indices; ``ValueError`` for anything else."""
    if probs.ndim != 2:
        raise ValueError(f"probs must have shape (batch, n_classes), got {tuple(probs.shape)}")
    b, c = probs.shape
    if labels.shape == (b,) and jnp.issubdtype(labels.dtype, jnp.integer):
        if not isinstance(labels, jax.core.Tracer) and b:
            values = np.asarray(labels)  # concrete: no JAX op (inside a trace it would trace)
            lo, hi = int(values.min()), int(values.max())
            if lo < 0 or hi >= c:
                raise ValueError(f"labels must lie in [0, {c}), got range [{lo}, {hi}]")
        return False
    if labels.shape == (b, c) and jnp.issubdtype(labels.dtype, jnp.floating):
        return True
    raise ValueError(f"labels must be integer class indices of shape ({b},) or one-hot float "
                     f"rows of shape ({b}, {c}) for probs of shape {(b, c)}; got shape "
                     f"{tuple(labels.shape)}, dtype {labels.dtype}")


def cross_entropy(probs: jax.Array, labels: jax.Array) -> jax.Array:
    """Per-sample categorical cross-entropy, shape ``(B,)`` (not averaged):
    ``l_i = -sum_c y_ic log p~_ic`` with ``p~ = clip(p, 1e-7, 1 - 1e-7)`` as Keras does.

    ``probs``: softmax outputs ``(B, C)``. ``labels``: integer class indices ``(B,)`` (then
    ``l_i = -log p~_i[label_i]``) or one-hot (or any probability) rows ``(B, C)`` of floats,
    e.g. :func:`hybridcv.data.one_hot`; the two forms give identical losses. The batch loss
    of training is the mean, :func:`objective`. ``ValueError`` naming the shapes for any other
    labels, and for integer labels outside ``[0, C)`` (when they are concrete values).
    """
    probs, labels = jnp.asarray(probs), jnp.asarray(labels)
    p = jnp.clip(probs, EPS_PROB, 1.0 - EPS_PROB)
    if _check_labels(probs, labels):
        return -jnp.sum(labels.astype(p.dtype) * jnp.log(p), axis=-1)
    return -jnp.log(jnp.take_along_axis(p, labels[:, None], axis=1)[:, 0])


def objective(probs: jax.Array, labels: jax.Array, params: Any, l1: float = L1,
              weights: jax.Array | None = None, l2: float = 0.0
              ) -> tuple[jax.Array, jax.Array]:
    """The training objective of a batch and its per-sample cross-entropies ``(B,)``:

    ``J = sum_i w_i l_i / sum_i w_i + l1 * (sum |r| + sum |a|) + l2 * (sum r^2 + sum a^2)``

    with ``l_i`` = :func:`cross_entropy` (labels in either form), ``w_i = 1`` unless
    ``weights (B,)`` are given (training pads its last partial batch with zero weights), and
    the L1 and L2 terms over the CV-layer amplitudes of ``params`` (0 for a classical network;
    Keras adds a layer's regularisation losses to every batch's mean loss in the same way).
    A zero weight adds no term (the program of a run without L2 is unchanged)."""
    ce = cross_entropy(probs, labels)
    mean = jnp.mean(ce) if weights is None else jnp.sum(weights * ce) / jnp.sum(weights)
    obj = mean + l1 * l1_amplitudes(params)
    if l2:
        obj = obj + l2 * l2_amplitudes(params)
    return obj, ce


def training_loss(spec: Spec, params: Any, x: jax.Array, labels: jax.Array,
                  a_max: float | None = None, l1: float = L1) -> jax.Array:
    """The scalar objective :func:`objective` of the network ``spec``/``params`` on a batch
    ``x (B, n_in)`` with ``labels`` (integer ``(B,)`` or one-hot ``(B, C)``), through the plain
    forward pass (:func:`hybridcv.models.forward`; ``a_max=None`` takes ``spec.a_max``).
    Differentiable: ``jax.grad(training_loss, argnums=1)``."""
    return objective(forward(spec, params, x, a_max).probs, labels, params, l1)[0]
