"""make_step: one jitted training step with any optax optimizer (issue 14, "What to build" 1)."""

from __future__ import annotations

import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from hybridcv.models import ClassicalSpec, HybridSpec, init_params
from hybridcv.train import (
    Data,
    TrainConfig,
    Trainer,
    make_optimizer,
    make_step,
    paper_data,
    training_loss,
)

SPEC = HybridSpec(2, 1, cutoff=4, a_max=0.3)


def _batch(n: int = 16) -> tuple[jax.Array, jax.Array]:
    d = paper_data()
    return d.x_train[:n], d.y_train[:n]


def _flat(tree) -> np.ndarray:
    return np.asarray(jax.flatten_util.ravel_pytree(tree)[0])


def test_one_sgd_step_is_the_gradient_step() -> None:
    """SGD(lr): params' = clip(params - lr * grad J); loss = J(params) before the update."""
    x, y = _batch()
    params = init_params(SPEC, jax.random.PRNGKey(1))
    opt = optax.sgd(0.05)
    step = make_step(SPEC, opt)
    new, _, loss = step(params, opt.init(params), x, y)
    value_and_grad = jax.jit(jax.value_and_grad(training_loss, argnums=1), static_argnums=0)
    value, grads = value_and_grad(SPEC, params, x, y)
    np.testing.assert_allclose(float(loss), float(value), rtol=1e-6)
    want = jax.tree_util.tree_map(lambda p, g: p - 0.05 * g, params, grads)
    np.testing.assert_allclose(_flat(new), _flat(want), rtol=1e-5, atol=1e-6)
    assert np.max(np.abs(_flat(new) - _flat(params))) > 1e-4  # it moved


def test_objective_equals_the_trainers() -> None:
    """training_loss (what make_step descends) is the project trainer's objective."""
    x, y = _batch()
    params = init_params(SPEC, jax.random.PRNGKey(2))
    tr = Trainer(SPEC, TrainConfig(epochs=1, batch_size=16), Data(x, y, x, y))
    got = jax.jit(training_loss, static_argnums=0)(SPEC, params, x, y)
    want = tr.loss(params, x, y, jnp.ones(16), jax.random.PRNGKey(0))[0]
    np.testing.assert_allclose(float(got), float(want), rtol=1e-6)


def test_dense_weights_are_clipped_cv_weights_not() -> None:
    x, y = _batch()
    params = init_params(SPEC, jax.random.PRNGKey(3))
    opt = optax.sgd(50.0)  # far past [-1, 1] in one step
    new, _, _ = make_step(SPEC, opt)(params, opt.init(params), x, y)
    dense = _flat({k: new[k] for k in ("dense_in", "dense_out")})
    assert np.max(np.abs(dense)) == 1.0
    unclipped, _, _ = make_step(SPEC, opt, clip=False)(params, opt.init(params), x, y)
    assert np.max(np.abs(_flat({k: unclipped[k] for k in ("dense_in", "dense_out")}))) > 1.0
    assert np.max(np.abs(_flat(new["cv"]))) > 1.0  # phases on [0, 2pi) stay as they are


def test_adam_steps_lower_the_loss() -> None:
    """The paper's Adam, 30 steps on one batch: the loss falls (hybrid and classical)."""
    x, y = _batch(32)
    for spec in (SPEC, ClassicalSpec(2, 1)):
        opt = make_optimizer(TrainConfig(learning_rate=0.02))
        params = init_params(spec, jax.random.PRNGKey(0))
        state, step = opt.init(params), make_step(spec, opt)
        losses = []
        for _ in range(30):
            params, state, loss = step(params, state, x, y)
            losses.append(float(loss))
        assert losses[-1] < 0.9 * losses[0], (spec.kind, losses[0], losses[-1])


def test_a_hybrid_without_a_max_is_refused_at_once() -> None:
    with pytest.raises(ValueError, match="needs a_max .*resolve_a_max"):
        make_step(HybridSpec(2, 1, cutoff=4), optax.adam(1e-3))
    step = make_step(HybridSpec(2, 1, cutoff=4), optax.sgd(0.1), a_max=0.3)
    x, y = _batch(4)
    params = init_params(SPEC, jax.random.PRNGKey(0))
    assert np.isfinite(float(step(params, optax.sgd(0.1).init(params), x, y)[2]))
