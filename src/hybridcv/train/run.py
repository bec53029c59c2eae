"""Train an ensemble of seeds of one spec and turn it into per-run records (plain dicts).

A record holds everything needed to reproduce, analyse and reload a run: the spec, the training
config, the seed, the resolved a_max, per-epoch metrics (index 0 = untrained), the summary
statistics, the initial and final parameters, wall time, device and library versions.
"""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from importlib import metadata
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.data import load_dataset
from hybridcv.models.amax import resolve_a_max
from hybridcv.models.spec import HybridSpec, Spec
from hybridcv.train.loop import Data, TrainConfig, train_ensemble

RECORD_VERSION = 1


def paper_data(dtype=jnp.float32) -> Data:
    """The paper's dataset (paper-spec §1) as device arrays."""
    ds = load_dataset()
    return Data(jnp.asarray(ds.x_train, dtype), jnp.asarray(ds.y_train),
                jnp.asarray(ds.x_val, dtype), jnp.asarray(ds.y_val))


def versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for pkg in ("hybridcv", "jax", "jaxlib", "optax", "numpy", "scikit-learn"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            pass
    return out


def device_name() -> str:
    d = jax.devices()[0]
    return f"{d.platform}:{getattr(d, 'device_kind', d.platform)}"


def tree_to_lists(tree: Any) -> Any:
    """Parameter pytree -> nested lists of floats (JSON)."""
    return jax.tree_util.tree_map(lambda a: np.asarray(a).tolist(), tree)


def tree_from_lists(tree: Any, dtype=np.float32) -> Any:
    """Nested lists (from a record) -> parameter pytree of numpy arrays."""
    if isinstance(tree, dict):
        return {k: tree_from_lists(v, dtype) for k, v in tree.items()}
    if isinstance(tree, list) and tree and isinstance(tree[0], dict):
        return [tree_from_lists(v, dtype) for v in tree]
    return np.asarray(tree, dtype=dtype)


def _seed_slice(tree: Any, i: int) -> Any:
    return jax.tree_util.tree_map(lambda a: a[i], tree)


def train_records(spec: Spec, config: TrainConfig, seeds: list[int],
                  data: Data | None = None, a_max: float | None = None,
                  progress: Callable | None = None, options: dict | None = None,
                  **trainer_kwargs) -> list[dict]:
    """Train ``seeds`` of ``spec`` as one vmapped ensemble; one record per seed.

    ``progress(epoch, metrics)`` is called after every epoch (see :func:`train_ensemble`).
    ``options`` (for example the loss, shots or noise-aware settings of a beyond-the-paper run) is
    stored in every record and enters its run id.
    """
    if not seeds:
        raise ValueError("need at least one seed")
    data = data or paper_data()
    if isinstance(spec, HybridSpec) and a_max is None:
        a_max = resolve_a_max(spec)
    t0 = time.perf_counter()
    initial_params, state, metrics = train_ensemble(spec, config, data, list(seeds), a_max,
                                                    progress, **trainer_kwargs)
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
    }
    if options:
        common["options"] = dict(options)
    from hybridcv.sweep.store import record_run_id

    records = []
    for i, seed in enumerate(seeds):
        m = {k: v[i].astype(float).tolist() for k, v in metrics.items()}
        val = np.asarray(m["val_acc"])
        records.append({
            **common,
            "seed": int(seed),
            "metrics": m,
            "max_val_acc": float(val.max()),
            "argmax_val_epoch": int(val.argmax()),
            "final_val_acc": float(val[-1]),
            "final_train_acc": float(m["train_acc"][-1]),
            "min_trace": float(np.min(m["min_trace"])),
            "initial_params": tree_to_lists(_seed_slice(initial_params, i)),
            "params": tree_to_lists(_seed_slice(state.params, i)),
        })
        records[-1]["run_id"] = record_run_id(records[-1])
    return records
