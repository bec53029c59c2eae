"""The hybrid quantum-classical network (paper-spec §2): parameters and forward pass.

``x (B, 8) -> Dense(5M, linear) -> sigmoid scaling [a_max, 2pi, a_max, 2pi, 2pi] per mode ->
encoding S(r, phi_r), D(a, phi_a), K(kappa) per mode (order configurable) -> L CV layers ->
<x_k> per mode (hbar = 2, not renormalised) -> Dense(4) -> softmax``.

Parameters are a plain pytree::

    {"dense_in": {"kernel": (8, 5M), "bias": (5M,)},
     "cv": {"theta_1": (L, K), ..., "k": (L, M)},      # PennyLane CVNeuralNetLayers shapes
     "dense_out": {"kernel": (M, 4), "bias": (4,)}}
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock import gates, measure
from hybridcv.fock.circuit import apply_gates, cv_layer_gates, product_ket
from hybridcv.models.dense import init_dense
from hybridcv.models.spec import HybridSpec

CV_NAMES = ("theta_1", "phi_1", "varphi_1", "r", "phi_r",
            "theta_2", "phi_2", "varphi_2", "a", "phi_a", "k")
AMPLITUDE_NAMES = ("r", "a")
TWO_PI = 2.0 * np.pi
# per-mode encoding features, mode-major: (r_S, phi_S, a_D, phi_D, kappa) (paper-spec §2.2)
ENCODING_SCALE_KINDS = ("amp", "phase", "amp", "phase", "phase")


def cv_shapes(modes: int, layers: int) -> dict[str, tuple[int, int]]:
    """PennyLane ``CVNeuralNetLayers`` weight shapes: (L, K) for interferometer angles, K =
    M(M-1)/2, and (L, M) for everything else."""
    k = modes * (modes - 1) // 2
    return {n: (layers, k if n in ("theta_1", "phi_1", "theta_2", "phi_2") else modes)
            for n in CV_NAMES}


class Forward(NamedTuple):
    """Outputs of a forward pass: ``probs (B, 4)``, homodyne ``xq (B, M)``, ``trace (B,)``."""

    probs: jax.Array
    xq: jax.Array
    trace: jax.Array


def init_hybrid(spec: HybridSpec, key: jax.Array, a_max: float) -> dict:
    """Initial parameters (paper-spec §2.5): Glorot-uniform dense kernels, zero biases;
    CV amplitudes r, a uniform on [0, a_max] (or the constant a_max); every phase, angle and
    Kerr k uniform on [0, 2pi]."""
    k_in, k_out, k_cv = jax.random.split(key, 3)
    rdt = gates.real_dtype(spec.dtype)
    m = spec.modes
    cv = {}
    for name, k in zip(CV_NAMES, jax.random.split(k_cv, len(CV_NAMES)), strict=True):
        shape = cv_shapes(m, spec.layers)[name]
        if name in AMPLITUDE_NAMES:
            if spec.amplitude_init == "constant":
                cv[name] = jnp.full(shape, a_max, rdt)
            else:
                cv[name] = jax.random.uniform(k, shape, rdt, 0.0, a_max)
        else:
            cv[name] = jax.random.uniform(k, shape, rdt, 0.0, TWO_PI)
    return {
        "dense_in": init_dense(k_in, spec.n_in, 5 * m, rdt),
        "cv": cv,
        "dense_out": init_dense(k_out, m, spec.n_out, rdt),
    }


def encoding_scale(spec: HybridSpec, a_max: float) -> np.ndarray:
    """Scale vector applied after the sigmoid, length 5M, in the order the encoder reads it.

    Mode-major ``[a_max, 2pi, a_max, 2pi, 2pi] * M`` (paper, A4). With
    ``legacy_block_scaling`` the authors' quirk: five contiguous blocks of M scaled
    ``[a_max, 2pi, a_max, 2pi, 2pi]`` but read mode-major (equal only for M = 1).
    """
    per = np.array([a_max if k == "amp" else TWO_PI for k in ENCODING_SCALE_KINDS])
    if spec.legacy_block_scaling:
        return np.repeat(per, spec.modes)
    return np.tile(per, spec.modes)


def encode(spec: HybridSpec, params: dict, x: jax.Array, a_max: float) -> jax.Array:
    """Input layer and sigmoid scaling: ``(B, 8) -> (B, M, 5)`` gate parameters
    ``(r_S, phi_S, a_D, phi_D, kappa)`` per mode."""
    y = x @ params["dense_in"]["kernel"] + params["dense_in"]["bias"]
    scale = jnp.asarray(encoding_scale(spec, a_max), y.dtype)
    return (jax.nn.sigmoid(y) * scale).reshape(y.shape[0], spec.modes, 5)


def encoded_kets(spec: HybridSpec, enc: jax.Array) -> jax.Array:
    """Per-mode kets after the encoding gates on the vacuum, ``(B, M, D)``.

    Only the vacuum column of the first gate is needed: ``S|0>`` (squeezed vacuum) or ``D|0>``
    (coherent state), then the second gate's matrix, then the Kerr phase.
    """
    d, dt = spec.cutoff, spec.dtype
    r_s, phi_s, a_d, phi_d, kappa = (enc[..., i] for i in range(5))
    if spec.encoding_order == "SDK":
        psi = gates.squeezed_vacuum(r_s, phi_s, d, dt)
        second = gates.displacement(a_d, phi_d, d, dt)
    else:
        psi = gates.coherent_column(a_d, phi_d, d, dt)
        second = gates.squeezing(r_s, phi_s, d, dt)
    psi = jnp.einsum("bmij,bmj->bmi", second, psi)
    return psi * gates.kerr_diag(kappa, d, dt)


def cv_layers(spec: HybridSpec, cv: dict, state: jax.Array, layout: str = "ket",
              after_layer=None, kernel: str | None = None) -> jax.Array:
    """Apply the L CV layers (PennyLane CVNeuralNetLayers order) to a batched state.

    ``layout``: ``"ket"`` or ``"dm"``; ``after_layer(state)`` is an optional channel after each
    layer (photon loss). Without one, all L layers are a single gate sequence (one call of the
    native kernel); ``kernel`` as in :func:`hybridcv.fock.circuit.apply_gates`."""
    wires = tuple(range(spec.modes))
    layer_gates = [cv_layer_gates({n: cv[n][layer] for n in CV_NAMES}, wires, spec.cutoff,
                                  spec.dtype) for layer in range(spec.layers)]
    if after_layer is None:
        return apply_gates(state, [g for gs in layer_gates for g in gs], layout, kernel)
    for gs in layer_gates:
        state = after_layer(apply_gates(state, gs, layout, kernel))
    return state


def readout(params: dict, xq: jax.Array, trace: jax.Array) -> Forward:
    """The output layer on the homodyne readout: ``softmax(<x> W + b)``, with ``<x>`` and the
    trace passed through."""
    logits = xq @ params["dense_out"]["kernel"] + params["dense_out"]["bias"]
    return Forward(jax.nn.softmax(logits, axis=-1), xq, trace)


def hybrid_forward(spec: HybridSpec, params: dict, x: jax.Array, a_max: float) -> Forward:
    """Forward pass on a batch ``x (B, n_in)``; pure-state Fock simulation at ``spec.cutoff``."""
    enc = encode(spec, params, x, a_max)
    kets = encoded_kets(spec, enc)
    ket = product_ket([kets[:, w] for w in range(spec.modes)])
    ket = cv_layers(spec, params["cv"], ket)
    return readout(params, measure.quad_x_all(ket), measure.trace(ket))
