"""Predictions of a stored run (record) on the paper's data: probabilities per sample."""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.models.lossy import forward_for
from hybridcv.models.spec import spec_from_dict
from hybridcv.train.run import tree_from_lists


def record_params(record: dict[str, Any], which: str = "params") -> Any:
    """The final (``"params"``) or untrained (``"initial_params"``) parameters of a record."""
    if which not in record:
        raise ValueError(f"record {record.get('run_id', '?')} has no {which!r}")
    return jax.tree_util.tree_map(jnp.asarray, tree_from_lists(record[which]))


def predict_probs(record: dict[str, Any], x: np.ndarray, which: str = "params",
                  key: jax.Array | None = None) -> np.ndarray:
    """Softmax outputs ``(N, 4)`` of the record's network on ``x (N, 8)``.

    The network is the one the run was trained and validated with: a record's beyond-the-paper
    ``options`` (photon loss after each layer, detector efficiency, an N-shot readout) enter the
    forward pass (:func:`hybridcv.models.lossy.forward_for`); noise-aware training's weight
    noise is a training device and is not applied. ``key`` draws the shot noise (default
    ``PRNGKey(0)``, so repeated calls agree)."""
    spec = spec_from_dict(record["spec"])
    params = record_params(record, which)
    fwd = forward_for(spec, record.get("a_max"), record.get("options"))
    key = jax.random.PRNGKey(0) if key is None else key
    fn = jax.jit(lambda p, xx, k: fwd(p, xx, k).probs)
    return np.asarray(fn(params, jnp.asarray(x, jnp.float32), key))
