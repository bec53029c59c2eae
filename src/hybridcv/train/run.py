"""Train an ensemble of seeds of one spec and turn it into run records (plain dicts, the schema
of :mod:`hybridcv.records`).

A record holds everything needed to reproduce, analyse and reload a run: the spec, the training
config, the seed, the run options, the resolved a_max, per-epoch metrics (index 0 = untrained),
the summary statistics, the initial and final parameters (and those of any checkpoint epoch,
``"checkpoints": {"195": ...}``), wall time, device and library versions, and its status:
``ok``, or ``diverged`` with the epoch (the run met a non-finite loss or parameter;
:func:`hybridcv.records.mark_diverged` says what such a record holds; it keeps only the
checkpoints before that epoch).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.data import DEFAULT_SPLIT, load_dataset
from hybridcv.fock.kernel import resolve_kernel
from hybridcv.models.amax import resolve_a_max
from hybridcv.models.forward import ForwardFn
from hybridcv.models.spec import HybridSpec, Spec
from hybridcv.records import (
    RECORD_VERSION,
    best_val_epoch,
    default_protocol_record,
    device_name,
    mark_diverged,
    record_run_id,
    tree_to_lists,
    versions,
)
from hybridcv.train.loop import Data, TrainConfig, train_ensemble
from hybridcv.train.options import RunOptions


def paper_data(dtype=jnp.float32, split: str = DEFAULT_SPLIT) -> Data:
    """The paper's dataset (docs/method.md §1), split as ``split`` says
    (:data:`hybridcv.data.SPLITS`), as device arrays."""
    ds = load_dataset(split)
    return Data(jnp.asarray(ds.x_train, dtype), jnp.asarray(ds.y_train),
                jnp.asarray(ds.x_val, dtype), jnp.asarray(ds.y_val))


def _seed_slice(tree: Any, i: int) -> Any:
    return jax.tree_util.tree_map(lambda a: a[i], tree)


def train_records(spec: Spec, config: TrainConfig, seeds: list[int],
                  data: Data | None = None, a_max: float | None = None,
                  progress: Callable | None = None, options: RunOptions | None = None,
                  forward: ForwardFn | None = None,
                  param_noise: Callable | None = None,
                  protocol: dict[str, Any] | None = None) -> list[dict]:
    """Train ``seeds`` of ``spec`` as one vmapped ensemble; one record per seed.

    The data are the paper's, split as ``config.split`` says, unless ``data`` is given.
    ``protocol``: what the records say of the protocol the run follows
    (:func:`hybridcv.sweep.study.protocol_record`; default: the one its spec and config match,
    :func:`hybridcv.records.default_protocol_record`). Each record names the kernel that ran
    its circuits (``"native"`` or ``"xla"``; ``null`` for a classical network) and its dtype.

    ``options`` (:class:`~hybridcv.train.options.RunOptions`) are stored in every record and
    enter its run id; the network trains with their forward function (with
    ``config.gradient``) unless ``forward`` is given. Noise-aware training
    (``options.train_noise_bits``) needs its weight-noise hook ``param_noise``
    (:func:`hybridcv.noise.training_noise`). ``progress(epoch, metrics)`` is called after every
    epoch (see :func:`hybridcv.train.loop.train_ensemble`).
    """
    if not seeds:
        raise ValueError("need at least one seed")
    options = RunOptions() if options is None else options
    if options.train_noise_bits is not None and param_noise is None:
        raise ValueError("options.train_noise_bits needs its weight-noise hook: pass "
                         "param_noise=hybridcv.noise.training_noise(bits)")
    data = data or paper_data(split=config.split)
    if isinstance(spec, HybridSpec) and a_max is None:
        a_max = resolve_a_max(spec)
    if forward is None:
        forward = options.forward(spec, a_max, config.gradient)
    t0 = time.perf_counter()
    initial_params, state, metrics, checkpoints = train_ensemble(
        spec, config, data, list(seeds), a_max, progress, forward=forward,
        param_noise=param_noise)
    jax.block_until_ready(state.params)
    wall = time.perf_counter() - t0
    common = {
        "record_version": RECORD_VERSION,
        "spec": spec.to_dict(),
        "train_config": config.to_dict(),
        "a_max": a_max,
        "n_params": spec.n_params,
        "ensemble_size": len(seeds),
        "ensemble_wall_time_s": wall,
        "wall_time_s": wall / len(seeds),
        "device": device_name(),
        "versions": versions(),
        "options": options.to_record(),
        "protocol": dict(protocol) if protocol is not None
        else default_protocol_record(spec.to_dict(), config.to_dict()),
        "kernel": resolve_kernel() if isinstance(spec, HybridSpec) else None,
        "dtype": spec.dtype if isinstance(spec, HybridSpec) else "float32",
        "n_val": int(data.y_val.shape[0]),
    }
    diverged = metrics.pop("diverged_epoch")
    records = []
    for i, seed in enumerate(seeds):
        m = {k: v[i].astype(float).tolist() for k, v in metrics.items()}
        best_epoch, best = best_val_epoch(m["val_acc"])
        rec = {
            **common,
            "seed": int(seed),
            "status": "ok",
            "diverged_epoch": None,
            "metrics": m,
            "max_val_acc": best,
            "argmax_val_epoch": best_epoch,
            "final_val_acc": float(m["val_acc"][-1]),
            "final_train_acc": float(m["train_acc"][-1]),
            "min_trace": float(np.min(m["min_trace"])),
            "initial_params": tree_to_lists(_seed_slice(initial_params, i)),
            "params": tree_to_lists(_seed_slice(state.params, i)),
        }
        if checkpoints:
            kept = {ep: p for ep, p in sorted(checkpoints.items())
                    if diverged[i] < 0 or ep < diverged[i]}
            if kept:
                rec["checkpoints"] = {str(ep): tree_to_lists(_seed_slice(p, i))
                                      for ep, p in kept.items()}
        if diverged[i] >= 0:  # null summaries and metrics from that epoch on: strict JSON
            mark_diverged(rec, int(diverged[i]))
        rec["run_id"] = record_run_id(rec)
        records.append(rec)
    return records
