"""Training: pure loss and step, one epoch as a jit-compiled ``lax.scan``, seeds by ``vmap``.

docs/method.md §4: Adam (lr 1e-3, Keras defaults beta = (0.9, 0.999), eps = 1e-7), batch 32 with
the data reshuffled every epoch from the run's seed (700 samples -> 22 updates, the last one of 28
samples), categorical cross-entropy, L1 (lambda = 0.01) on the CV-layer amplitudes r and a (§2.6),
dense kernels and biases clipped to [-1, 1] after every update. The protocol of the authors'
code (:mod:`hybridcv.protocol`, ``paper-code``) changes the learning rate (5e-3), the
regulariser (L2, ``l2 = 0.1``, no L1) and the data split (``split = "onehot"``).

The last partial batch is padded to full size with zero-weight samples, so every step has one
static shape and the epoch is a single ``lax.scan``; the weighted mean equals the partial batch's
mean exactly. Metrics per epoch come back as arrays:

* ``train_loss``, ``train_acc``: the mean over the epoch's batches (what Keras logs); epoch 0
  = the untrained network on the whole training set (the epoch program run without updates);
* ``val_loss``, ``val_acc``: on the whole validation set after the epoch;
* ``min_trace``: the smallest trace of any state seen in the epoch (truncation diagnostic).

The losses are the cross-entropy only; the L1 term is added to the training objective.

**Divergence.** Every step checks, inside the compiled program, that the objective and the
updated parameters are finite (one reduction over a few hundred numbers); every epoch checks its
metrics. A run that meets a non-finite value is *diverged*: its flag in the run state
(:attr:`RunState.ok`) turns off and from then on its updates are masked, so its parameters stay
the last finite ones while the other seeds of the ensemble train on. :func:`train_ensemble`
reports the epoch at which each run diverged (``-1``: never) and stops early when every run
has. A healthy run computes exactly what it computed before (the masks select the same values).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from hybridcv.models.forward_fn import ForwardFn, make_forward
from hybridcv.models.network import clip_params, init_params
from hybridcv.models.spec import Spec
from hybridcv.train.config import TrainConfig, make_optimizer
from hybridcv.train.objective_fn import cross_entropy, objective


class Data(NamedTuple):
    x_train: jax.Array
    y_train: jax.Array
    x_val: jax.Array
    y_val: jax.Array


class RunState(NamedTuple):
    params: Any
    opt_state: Any
    key: jax.Array
    #: False once the run met a non-finite loss, parameter or metric (it is diverged)
    ok: jax.Array | bool = True


class EpochMetrics(NamedTuple):
    train_loss: jax.Array
    train_acc: jax.Array
    val_loss: jax.Array
    val_acc: jax.Array
    min_trace: jax.Array


class TrainResult(NamedTuple):
    """What :func:`train_ensemble` returns (every array with the seed axis first)."""

    initial_params: Any
    state: RunState
    metrics: dict[str, np.ndarray]
    #: epoch -> parameters after that epoch (``config.checkpoint_epochs`` other than 0, last)
    checkpoints: dict[int, Any]


def all_finite(*trees: Any) -> jax.Array:
    """One boolean: every leaf of every tree is finite."""
    leaves = [jnp.all(jnp.isfinite(x)) for t in trees for x in jax.tree_util.tree_leaves(t)]
    return jnp.all(jnp.stack(leaves)) if leaves else jnp.asarray(True)


class Trainer:
    """Compiled training of one spec: ``init`` a run state from a seed, run ``epoch``\\ s.

    ``a_max`` is the resolved encoding amplitude bound of a hybrid spec (ignored for classical
    ones). ``forward(params, x, key) -> Forward`` is the network's forward function
    (:func:`hybridcv.models.make_forward`: plain, lossy, finite-shot or parameter-shift; default
    the plain one, backpropagated). ``config.gradient`` only records which one the run's driver
    chose: without a ``forward`` it must be ``"autodiff"``. ``param_noise(key, params) ->
    params`` optionally perturbs the parameters the forward pass sees at every training step
    (noise-aware training, :func:`~hybridcv.models.weight_noise.training_noise`); evaluation
    uses the clean parameters.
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
        return RunState(params, self.optimizer.init(params), k_data, all_finite(params))

    def loss(self, params, x, y, w, key) -> tuple[jax.Array, tuple[jax.Array, jax.Array]]:
        """Weighted mean cross-entropy + l1 * (sum|r| + sum|a|); aux: per-sample ce, hit, trace."""
        used = params if self.param_noise is None else self.param_noise(key, params)
        out = self._forward(used, x, key)
        obj, ce = objective(out.probs, y, params, self.config.l1, w, self.config.l2)
        hit = (jnp.argmax(out.probs, axis=-1) == y).astype(ce.dtype)
        return obj, (ce, hit, out.trace)

    def _step(self, carry, batch, update: jax.Array):
        params, opt_state, key, ok = carry
        idx, w = batch
        key, sub = jax.random.split(key)
        x, y = self.data.x_train[idx], self.data.y_train[idx]
        (obj, (ce, hit, tr)), grads = jax.value_and_grad(self.loss, has_aux=True)(
            params, x, y, w, sub)
        updates, new_opt = self.optimizer.update(grads, opt_state, params)
        new_params = clip_params(optax.apply_updates(params, updates))
        # a non-finite objective or update diverges the run: its updates are masked from here on
        ok = ok & jnp.isfinite(obj) & (all_finite(new_params) | ~update)
        # ``update=False`` evaluates the untrained network with the same compiled program
        take = update & ok
        params, opt_state = jax.tree_util.tree_map(
            lambda a, b: jnp.where(take, a, b), (new_params, new_opt), (params, opt_state))
        stats = (jnp.sum(w * ce), jnp.sum(w * hit), jnp.min(jnp.where(w > 0, tr, jnp.inf)))
        return (params, opt_state, key, ok), stats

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
        ok0 = jnp.asarray(state.ok, bool)
        (params, opt_state, key, ok), (ce_sum, hit_sum, tr_min) = jax.lax.scan(
            lambda c, b: self._step(c, b, update), (state.params, state.opt_state, key, ok0),
            (idx, w))
        n = self.data.x_train.shape[0]
        vl, va, vt = self._eval_set(params, self.data.x_val, self.data.y_val)
        metrics = EpochMetrics(jnp.sum(ce_sum) / n, jnp.sum(hit_sum) / n, vl, va,
                               jnp.minimum(jnp.min(tr_min), vt))
        ok = ok & all_finite(metrics)
        key = jnp.where(update, key, state.key)
        return RunState(params, opt_state, key, ok), metrics

    # ---- driving an ensemble -----------------------------------------------------------
    def init(self, seeds: list[int]) -> RunState:
        keys = jnp.stack([jax.random.PRNGKey(int(s)) for s in seeds])
        return jax.vmap(self.init_one)(keys)

    def evaluate(self, state: RunState) -> EpochMetrics:
        """Metrics of every seed's current parameters (whole training and validation sets),
        from the epoch program run without updates (no second compilation)."""
        return self._epoch(state, jnp.asarray(False))[1]

    def evaluate_state(self, state: RunState) -> tuple[RunState, EpochMetrics]:
        """:meth:`evaluate`, and the state with :attr:`RunState.ok` off for every seed whose
        current network is already non-finite (diverged before any update)."""
        checked, metrics = self._epoch(state, jnp.asarray(False))
        return state._replace(ok=checked.ok), metrics

    def epoch(self, state: RunState) -> tuple[RunState, EpochMetrics]:
        """One compiled epoch for every seed of the ensemble at once."""
        return self._epoch(state, jnp.asarray(True))

    def fit(self, seeds: list[int], progress: Callable | None = None) -> TrainResult:
        """Train every seed of ``seeds`` for ``config.epochs`` epochs as one vmapped program
        (:func:`train_ensemble` describes what it returns)."""
        state = self.init(list(seeds))
        initial_params = state.params
        state, m0 = self.evaluate_state(state)
        history = [m0]
        diverged = np.where(np.asarray(state.ok), -1, 0)
        keep = set(self.config.checkpoint_epochs) - {0, self.config.epochs}
        checkpoints = {}
        for ep in range(1, self.config.epochs + 1):
            if (diverged >= 0).all():
                break
            state, m = self.epoch(state)
            history.append(m)
            ok = np.asarray(state.ok)
            diverged = np.where((diverged < 0) & ~ok, ep, diverged)
            if ep in keep:
                checkpoints[ep] = state.params
            if progress is not None:
                progress(ep, EpochMetrics(*(np.asarray(v) for v in m)))
        stacked = {f: np.stack([np.asarray(getattr(h, f)) for h in history], axis=1)
                   for f in EpochMetrics._fields}
        missing = self.config.epochs + 1 - len(history)
        if missing:
            stacked = {f: np.concatenate([v, np.full((v.shape[0], missing), np.nan, v.dtype)], 1)
                       for f, v in stacked.items()}
            if progress is not None:
                progress(self.config.epochs, EpochMetrics(*(v[:, -1] for v in stacked.values())))
        stacked["diverged_epoch"] = diverged
        return TrainResult(initial_params, state, stacked, checkpoints)


def train_ensemble(spec: Spec, config: TrainConfig, data: Data, seeds: list[int],
                   a_max: float | None = None, progress: Callable | None = None,
                   forward: ForwardFn | None = None, param_noise: Callable | None = None
                   ) -> TrainResult:
    """Train one vmapped program over ``seeds`` (``forward``, ``param_noise``: see
    :class:`Trainer`).

    Returns a :class:`TrainResult`: the initial parameters, the final run state, the metrics
    (arrays of shape ``(n_seeds, epochs + 1)``, index 0 = untrained) and the parameters after
    each of ``config.checkpoint_epochs`` other than 0 and the last. The metrics hold
    ``"diverged_epoch"`` too, of shape ``(n_seeds,)``: the first epoch at which a run met a
    non-finite value (``-1``: never; the metrics of a diverged run from that epoch on are not
    meaningful). When every run has diverged the remaining epochs are skipped (their metrics are
    NaN, their checkpoints absent). ``progress(epoch,
    metrics)`` is called after each epoch with that epoch's metrics (numpy, one value per
    seed)."""
    return Trainer(spec, config, data, a_max, forward=forward,
                   param_noise=param_noise).fit(seeds, progress)
