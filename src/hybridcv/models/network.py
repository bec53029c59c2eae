"""One interface over both kinds of network: init, the plain forward pass, clipping,
regularisation."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from hybridcv.models.classical import classical_forward, init_classical
from hybridcv.models.dense import clip_dense
from hybridcv.models.hybrid import Forward, hybrid_forward, init_hybrid
from hybridcv.models.spec import HybridSpec, Spec
from hybridcv.models.vocab import AMPLITUDE_NAMES


def init_params(spec: Spec, key: jax.Array, a_max: float | None = None) -> dict:
    """Initial parameters for ``spec`` from a PRNG key (hybrid nets need the resolved a_max)."""
    if isinstance(spec, HybridSpec):
        if a_max is None:
            raise ValueError("a hybrid network needs a resolved a_max (see resolve_a_max)")
        return init_hybrid(spec, key, a_max)
    return init_classical(spec, key)


def forward(spec: Spec, params: dict, x: jax.Array, a_max: float | None = None) -> Forward:
    """``Forward(probs, xq, trace)`` for a batch ``x (B, n_in)``."""
    if isinstance(spec, HybridSpec):
        return hybrid_forward(spec, params, x, a_max)
    return classical_forward(spec, params, x)


def clip_params(params: dict) -> dict:
    """Clip every dense kernel and bias to [-1, 1]; CV-layer parameters stay unconstrained."""
    out = dict(params)
    for key in ("dense_in", "dense_out"):
        if key in out:
            out[key] = clip_dense(out[key])
    if "dense" in out:
        out["dense"] = [clip_dense(p) for p in out["dense"]]
    return out


def l1_amplitudes(params: dict) -> jax.Array:
    """``sum |r| + sum |a|`` over the CV layers (docs/method.md §2.6); 0 for classical nets."""
    cv = params.get("cv")
    if cv is None:
        return jnp.zeros(())
    return sum(jnp.sum(jnp.abs(cv[n])) for n in AMPLITUDE_NAMES)

