"""One training step with any optax optimizer: the piece to build your own training loop from.

The project's own trainer (:class:`hybridcv.train.loop.Trainer`) runs whole epochs of the same
step inside one compiled ``lax.scan``, over a vmapped ensemble of seeds; :func:`make_step` is
that step on its own, for a loop written by hand.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import optax

from hybridcv.models.forward_fn import make_forward
from hybridcv.models.network import clip_params
from hybridcv.models.spec import Spec
from hybridcv.train.objective_fn import L1, objective

Step = Callable[[Any, Any, jax.Array, jax.Array], tuple[Any, Any, jax.Array]]


def make_step(spec: Spec, optimizer: optax.GradientTransformation, a_max: float | None = None,
              l1: float = L1, clip: bool = True, l2: float = 0.0,
              kernel: str | None = None) -> Step:
    """A jitted training step ``step(params, opt_state, x, y) -> (params, opt_state, loss)``.

    One gradient step of the objective ``J = mean_i l_i + l1 * (sum |r| + sum |a|)
    + l2 * (sum r^2 + sum a^2)``
    (:func:`hybridcv.train.objective_fn.objective`: cross-entropy, labels ``y`` integer ``(B,)`` or
    one-hot ``(B, C)``, plus the L1 term of docs/method.md §2.6) through the plain forward pass
    of ``spec`` (``a_max=None``: ``spec.a_max``; a hybrid with neither is a ``ValueError``).
    ``optimizer`` is any optax transformation (``opt_state = optimizer.init(params)``); after
    the update every dense kernel and bias is clipped to [-1, 1] as the project's trainer and
    the paper's Keras constraints do (``clip=False`` skips it; the CV-layer parameters are never
    clipped). ``loss`` is ``J`` at the parameters *before* the update. The paper's optimizer is
    :func:`hybridcv.train.loop.make_optimizer` of a default
    :class:`~hybridcv.train.config.TrainConfig` (Adam, lr 1e-3, eps 1e-7). ``kernel`` runs the
    circuit (``None``: the process default).
    """
    fwd = make_forward(spec, a_max, kernel=kernel)  # checks a_max now, not at the first call

    def loss(params, x, y):
        return objective(fwd(params, x, None).probs, y, params, l1, l2=l2)[0]

    @jax.jit
    def step(params, opt_state, x, y):
        value, grads = jax.value_and_grad(loss)(params, x, y)
        updates, opt_state = optimizer.update(grads, opt_state, params)
        params = optax.apply_updates(params, updates)
        return (clip_params(params) if clip else params), opt_state, value

    return step
