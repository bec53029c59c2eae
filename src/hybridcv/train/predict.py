"""Predictions of a stored run (record) on the paper's data: probabilities per sample."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.models.network import forward
from hybridcv.models.spec import spec_from_dict
from hybridcv.train.run import tree_from_lists


def record_params(record: dict[str, Any], which: str = "params") -> Any:
    """The final (``"params"``) or untrained (``"initial_params"``) parameters of a record."""
    if which not in record:
        raise ValueError(f"record {record.get('run_id', '?')} has no {which!r}")
    return jax.tree_util.tree_map(jnp.asarray, tree_from_lists(record[which]))


def predict_probs(record: dict[str, Any], x: np.ndarray, which: str = "params") -> np.ndarray:
    """Softmax outputs ``(N, 4)`` of the record's network on ``x (N, 8)``."""
    spec = spec_from_dict(record["spec"])
    params = record_params(record, which)
    fn = jax.jit(lambda p, xx: forward(spec, p, xx, record.get("a_max")).probs)
    return np.asarray(fn(params, jnp.asarray(x, jnp.float32)))
