"""Training: pure loss and step, one epoch as a jit-compiled ``lax.scan``, seeds by ``vmap``.

docs/method.md §4: Adam (lr 1e-3, Keras defaults beta = (0.9, 0.999), eps = 1e-7), batch 32 with
the data reshuffled every epoch from the run's seed (700 samples -> 22 updates, the last one of 28
samples), categorical cross-entropy, L1 (lambda = 0.01) on the CV-layer amplitudes r and a (§2.6),
dense kernels and biases clipped to [-1, 1] after every update.

The last partial batch is padded to full size with zero-weight samples, so every step has one
static shape and the epoch is a single ``lax.scan``; the weighted mean equals the partial batch's
mean exactly. Metrics per epoch come back as arrays:

* ``train_loss``, ``train_acc``: the mean over the epoch's batches (what Keras logs); epoch 0
  = the untrained network on the whole training set (the epoch program run without updates);
* ``val_loss``, ``val_acc``: on the whole validation set after the epoch;
* ``min_trace``: the smallest trace of any state seen in the epoch (truncation diagnostic).

The losses are the cross-entropy only; the L1 term is added to the training objective.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hybridcv.fock.validate import check_positive_int
from hybridcv.models.forward import GRADIENTS, ForwardFn, make_forward
from hybridcv.models.network import clip_params, init_params, l1_amplitudes
from hybridcv.models.spec import Spec

EPS_PROB = 1e-7  # Keras clips probabilities to [eps, 1 - eps] inside the cross-entropy


@dataclass(frozen=True)
class TrainConfig:
    """Training settings (docs/method.md §4; all configurable)."""

    epochs: int = 200
    batch_size: int = 32
    learning_rate: float = 1e-3
    l1: float = 0.01
    adam_eps: float = 1e-7
    #: "autodiff" (backprop through the simulation) or "parameter_shift" (the quantum layer's
    #: gradient from shifted circuits only, as on hardware; hybridcv.models.param_shift): which
    #: forward function the run's driver builds (:func:`hybridcv.models.make_forward`)
    gradient: str = "autodiff"

    def __post_init__(self) -> None:
        if self.gradient not in GRADIENTS:
            raise ValueError(f"gradient {self.gradient!r} not in {list(GRADIENTS)}")
        check_positive_int("epochs", self.epochs)
        check_positive_int("batch_size", self.batch_size)
        for name in ("learning_rate", "adam_eps"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not (isinstance(self.l1, (int, float)) and math.isfinite(self.l1) and self.l1 >= 0):
            raise ValueError(f"l1 must be a finite number >= 0, got {self.l1!r}")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        if d["gradient"] == "autodiff":  # the default stays out: existing run ids are unchanged
            del d["gradient"]
        return d

    def for_kind(self, kind: str) -> TrainConfig:
        """The settings that apply to a network of ``kind``: the gradient method concerns the
        quantum layer, so a classical network trains by backpropagation (and keeps the run id
        of a plain run) whatever a study's ``gradient`` says."""
        return self if kind == "hybrid" else replace(self, gradient="autodiff")


class Data(NamedTuple):
    x_train: jax.Array
    y_train: jax.Array
    x_val: jax.Array
    y_val: jax.Array


class RunState(NamedTuple):
    params: Any
    opt_state: Any
    key: jax.Array


class EpochMetrics(NamedTuple):
    train_loss: jax.Array
    train_acc: jax.Array
    val_loss: jax.Array
    val_acc: jax.Array
    min_trace: jax.Array


def cross_entropy(probs: jax.Array, labels: jax.Array) -> jax.Array:
    """Per-sample categorical cross-entropy ``-log p[label]`` (probabilities clipped to
    [1e-7, 1 - 1e-7] as Keras does)."""
    p = jnp.clip(probs, EPS_PROB, 1.0 - EPS_PROB)
    return -jnp.log(jnp.take_along_axis(p, labels[:, None], axis=1)[:, 0])


def make_optimizer(config: TrainConfig) -> optax.GradientTransformation:
    return optax.adam(config.learning_rate, b1=0.9, b2=0.999, eps=config.adam_eps)


class Trainer:
    """Compiled training of one spec: ``init`` a run state from a seed, run ``epoch``\\ s.

    ``a_max`` is the resolved encoding amplitude bound of a hybrid spec (ignored for classical
    ones). ``forward(params, x, key) -> Forward`` is the network's forward function
    (:func:`hybridcv.models.make_forward`: plain, lossy, finite-shot or parameter-shift; default
    the plain one, backpropagated). ``config.gradient`` only records which one the run's driver
    chose: without a ``forward`` it must be ``"autodiff"``. ``param_noise(key, params) ->
    params`` optionally perturbs the parameters the forward pass sees at every training step
    (noise-aware training, :func:`hybridcv.noise.training_noise`); evaluation uses the clean
    parameters.
    """

    def __init__(self, spec: Spec, config: TrainConfig, data: Data, a_max: float | None = None,
                 forward: ForwardFn | None = None, param_noise: Callable | None = None):
        self.spec, self.config, self.data, self.a_max = spec, config, data, a_max
        self.optimizer = make_optimizer(config)
        self.param_noise = param_noise
        if forward is None:
            if config.gradient != "autodiff":
                raise ValueError(f"config.gradient={config.gradient!r}: pass its forward "
                                 f"function, make_forward(spec, a_max, gradient="
                                 f"{config.gradient!r})")
            forward = make_forward(spec, a_max)
        self._forward = forward
        n = int(data.x_train.shape[0])
        self.n_steps = -(-n // config.batch_size)
        self._epoch = jax.jit(jax.vmap(self._epoch_one, in_axes=(0, None)))

    # ---- pure pieces -------------------------------------------------------------------
    def init_one(self, seed_key: jax.Array) -> RunState:
        k_init, k_data = jax.random.split(seed_key)
        params = init_params(self.spec, k_init, self.a_max)
        return RunState(params, self.optimizer.init(params), k_data)

    def loss(self, params, x, y, w, key) -> tuple[jax.Array, tuple[jax.Array, jax.Array]]:
        """Weighted mean cross-entropy + l1 * (sum|r| + sum|a|); aux: per-sample ce, hit, trace."""
        used = params if self.param_noise is None else self.param_noise(key, params)
        out = self._forward(used, x, key)
        ce = cross_entropy(out.probs, y)
        obj = jnp.sum(w * ce) / jnp.sum(w) + self.config.l1 * l1_amplitudes(params)
        hit = (jnp.argmax(out.probs, axis=-1) == y).astype(ce.dtype)
        return obj, (ce, hit, out.trace)

    def _step(self, carry, batch, update: jax.Array):
        params, opt_state, key = carry
        idx, w = batch
        key, sub = jax.random.split(key)
        x, y = self.data.x_train[idx], self.data.y_train[idx]
        (_, (ce, hit, tr)), grads = jax.value_and_grad(self.loss, has_aux=True)(
            params, x, y, w, sub)
        updates, new_opt = self.optimizer.update(grads, opt_state, params)
        new_params = clip_params(optax.apply_updates(params, updates))
        # ``update=False`` evaluates the untrained network with the same compiled program
        params, opt_state = jax.tree_util.tree_map(
            lambda a, b: jnp.where(update, a, b), (new_params, new_opt), (params, opt_state))
        stats = (jnp.sum(w * ce), jnp.sum(w * hit), jnp.min(jnp.where(w > 0, tr, jnp.inf)))
        return (params, opt_state, key), stats

    def _batches(self, key) -> tuple[jax.Array, jax.Array]:
        n, bs = self.data.x_train.shape[0], self.config.batch_size
        perm = jax.random.permutation(key, n)
        pad = self.n_steps * bs - n
        idx = jnp.concatenate([perm, jnp.zeros((pad,), perm.dtype)])
        w = jnp.concatenate([jnp.ones((n,)), jnp.zeros((pad,))]).astype(self.data.x_train.dtype)
        return idx.reshape(self.n_steps, bs), w.reshape(self.n_steps, bs)

    def _eval_set(self, params, x, y) -> tuple[jax.Array, jax.Array, jax.Array]:
        out = self._forward(params, x, jax.random.PRNGKey(0))
        ce = cross_entropy(out.probs, y)
        acc = jnp.mean((jnp.argmax(out.probs, -1) == y).astype(ce.dtype))
        return jnp.mean(ce), acc, jnp.min(out.trace)

    def _epoch_one(self, state: RunState, update: jax.Array) -> tuple[RunState, EpochMetrics]:
        key, k_perm = jax.random.split(state.key)
        idx, w = self._batches(k_perm)
        (params, opt_state, key), (ce_sum, hit_sum, tr_min) = jax.lax.scan(
            lambda c, b: self._step(c, b, update), (state.params, state.opt_state, key), (idx, w))
        n = self.data.x_train.shape[0]
        vl, va, vt = self._eval_set(params, self.data.x_val, self.data.y_val)
        metrics = EpochMetrics(jnp.sum(ce_sum) / n, jnp.sum(hit_sum) / n, vl, va,
                               jnp.minimum(jnp.min(tr_min), vt))
        key = jnp.where(update, key, state.key)
        return RunState(params, opt_state, key), metrics

    # ---- driving an ensemble -----------------------------------------------------------
    def init(self, seeds: list[int]) -> RunState:
        keys = jnp.stack([jax.random.PRNGKey(int(s)) for s in seeds])
        return jax.vmap(self.init_one)(keys)

    def evaluate(self, state: RunState) -> EpochMetrics:
        """Metrics of every seed's current parameters (whole training and validation sets),
        from the epoch program run without updates (no second compilation)."""
        return self._epoch(state, jnp.asarray(False))[1]

    def epoch(self, state: RunState) -> tuple[RunState, EpochMetrics]:
        """One compiled epoch for every seed of the ensemble at once."""
        return self._epoch(state, jnp.asarray(True))


def train_ensemble(spec: Spec, config: TrainConfig, data: Data, seeds: list[int],
                   a_max: float | None = None, progress: Callable | None = None,
                   forward: ForwardFn | None = None, param_noise: Callable | None = None
                   ) -> tuple[Any, RunState, dict[str, np.ndarray]]:
    """Train one vmapped program over ``seeds`` (``forward``, ``param_noise``: see
    :class:`Trainer`).

    Returns the initial parameters, the final run state and the metrics, arrays of shape
    ``(n_seeds, epochs + 1)`` (index 0 = untrained). ``progress(epoch, metrics)`` is called after
    each epoch with that epoch's metrics (numpy, one value per seed)."""
    trainer = Trainer(spec, config, data, a_max, forward=forward, param_noise=param_noise)
    state = trainer.init(list(seeds))
    initial_params = state.params
    history = [trainer.evaluate(state)]
    for ep in range(1, config.epochs + 1):
        state, m = trainer.epoch(state)
        history.append(m)
        if progress is not None:
            progress(ep, EpochMetrics(*(np.asarray(v) for v in m)))
    stacked = {f: np.stack([np.asarray(getattr(h, f)) for h in history], axis=1)
               for f in EpochMetrics._fields}
    return initial_params, state, stacked
