"""The hybrid quantum-classical network (docs/method.md §2): its parameters and its forward
pass — the one quantum forward pass of the package.

``x (B, 8) -> Dense(5M, linear) -> sigmoid scaling [a_max, 2pi, a_max, 2pi, 2pi] per mode ->
encoding S(r, phi_r), D(a, phi_a), K(kappa) per mode (order configurable) -> L CV layers ->
<x_k> per mode (hbar = 2, not renormalised) -> Dense(4) -> softmax``.

Parameters are a plain pytree::

    {"dense_in": {"kernel": (8, 5M), "bias": (5M,)},
     "cv": {"theta_1": (L, K), ..., "k": (L, M)},      # PennyLane CVNeuralNetLayers shapes
     "dense_out": {"kernel": (M, 4), "bias": (4,)}}

The quantum part is :func:`quantum_layer` (encoded kets -> product state -> :func:`cv_layers`
-> homodyne readout), used by the plain and lossy forward passes (:func:`hybrid_forward`), by
the parameter-shift layer (:mod:`hybridcv.models.param_shift`) and by the a_max search
(:mod:`hybridcv.models.amax`). :func:`cv_layers` is the single place where the L CV layers run:
their gate arrays (:func:`hybridcv.fock.circuit.cv_layer_gates`) go to the one runner
:func:`hybridcv.fock.circuit.apply_gates` (the native CPU kernel or the pure-JAX path), all
layers between two losses in one call.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from hybridcv.fock import gates
from hybridcv.fock.circuit import apply_gates, cv_layer_gates, product_ket
from hybridcv.fock.conventions import real_dtype
from hybridcv.fock.density import ket_to_dm, product_dm
from hybridcv.fock.homodyne import DEFAULT_GRID
from hybridcv.fock.loss import apply_loss_all
from hybridcv.models.dense import init_dense
from hybridcv.models.lossy import IDEAL, METHODS, LossModel, homodyne_readout
from hybridcv.models.spec import HybridSpec, require_a_max
from hybridcv.models.vocab import (
    AMPLITUDE_NAMES,
    CV_NAMES,
    FEATURE_SCALES,
    N_FEATURES,
    TWO_PI,
    cv_shapes,
)


class Forward(NamedTuple):
    """Outputs of a forward pass: ``probs (B, 4)``, homodyne ``xq (B, M)``, ``trace (B,)``."""

    probs: jax.Array
    xq: jax.Array
    trace: jax.Array


def init_hybrid(spec: HybridSpec, key: jax.Array, a_max: float) -> dict:
    """Initial parameters (docs/method.md §2.5): Glorot-uniform dense kernels, zero biases;
    CV amplitudes r, a uniform on [0, a_max] (or the constant a_max); every phase, angle and
    Kerr k uniform on [0, 2pi]."""
    k_in, k_out, k_cv = jax.random.split(key, 3)
    rdt = real_dtype(spec.dtype)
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
        "dense_in": init_dense(k_in, spec.n_in, N_FEATURES * m, rdt),
        "cv": cv,
        "dense_out": init_dense(k_out, m, spec.n_out, rdt),
    }


def encoding_scale(spec: HybridSpec, a_max: float | None = None) -> np.ndarray:
    """Scale vector applied after the sigmoid, length 5M, in the order the encoder reads it.

    Mode-major ``[a_max, 2pi, a_max, 2pi, 2pi] * M`` (paper, A4). With
    ``legacy_block_scaling`` the authors' quirk: five contiguous blocks of M scaled
    ``[a_max, 2pi, a_max, 2pi, 2pi]`` but read mode-major (equal only for M = 1).
    ``a_max=None`` takes ``spec.a_max``; ``ValueError`` when neither is set
    (:func:`hybridcv.models.spec.require_a_max`), so no ``None`` ever reaches the scale.
    """
    a_max = require_a_max(spec, a_max, "the encoding layer")
    per = np.array([a_max if k == "amp" else TWO_PI for k in FEATURE_SCALES], np.float64)
    if spec.legacy_block_scaling:
        return np.repeat(per, spec.modes)
    return np.tile(per, spec.modes)


def encode(spec: HybridSpec, params: dict, x: jax.Array, a_max: float | None = None
           ) -> jax.Array:
    """Input layer and sigmoid scaling: ``(B, 8) -> (B, M, 5)`` gate parameters
    ``(r_S, phi_S, a_D, phi_D, kappa)`` per mode (:data:`hybridcv.models.vocab.FEATURES`),
    ``sigmoid(x W + b) * encoding_scale(spec, a_max)`` (``a_max=None``: ``spec.a_max``)."""
    y = x @ params["dense_in"]["kernel"] + params["dense_in"]["bias"]
    scale = jnp.asarray(encoding_scale(spec, a_max), y.dtype)
    return (jax.nn.sigmoid(y) * scale).reshape(y.shape[0], spec.modes, N_FEATURES)


def encoded_kets(spec: HybridSpec, enc: jax.Array) -> jax.Array:
    """Per-mode kets after the encoding gates on the vacuum, ``(B, M, D)``.

    Only the vacuum column of the first gate is needed: ``S|0>`` (squeezed vacuum) or ``D|0>``
    (coherent state), then the second gate's matrix, then the Kerr phase.
    """
    d, dt = spec.cutoff, spec.dtype
    r_s, phi_s, a_d, phi_d, kappa = (enc[..., i] for i in range(N_FEATURES))
    if spec.encoding_order == "SDK":
        psi = gates.squeezed_vacuum(r_s, phi_s, d, dt)
        second = gates.displacement(a_d, phi_d, d, dt)
    else:
        psi = gates.coherent_column(a_d, phi_d, d, dt)
        second = gates.squeezing(r_s, phi_s, d, dt)
    psi = jnp.einsum("bmij,bmj->bmi", second, psi)
    return psi * gates.kerr_diag(kappa, d, dt)


def cv_layers(spec: HybridSpec, cv: dict, state: jax.Array, eta: float = 1.0,
              loss_after_last: bool = True, kernel: str | None = None) -> jax.Array:
    """Apply the L CV layers (PennyLane ``CVNeuralNetLayers`` order) to a batched ket
    ``(B, D^M)`` or density matrix ``(B, D^M, D^M)``; the one place the package runs them.

    ``eta < 1``: a pure-loss channel of transmissivity ``eta`` on every mode after each layer
    (after the last one only with ``loss_after_last``); a ket becomes a density matrix at the
    first loss. The layers between two losses (all L without loss) are one gate sequence for
    :func:`hybridcv.fock.circuit.apply_gates` (``kernel`` as there). Returns the final state in
    whichever layout it ended in.
    """
    wires = tuple(range(spec.modes))
    mixed = state.ndim == 2 * spec.modes + 1
    pending: list = []
    for layer in range(spec.layers):
        pending += cv_layer_gates({n: cv[n][layer] for n in CV_NAMES}, wires, spec.cutoff,
                                  spec.dtype)
        if eta < 1.0 and (loss_after_last or layer < spec.layers - 1):
            state = apply_gates(state, pending, "dm" if mixed else "ket", kernel)
            pending = []
            if not mixed:
                state, mixed = ket_to_dm(state), True
            state = apply_loss_all(state, eta)
    if pending:
        state = apply_gates(state, pending, "dm" if mixed else "ket", kernel)
    return state


def quantum_layer(spec: HybridSpec, enc: jax.Array, cv: dict, loss: LossModel = IDEAL,
                  key: jax.Array | None = None, n_grid: int = DEFAULT_GRID,
                  method: str = "auto") -> tuple[jax.Array, jax.Array]:
    """The quantum part of the network: encoding gate parameters ``enc (B, M, 5)`` and CV
    weights -> ``(<x> (B, M), trace (B,))``.

    The encoded per-mode kets form a product state, the CV layers act on it
    (:func:`cv_layers`) and every mode is read by homodyne detection
    (:func:`hybridcv.models.lossy.homodyne_readout`). Under a lossy ``loss`` model, ``method=
    "auto"`` keeps the state a ket up to the first loss and moves the loss after the *last* layer
    into the readout (tracing out the other modes commutes with trace-preserving loss on them:
    ``Tr_{j!=k} E^{(all)}(rho) = E^{(k)}(rho_k)``), so a one-layer network never forms its
    ``D^{2M}`` density matrix; ``method="dm"`` runs density matrices from the encoded state on.
    ``key`` draws the shots of a finite-shot readout.
    """
    if method not in METHODS:
        raise ValueError(f"method {method!r} not in {list(METHODS)}")
    kets = encoded_kets(spec, enc)  # (B, M, D)
    all_dm = loss.has_layer_loss and method == "dm"
    if all_dm:
        state = product_dm([ket_to_dm(kets[:, w]) for w in range(spec.modes)])
    else:
        state = product_ket([kets[:, w] for w in range(spec.modes)])
    state = cv_layers(spec, cv, state, loss.layer_eta, loss_after_last=all_dm)
    moved = 1.0 if all_dm else loss.layer_eta  # the loss after the last layer, in the readout
    return homodyne_readout(state, spec.modes, loss.readout_eta * moved, loss.shots, key, n_grid)


def readout(params: dict, xq: jax.Array, trace: jax.Array) -> Forward:
    """The output layer on the homodyne readout: ``softmax(<x> W + b)``, with ``<x>`` and the
    trace passed through."""
    logits = xq @ params["dense_out"]["kernel"] + params["dense_out"]["bias"]
    return Forward(jax.nn.softmax(logits, axis=-1), xq, trace)


def hybrid_forward(spec: HybridSpec, params: dict, x: jax.Array, a_max: float | None = None,
                   loss: LossModel = IDEAL, key: jax.Array | None = None,
                   n_grid: int = DEFAULT_GRID, method: str = "auto") -> Forward:
    """Forward pass on a batch ``x (B, n_in)``: Fock simulation at ``spec.cutoff``, pure-state
    unless ``loss`` (a :class:`~hybridcv.models.lossy.LossModel`) puts loss in the circuit.
    ``a_max=None`` takes ``spec.a_max`` (``ValueError`` naming the fix when that is None too)."""
    xq, tr = quantum_layer(spec, encode(spec, params, x, a_max), params["cv"], loss, key,
                           n_grid, method)
    return readout(params, xq, tr)
